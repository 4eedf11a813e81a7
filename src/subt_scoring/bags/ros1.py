"""ROS 1 bags (format 2.0): read by the package's C++ reader (`cpp/src/bag_reader.cpp`).

It checks every offset and length, so a damaged bag is a FormatError naming the byte
where it is damaged, never a crash. An uncompressed chunk is read through its index
records, only the TF message records of it (a real robot's LiDAR and camera bytes are
never read); a bz2 or lz4 chunk is decompressed whole, by two threads where there are
several. Any other topic (a nav_msgs/Path, point clouds, a topic's messages as stored)
is read with rosbags' pure-Python ROS 1 reader, each message decoded with the bag's own
definition of its type: no ROS, no message package.
"""

from contextlib import contextmanager

from .. import _bag_tf
from ..errors import FormatError, SubtScoringError
from . import (POINTCLOUD2_TYPE, Bag, PathMessage, Progress, RawMessage, cloud_message,
               needs_rosbags, no_such_file, one_line)


def ros1_name(msgtype):
    """rosbags' 'pkg/msg/Type' as ROS 1 names it, 'pkg/Type'."""
    package, _, name = msgtype.rpartition('/')
    return (package[:-len('/msg')] if package.endswith('/msg') else package) + '/' + name


def format_error(path, error: '_bag_tf.BagTfError'):
    """The C++ module's 'expected\\nfound' as the package's FormatError."""
    expected, _, found = str(error).partition('\n')
    return FormatError(path, 0, expected, detail=found)


class Ros1Bag(Bag):
    container = 'ROS 1 bag'

    def __init__(self, path):
        try:
            info = _bag_tf.bag_info(path)
        except _bag_tf.BagTfError as e:
            raise format_error(path, e) from None
        super().__init__(path, info['tf_messages'], info['static_messages'], info['start_ns'],
                         info['end_ns'], info['topics'])

    def read_tf(self, load, progress: Progress = None, done=0, total=0):
        try:
            load.read_ros1(self.path, progress, done, total)
        except _bag_tf.BagTfError as e:
            raise format_error(self.path, e) from None

    def _messages(self, topic, msgtype):
        """(connection, record time ns, message) of `topic`, in record-time order, each
        decoded by rosbags with the bag's own definition of its type (`msgtype`, ROS 1's
        name; any other type on the topic is a FormatError)."""
        from rosbags.rosbag1 import Reader
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
        with Reader(self.path) as reader:
            connections = [c for c in reader.connections if c.topic == topic]
            store = get_typestore(Stores.EMPTY)
            for c in connections:
                if ros1_name(c.msgtype) != msgtype:
                    raise FormatError(self.path, 0, '%s on %s' % (msgtype, topic),
                                      detail='it carries %s' % ros1_name(c.msgtype))
                if c.msgtype not in store.types:
                    store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
            if not connections:
                return
            for connection, stamp, data in reader.messages(connections):
                yield connection, int(stamp), store.deserialize_ros1(data, connection.msgtype)

    def _index(self, topic):
        """The index entries of `topic` (rosbags' reader: no message is read)."""
        from rosbags.rosbag1 import Reader
        with Reader(self.path) as reader:
            ids = [c.id for c in reader.connections if c.topic == topic]
            return [e for i in ids for e in reader.indexes[i]]

    def last_path(self, topic):
        last = None
        with self._rosbags_reading():
            for _, _, msg in self._messages(topic, 'nav_msgs/Path'):
                last = msg
        if last is None:
            return None
        poses = last.poses
        return PathMessage(
            last.header.frame_id or (poses[0].header.frame_id if len(poses) else ''),
            [p.header.stamp.sec * 1000000000 + p.header.stamp.nanosec for p in poses],
            [(p.pose.position.x, p.pose.position.y, p.pose.position.z) for p in poses],
            [(p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z,
              p.pose.orientation.w) for p in poses])

    def message_count(self, topic):
        with self._rosbags_reading():
            return len(self._index(topic))

    def record_times(self, topic):
        with self._rosbags_reading():
            return sorted(int(e.time) for e in self._index(topic))

    def point_clouds(self, topic):
        with self._rosbags_reading():
            for _, _, msg in self._messages(topic, POINTCLOUD2_TYPE):
                stamp = msg.header.stamp.sec * 1000000000 + msg.header.stamp.nanosec
                fields = [(f.name, f.offset, f.datatype, f.count) for f in msg.fields]
                yield cloud_message(self.path, topic, msg.header.frame_id, stamp, fields,
                                    msg.data, msg.width, msg.height, msg.point_step,
                                    msg.row_step, msg.is_bigendian)

    def raw_messages(self, topic):
        with self._rosbags_reading():
            from rosbags.rosbag1 import Reader
            with Reader(self.path) as reader:
                connections = [c for c in reader.connections if c.topic == topic]
                if not connections:
                    return
                for i, (connection, stamp, data) in enumerate(reader.messages(connections)):
                    yield RawMessage(self.path, topic, connection.msgtype,
                                     connection.msgdef.data or '', 'msg', 'ros1', int(stamp),
                                     bytes(data), i)

    @contextmanager
    def _rosbags_reading(self):
        """Whatever rosbags raises on this bag, as the package's one-line error."""
        try:
            yield
        except (SubtScoringError, KeyboardInterrupt, GeneratorExit):
            raise
        except ImportError as e:
            raise needs_rosbags(self.path, e) from None
        except FileNotFoundError:
            raise no_such_file(self.path) from None
        except Exception as e:  # rosbags on damaged bytes: ReaderError, struct, lz4, bz2...
            if 'not indexed' in str(e):
                raise FormatError(self.path, 0, 'an indexed ROS bag',
                                  detail='it is not indexed (rosbag reindex it first)') from None
            raise FormatError(self.path, 0, 'a readable ROS 1 bag',
                              detail='it is damaged: %s' % one_line(e)) from None
