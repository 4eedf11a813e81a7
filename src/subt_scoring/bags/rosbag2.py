"""ROS 2 bags (rosbag2): a directory with `metadata.yaml` and its `.db3` (sqlite3) or
`.mcap` files, or one such file alone.

The containers are read by `rosbags` (PyPI, pinned in requirements.txt): its readers
of rosbag2 directories (metadata versions 1 to 9, zstd compression of whole files or
of each message) and of the sqlite3 and MCAP storages (MCAP chunks none, lz4 or zstd).
It is also what `evo_traj bag2` reads with. Of a bag it reads `/tf` and `/tf_static`
(`tf2_msgs/msg/TFMessage` in CDR) only; their bytes go to the C++ decoder
(`_bag_tf.TfLoad.add_cdr`), batch by batch, into the same buffer path as ROS 1 bags.
(The `mcap` package reads MCAP too, but a Python record at a time: 4x slower here.)

A bag that is damaged, a `metadata.yaml` that is missing, unreadable, names a missing
file or an unknown storage, is a FormatError in one line: whatever rosbags raises
on such input is caught and worded, as it is third-party code reading untrusted bytes.
"""

import itertools
import os
from contextlib import contextmanager
from pathlib import Path

import yaml

from .. import _bag_tf
from ..errors import FormatError, SubtScoringError
from . import (TF_TOPICS, Bag, PathMessage, Progress, RawMessage, cloud_message, needs_rosbags,
               no_such_file, one_line)
from .ros1 import format_error

TF_TYPE = 'tf2_msgs/msg/TFMessage'
PATH_TYPE = 'nav_msgs/msg/Path'
POINTCLOUD2_TYPE_2 = 'sensor_msgs/msg/PointCloud2'
BATCH = 4096  # messages handed to the C++ decoder at a time
STORAGES = ('sqlite3', 'mcap')
COMPRESSION_MODES = ('', 'none', 'file', 'message')


class Rosbag2Bag(Bag):
    """A rosbag2 bag read with rosbags: a directory (`directory=True`) or a bare file of
    this storage."""
    storage = ''
    container = 'rosbag2 bag'

    def __init__(self, path, directory=False):
        self.path = path
        self.directory = directory
        self._reader = None
        self._expected = ('a readable rosbag2 %s bag' % self.storage if directory
                          else 'a readable %s file' % self.container)
        with self._reading():
            reader = self._open()
            counts = {}
            for c in reader.connections:
                counts[c.topic] = counts.get(c.topic, 0) + c.msgcount
                if c.topic in TF_TOPICS and c.msgtype != TF_TYPE:
                    raise FormatError(path, 0, '%s messages on %s' % (TF_TYPE, c.topic),
                                      detail='got %s' % c.msgtype)
            metadata = reader.metadata
            start, end = metadata.start_time, metadata.end_time
            if not metadata.message_count:
                start = end = 0
            # (in the block: a damaged file's NULL topic name or count is a TypeError here)
            super().__init__(path, counts.get(TF_TOPICS[0], 0), counts.get(TF_TOPICS[1], 0),
                             start, max(start, end - 1), counts)  # rosbags' end is the last + 1

    # ------------------------------------------------------------------ reading

    @contextmanager
    def _reading(self):
        """Whatever reading raises, as one FormatError (or the package's own error)."""
        try:
            yield
        except (SubtScoringError, KeyboardInterrupt):
            self.close()
            raise
        except _bag_tf.BagTfError as e:
            self.close()
            raise format_error(self.path, e) from None
        except FileNotFoundError as e:  # a file of the bag removed meanwhile
            self.close()
            raise no_such_file(e.filename or self.path) from None
        except ImportError as e:  # rosbags is pip-only: no rosdep key installs it
            self.close()
            raise needs_rosbags(self.path, e) from None
        except Exception as e:  # rosbags on damaged bytes: ReaderError, struct, zstd, apsw...
            self.close()
            raise FormatError(self.path, 0, self._expected,
                              detail='it is damaged: %s' % one_line(e)) from None

    def _open(self):
        if self._reader is None:
            from rosbags.rosbag2 import Reader
            from rosbags.rosbag2.reader import DirectoryReader
            path = Path(self.path)
            reader = (DirectoryReader(path) if self.directory
                      else Reader.STORAGE_PLUGINS['.' + self.suffix](path))
            reader.open()
            self._reader = reader
        return self._reader

    def close(self):
        reader, self._reader = self._reader, None
        if reader is not None:
            try:
                reader.close()
            except Exception:  # closing a half-opened reader of a damaged bag
                pass

    def __del__(self):
        self.close()

    def _messages(self, topics):
        reader = self._open()
        connections = [c for c in reader.connections if c.topic in topics]
        if not connections:
            return iter(())
        return reader.messages(connections)

    def read_tf(self, load, progress: Progress = None, done=0, total=0):
        with self._reading():
            messages = self._messages(TF_TOPICS)
            while True:  # rosbags' (connection, timestamp, bytes) straight to C++, a batch a call
                batch = list(itertools.islice(messages, BATCH))
                if not batch:
                    break
                load.add_cdr(batch)
                if progress is not None:
                    progress(done + load.messages, total, self.path)
        self.close()

    def last_path(self, topic):
        with self._reading():
            last = None
            for connection, _, data in self._messages((topic,)):
                if connection.msgtype != PATH_TYPE:
                    raise FormatError(self.path, 0, 'nav_msgs/Path on %s' % topic,
                                      detail='it carries %s' % connection.msgtype)
                last = data
            if last is None:
                return None
            from rosbags.typesys import Stores, get_typestore
            msg = get_typestore(Stores.LATEST).deserialize_cdr(last, PATH_TYPE)
        self.close()
        poses = msg.poses
        return PathMessage(
            msg.header.frame_id or (poses[0].header.frame_id if len(poses) else ''),
            [p.header.stamp.sec * 1000000000 + p.header.stamp.nanosec for p in poses],
            [(p.pose.position.x, p.pose.position.y, p.pose.position.z) for p in poses],
            [(p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z,
              p.pose.orientation.w) for p in poses])


    def point_clouds(self, topic):
        from rosbags.typesys import Stores, get_typestore
        typestore = get_typestore(Stores.LATEST)
        with self._reading():
            for connection, _, data in self._messages((topic,)):
                if connection.msgtype != POINTCLOUD2_TYPE_2:
                    raise FormatError(self.path, 0, '%s on %s' % (POINTCLOUD2_TYPE_2, topic),
                                      detail='it carries %s' % connection.msgtype)
                msg = typestore.deserialize_cdr(data, POINTCLOUD2_TYPE_2)
                stamp = msg.header.stamp.sec * 1000000000 + msg.header.stamp.nanosec
                fields = [(f.name, f.offset, f.datatype, f.count) for f in msg.fields]
                yield cloud_message(self.path, topic, msg.header.frame_id, stamp, fields,
                                    msg.data, msg.width, msg.height, msg.point_step,
                                    msg.row_step, msg.is_bigendian)
        self.close()

    def raw_messages(self, topic):
        from rosbags.interfaces import MessageDefinitionFormat
        formats = {MessageDefinitionFormat.MSG: 'msg', MessageDefinitionFormat.IDL: 'idl'}
        with self._reading():
            for i, (connection, stamp, data) in enumerate(self._messages((topic,))):
                msgdef = connection.msgdef
                yield RawMessage(self.path, topic, connection.msgtype, msgdef.data or '',
                                 formats.get(msgdef.format, ''), 'cdr', int(stamp),
                                 bytes(data), i)
        self.close()


class Sqlite3Bag(Rosbag2Bag):
    storage = 'sqlite3'
    suffix = 'db3'
    container = 'rosbag2 sqlite3 (.db3)'


class McapBag(Rosbag2Bag):
    storage = 'mcap'
    suffix = 'mcap'
    container = 'MCAP'


STORAGE_CLASSES = {'sqlite3': Sqlite3Bag, 'mcap': McapBag}
EXPECTED_DIRECTORY = ('a rosbag2 directory (metadata.yaml and the .db3 or .mcap files it '
                      'names)')


def _metadata(path):
    """`metadata.yaml`'s rosbag2_bagfile_information, checked for what decides how the bag
    is read (storage, files, compression): FormatError naming what is wrong."""
    meta_path = os.path.join(path, 'metadata.yaml')
    if not os.path.isfile(meta_path):
        raise FormatError(path, 0, EXPECTED_DIRECTORY,
                          detail='it has no metadata.yaml (if it is a bag, ros2 bag reindex it)')
    try:
        with open(meta_path, 'rb') as f:
            doc = yaml.safe_load(f)
    except yaml.MarkedYAMLError as e:
        line = e.problem_mark.line + 1 if e.problem_mark else 0
        raise FormatError(meta_path, line, 'YAML', detail=' '.join(str(e.problem).split())) from None
    except (yaml.YAMLError, ValueError) as e:
        raise FormatError(meta_path, 0, 'YAML', detail=one_line(e)) from None
    except OSError as e:
        raise SubtScoringError('%s: %s' % (meta_path, e.strerror or e)) from None
    info = doc.get('rosbag2_bagfile_information') if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise FormatError(meta_path, 0, 'rosbag2 metadata (a rosbag2_bagfile_information map)',
                          detail='it has none')
    storage = info.get('storage_identifier')
    if storage not in STORAGES:
        raise FormatError(meta_path, 0, 'storage_identifier sqlite3 or mcap',
                          detail='got %r' % (storage,))
    files = info.get('relative_file_paths')
    if not isinstance(files, list) or not files or not all(isinstance(f, str) for f in files):
        raise FormatError(meta_path, 0, 'relative_file_paths, a list of the bag\'s files',
                          detail='got %r' % (files,))
    for name in files:
        # rosbag2 joins the base name to the directory, whatever path was recorded
        if not os.path.isfile(os.path.join(path, os.path.basename(name))):
            raise FormatError(meta_path, 0, 'the files it names in the bag',
                              detail='%s is missing' % os.path.basename(name))
    mode = str(info.get('compression_mode') or '').lower()
    compression = info.get('compression_format') or ''
    if mode not in COMPRESSION_MODES or (mode not in ('', 'none') and compression != 'zstd'):
        raise FormatError(meta_path, 0, 'compression_mode FILE or MESSAGE with '
                          'compression_format zstd, or none',
                          detail='got %r and %r' % (info.get('compression_mode'), compression))
    return info


def open_directory(path) -> Rosbag2Bag:
    """A rosbag2 directory, read with the storage its metadata.yaml names."""
    info = _metadata(path)
    return STORAGE_CLASSES[info['storage_identifier']](path, directory=True)
