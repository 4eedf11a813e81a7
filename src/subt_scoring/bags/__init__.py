"""Reading bags (ROS 1, rosbag2, MCAP) and decoding PointCloud2; imports the base modules and core.

The bags offline scoring reads TF from: one small interface, a reader per container.

`open_bag(path)` tells the container by its content, not its name:

- a file starting with `#ROSBAG V` is a ROS 1 bag (`ros1.Ros1Bag`, the package's C++
  reader);
- a directory is a rosbag2 bag: its `metadata.yaml` names the storage (`sqlite3` or
  `mcap`) and the files (`rosbag2.open_directory`);
- a bare file starting with MCAP's magic is an MCAP file (`rosbag2.McapBag`), one
  starting with SQLite's a rosbag2 `.db3` (`rosbag2.Sqlite3Bag`).

Every reader is a `Bag`: what its index or metadata says (`path`, `container`,
`tf_messages`, `static_messages`, `start_ns`, `end_ns`, `topics`), `read_tf(load, ...)`,
which decodes its `/tf` and `/tf_static` into a `_bag_tf.TfLoad` (the transforms with
their record times, stripped), `last_path(topic)`, the last `nav_msgs/Path` on a
topic, `point_clouds(topic)`, its `sensor_msgs/PointCloud2` messages (a map, scans), and
`raw_messages(topic)`, a topic's messages as stored, each with the bag's own definition
of its type, for a message kind the package has no ROS message package for (the SubT
Challenge's artifact reports, `bags.typed` decodes them). What happens to the transforms
after that (tf2, gaps, repeats, lookups) is the same for every container:
`tf_source.BagTf`.
"""

import os
from dataclasses import dataclass
from typing import Callable, Iterator, List, Optional, Tuple

from ..errors import FormatError, SubtScoringError

TF_TOPIC = '/tf'
TF_STATIC_TOPIC = '/tf_static'
TF_TOPICS = (TF_TOPIC, TF_STATIC_TOPIC)

Progress = Callable[[int, int, str], None]  # (messages read, messages in all, bag path)

ROS1_MAGIC = b'#ROSBAG V'
MCAP_MAGIC = b'\x89MCAP0\r\n'
SQLITE_MAGIC = b'SQLite format 3\x00'
EXPECTED = 'a ROS bag (a ROS 1 .bag, a rosbag2 directory, an .mcap or a .db3 file)'


def no_such_file(path, what='file'):
    return SubtScoringError('%s: no such %s' % (path, what))


def one_line(error):
    """A third-party exception as one line: its type and its text."""
    text = ' '.join(str(error).split()) or 'no detail'
    return '%s: %s' % (type(error).__name__, text)


def needs_rosbags(path, error):
    """The error for a missing rosbags (pip-only: no rosdep key installs it)."""
    return SubtScoringError('%s: reading it needs the pip package rosbags (pip install '
                            'rosbags==0.11.9, see the README): %s' % (path, error))


POINTCLOUD2_TYPE = 'sensor_msgs/PointCloud2'


@dataclass
class CloudMessage:
    """One PointCloud2 of a bag, its points decoded only when asked (`cloud()`): a map
    scored in `last` mode decodes one message of many."""
    path: str
    topic: str
    frame_id: str
    stamp_ns: int
    layout: tuple  # the arguments of bags.pointcloud2.xyz_points after `fields`

    def where(self):
        return '%s:%s at t=%d.%09d' % (self.path, self.topic, self.stamp_ns // 1000000000,
                                      self.stamp_ns % 1000000000)

    def cloud(self):
        """The message as a `core.cloud.Cloud` (finite points, metres, in `frame_id`)."""
        from ..core.cloud import Cloud
        from .pointcloud2 import xyz_points
        points, dropped = xyz_points(*self.layout, where=self.where())
        return Cloud(points, self.frame_id.lstrip('/'), self.stamp_ns, dropped, self.where())


def cloud_message(path, topic, frame_id, stamp_ns, fields, data, width, height, point_step,
                  row_step, is_bigendian) -> CloudMessage:
    return CloudMessage(path, topic, frame_id, stamp_ns,
                        (fields, data, width, height, point_step, row_step, is_bigendian))


@dataclass
class RawMessage:
    """One message of a bag as it is stored, with the bag's own definition of its type.

    `msgtype` in ROS 2 spelling (`subt_ros/msg/ArtifactReport`); `definition` the type's
    definition as the bag holds it (ROS 1: the connection's `message_definition`, its
    dependencies after `MSG:` lines; ROS 2: the schema of MCAP or of a recent sqlite3
    bag), '' when it holds none; `definition_format` 'msg', 'idl' or ''; `encoding`
    'ros1' or 'cdr'; `record_ns` the record time (ns); `index` its place on the topic
    (0-based)."""
    path: str
    topic: str
    msgtype: str
    definition: str
    definition_format: str
    encoding: str
    record_ns: int
    data: bytes
    index: int = 0

    def where(self):
        return '%s:%s message %d (t=%d.%09d)' % (self.path, self.topic, self.index + 1,
                                               self.record_ns // 1000000000,
                                               self.record_ns % 1000000000)


@dataclass
class PathMessage:
    """A `nav_msgs/Path`: its frame and its poses' stamps (ns), positions (m) and
    quaternions (x, y, z, w), in the path's order."""
    frame_id: str
    stamps_ns: List[int]
    positions: List[Tuple[float, float, float]]
    quaternions: List[Tuple[float, float, float, float]]


class Bag:
    """A bag opened and checked from its index or metadata, ready to be read.

    `tf_messages`/`static_messages`: how many /tf and /tf_static messages it says it
    holds; `start_ns`/`end_ns`: the span of its messages (ROS time, ns), as its index
    or metadata gives it; `topics`: every topic, sorted.
    """
    container = 'bag'

    def __init__(self, path, tf_messages, static_messages, start_ns, end_ns, topics):
        self.path = path
        self.tf_messages = tf_messages
        self.static_messages = static_messages
        self.start_ns = start_ns
        self.end_ns = end_ns
        self.topics = sorted(topics)

    def read_tf(self, load, progress: Optional[Progress] = None, done=0, total=0):
        """Decode the bag's /tf and /tf_static into `load` (a `_bag_tf.TfLoad`);
        `progress(done + messages read, total, path)` now and then. Raises FormatError."""
        raise NotImplementedError

    def last_path(self, topic) -> Optional[PathMessage]:
        """The last message on `topic`, a nav_msgs/Path, or None when there is none;
        FormatError when the topic carries another type."""
        raise NotImplementedError

    def message_count(self, topic) -> Optional[int]:
        """How many messages the bag holds on `topic` (0 for a topic it lacks), from its
        index; None when the container does not say."""
        return None

    def record_times(self, topic) -> Optional[List[int]]:
        """The record times (ns) of the bag's messages on `topic`, in the order playback
        publishes them, from its index; None when the container does not say."""
        return None

    def point_clouds(self, topic) -> Iterator[CloudMessage]:
        """The sensor_msgs/PointCloud2 messages on `topic` in record order (stamps from
        their headers); FormatError when the topic carries another type."""
        raise NotImplementedError

    def raw_messages(self, topic) -> Iterator[RawMessage]:
        """Every message on `topic` in record order, as stored (`RawMessage`), read with
        rosbags (PyPI) and no ROS message package; FormatError for a damaged bag."""
        raise NotImplementedError

    def check_tf(self, need_tf=True):
        """FormatError for a bag without TF (or with only /tf_static, when `need_tf`);
        `need_tf=None` checks nothing."""
        if need_tf is None:
            return self
        if self.tf_messages + self.static_messages == 0:
            raise FormatError(self.path, 0, 'a bag with %s messages' % TF_TOPIC,
                              detail='it has none (topics: %s)' % (', '.join(self.topics) or 'none'))
        if need_tf and self.tf_messages == 0:
            raise FormatError(self.path, 0, 'a bag with %s messages' % TF_TOPIC,
                              detail='it has only %s' % TF_STATIC_TOPIC)
        return self


def _magic(path):
    try:
        with open(path, 'rb') as f:
            return f.read(16)
    except OSError as e:
        raise SubtScoringError('%s: %s' % (path, e.strerror or e)) from None


def open_bag(path, need_tf=True) -> Bag:
    """The bag at `path`, its container told by its content, checked for TF
    (`Bag.check_tf`).

    Raises SubtScoringError for a path that is missing or unreadable and FormatError
    for anything that is not a readable bag with TF.
    """
    from . import ros1, rosbag2  # noqa: the readers import the C++ module and rosbags
    path = os.fspath(path)
    if not os.path.exists(path):
        raise no_such_file(path)
    if os.path.isdir(path):
        bag = rosbag2.open_directory(path)
    else:
        head = _magic(path)
        if head.startswith(MCAP_MAGIC):
            bag = rosbag2.McapBag(path)
        elif head.startswith(SQLITE_MAGIC):
            bag = rosbag2.Sqlite3Bag(path)
        elif head.startswith(ROS1_MAGIC) or len(head) < len(ROS1_MAGIC):
            bag = ros1.Ros1Bag(path)  # it words a short or empty file, another version
        else:
            raise FormatError(path, 0, EXPECTED, detail='it starts with none of their magic bytes '
                              '(#ROSBAG V2.0, \\x89MCAP0, SQLite format 3)')
    return bag.check_tf(need_tf)

