"""ROS 1 bags (format 2.0): read by the package's C++ reader (`cpp/src/bag_reader.cpp`).

It checks every offset and length, so a damaged bag is a FormatError naming the byte
where it is damaged, never a crash. An uncompressed chunk is read through its index
records, only the TF message records of it (a real robot's LiDAR and camera bytes are
never read); a bz2 or lz4 chunk is decompressed whole, by two threads where there are
several. A nav_msgs/Path (`last_path`) is read with rosbag's Python API; a topic's
messages as stored (`raw_messages`, each with the bag's own definition of its type) with
rosbags' pure-Python ROS 1 reader, which needs no ROS and no message package.
"""

from contextlib import contextmanager

import rosbag

from .. import _bag_tf
from ..errors import FormatError, SubtScoringError
from . import (POINTCLOUD2_TYPE, Bag, PathMessage, Progress, RawMessage, cloud_message,
               needs_rosbags, no_such_file, one_line)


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

    def _rosbag(self):
        """The bag opened with rosbag's Python API (for the messages the C++ reader skips)."""
        try:
            return rosbag.Bag(self.path, 'r')
        except rosbag.ROSBagUnindexedException:
            raise FormatError(self.path, 0, 'an indexed ROS bag',
                              detail='it is not indexed (rosbag reindex it first)') from None
        except rosbag.ROSBagException as e:
            raise FormatError(self.path, 0, 'a ROS bag',
                              detail=str(e).strip() or 'it is not one') from None
        except OSError as e:
            raise SubtScoringError('%s: %s' % (self.path, e.strerror or e)) from None
        except Exception as e:  # rosbag lets struct/value errors of a garbled header through
            raise FormatError(self.path, 0, 'a ROS bag',
                              detail='%s: %s' % (type(e).__name__, e)) from None

    def last_path(self, topic):
        bag = self._rosbag()
        last = None
        try:
            for _, msg, _ in bag.read_messages(topics=[topic]):
                if getattr(msg, '_type', '') != 'nav_msgs/Path':
                    raise FormatError(self.path, 0, 'nav_msgs/Path on %s' % topic,
                                      detail='it carries %s' % getattr(msg, '_type', '?'))
                last = msg
        finally:
            bag.close()
        if last is None:
            return None
        return PathMessage(
            last.header.frame_id or (last.poses[0].header.frame_id if last.poses else ''),
            [p.header.stamp.secs * 1000000000 + p.header.stamp.nsecs for p in last.poses],
            [(p.pose.position.x, p.pose.position.y, p.pose.position.z) for p in last.poses],
            [(p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z,
              p.pose.orientation.w) for p in last.poses])

    def message_count(self, topic):
        bag = self._rosbag()
        try:
            return int(bag.get_message_count(topic_filters=[topic]))
        finally:
            bag.close()

    def record_times(self, topic):
        bag = self._rosbag()
        try:
            # (rosbag's index entries: the record times without reading the messages)
            return sorted(e.time.to_nsec() for e in bag._get_entries(
                list(bag._get_connections(topics=[topic]))))
        finally:
            bag.close()

    def point_clouds(self, topic):
        bag = self._rosbag()
        try:
            for _, msg, _ in bag.read_messages(topics=[topic]):
                if getattr(msg, '_type', '') != POINTCLOUD2_TYPE:
                    raise FormatError(self.path, 0, '%s on %s' % (POINTCLOUD2_TYPE, topic),
                                      detail='it carries %s' % getattr(msg, '_type', '?'))
                stamp = msg.header.stamp.secs * 1000000000 + msg.header.stamp.nsecs
                fields = [(f.name, f.offset, f.datatype, f.count) for f in msg.fields]
                yield cloud_message(self.path, topic, msg.header.frame_id, stamp, fields,
                                    msg.data, msg.width, msg.height, msg.point_step,
                                    msg.row_step, msg.is_bigendian)
        finally:
            bag.close()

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
            raise FormatError(self.path, 0, 'a readable ROS 1 bag',
                              detail='it is damaged: %s' % one_line(e)) from None
