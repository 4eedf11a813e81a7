"""Writing ROS 1 bags (format 2.0) with no ROS: the bytes rosbag's own writer writes.

`Ros1BagWriter(path).write(topic, message, stamp)` lays the file out as rosbag's
`Bag(path, 'w')` does (ROS wiki, "Bags/Format/2.0", and rosbag's writer as the
reference for the choices the format leaves open), so a generated bag is the same
bytes from the catkin install and from pip:

- the version line, then a file header record padded to 4096 bytes with spaces,
  rewritten on close with the index position and the connection and chunk counts;
- chunks of records, each closed once its uncompressed data passes `chunk_threshold`
  (768 KiB) and followed by one index data record per connection in it (entries sorted
  by record time, equal times in the order written);
- one connection per topic, its record written in the chunk of the topic's first
  message; header fields in rosbag's order (`topic type md5sum message_definition`, or
  the caller's connection header as given, e.g. a latched /tf_static);
- after the last chunk: every connection record, then every chunk info record.

A message is a `Ros1Message` (bags.ros1_messages: the type's name, md5sum, definition
and serialized bytes) or any object with genpy's message interface (`_type`, `_md5sum`,
`_full_text`, `serialize(buffer)`), used as it is, with no import of genpy. A stamp is
integer nanoseconds or a time with `secs` and `nsecs`. Compression: 'none', 'bz2'
(Python's bz2, rosbag's compressor) or 'lz4': an LZ4 frame as roslz4 writes it, by the
C++ core's liblz4 (`_bag_tf.Lz4FrameWriter`, the library that reads lz4 chunks too), so
no ROS is needed for any of them.
"""

import bisect
import io
import struct

from ..errors import SubtScoringError

VERSION_LINE = b'#ROSBAG V2.0\n'
FILE_HEADER_LENGTH = 4096
CHUNK_THRESHOLD = 768 * 1024
COMPRESSIONS = ('none', 'bz2', 'lz4')

OP_MSG_DATA = 0x02
OP_FILE_HEADER = 0x03
OP_INDEX_DATA = 0x04
OP_CHUNK = 0x05
OP_CHUNK_INFO = 0x06
OP_CONNECTION = 0x07


def _u8(v):
    return struct.pack('<B', v)


def _u32(v):
    return struct.pack('<I', v)


def _u64(v):
    return struct.pack('<Q', v)


def _time(secs, nsecs):
    return struct.pack('<II', secs, nsecs)


def _text(v):
    return v if isinstance(v, bytes) else str(v).encode()


def header_bytes(fields):
    """A record header: `fields` (name -> bytes or str), in their order, each as
    <uint32 length>name=value, the whole prefixed by its own uint32 length."""
    body = b''.join(_u32(len(k) + 1 + len(v)) + k + b'=' + v
                    for k, v in ((_text(k), _text(v)) for k, v in fields.items()))
    return _u32(len(body)) + body


def record_bytes(fields, data=b''):
    return header_bytes(fields) + _u32(len(data)) + data


def secs_nsecs(stamp):
    """Integer nanoseconds (or a time with secs and nsecs) -> (secs, nsecs)."""
    if isinstance(stamp, int):
        if stamp < 0:
            raise SubtScoringError('a bag record time must be >= 0 ns (got %d)' % stamp)
        return stamp // 1000000000, stamp % 1000000000
    return int(stamp.secs), int(stamp.nsecs)


def message_parts(message):
    """(type, md5sum, definition, serialized bytes) of a message to write."""
    if hasattr(message, 'data') and hasattr(message, 'msgtype'):
        return message.msgtype, message.md5sum, message.definition, message.data
    buffer = io.BytesIO()
    message.serialize(buffer)  # a genpy message (a ROS user's own)
    return message._type, message._md5sum, message._full_text, buffer.getvalue()


class _Compressor:
    """A chunk's data as written: through a streaming compressor, or as it is."""

    def __init__(self, out, compression):
        self.out, self.bytes_in = out, 0
        if compression == 'bz2':
            import bz2
            self.compressor = bz2.BZ2Compressor()
        elif compression == 'lz4':
            from .._bag_tf import Lz4FrameWriter
            self.compressor = Lz4FrameWriter()
        else:
            self.compressor = None

    def write(self, data):
        self.out.write(self.compressor.compress(bytes(data)) if self.compressor else data)
        self.bytes_in += len(data)

    def finish(self):
        if self.compressor:
            self.out.write(self.compressor.flush())


class _Connection:
    def __init__(self, conn_id, topic, header):
        self.id, self.topic, self.header = conn_id, topic, header

    def record(self):
        return (header_bytes({'op': _u8(OP_CONNECTION), 'topic': self.topic,
                              'conn': _u32(self.id)}) + header_bytes(self.header))


class _Chunk:
    def __init__(self, pos, stamp):
        self.pos, self.start, self.end = pos, stamp, stamp
        self.counts = {}   # connection id -> messages, in first-seen order
        self.index = {}    # connection id -> [((secs, nsecs), offset)], sorted by time


class Ros1BagWriter:
    """`with Ros1BagWriter(path, compression='none') as bag: bag.write(topic, msg, stamp)`.
    The file is complete (indexed) once closed."""

    def __init__(self, path, compression='none', chunk_threshold=CHUNK_THRESHOLD):
        if compression not in COMPRESSIONS:
            raise SubtScoringError('%s: unknown bag compression %r (expected one of %s)'
                                   % (path, compression, ', '.join(COMPRESSIONS)))
        self.path, self.compression, self.chunk_threshold = path, compression, chunk_threshold
        self._connections = []            # in id order
        self._by_topic = {}
        self._chunks = []
        self._chunk = None
        self._data = None
        self._file = open(path, 'w+b')
        self._file.write(VERSION_LINE)
        self._header_pos = self._file.tell()
        self._write_file_header(0, 0, 0)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self._file.close()

    def _write_file_header(self, index_pos, connections, chunks):
        header = header_bytes({'op': _u8(OP_FILE_HEADER), 'index_pos': _u64(index_pos),
                               'conn_count': _u32(connections), 'chunk_count': _u32(chunks)})
        self._file.write(header + _u32(FILE_HEADER_LENGTH - (len(header) - 4))
                         + b' ' * (FILE_HEADER_LENGTH - (len(header) - 4)))

    def _chunk_header(self, compressed, uncompressed):
        return header_bytes({'op': _u8(OP_CHUNK), 'compression': self.compression,
                             'size': _u32(uncompressed)}) + _u32(compressed)

    def write(self, topic, message, stamp, connection_header=None):
        """One message on `topic` recorded at `stamp` (ns, or secs/nsecs); the topic's
        connection header is rosbag's unless `connection_header` (a dict, in its order)
        is given with the topic's first message."""
        if not topic:
            raise SubtScoringError('%s: a bag message needs a topic' % self.path)
        t = secs_nsecs(stamp)
        msgtype, md5sum, definition, data = message_parts(message)
        if self._chunk is None:
            self._chunk = _Chunk(self._file.tell(), t)
            self._file.write(self._chunk_header(0, 0))
            self._data_pos = self._file.tell()
            self._data = _Compressor(self._file, self.compression)
        connection = self._by_topic.get(topic)
        if connection is None:
            header = connection_header if connection_header is not None else {
                'topic': topic, 'type': msgtype, 'md5sum': md5sum,
                'message_definition': definition}
            connection = _Connection(len(self._connections), topic, header)
            self._data.write(connection.record())
            self._connections.append(connection)
            self._by_topic[topic] = connection
        chunk = self._chunk
        entries = chunk.index.setdefault(connection.id, [])
        chunk.counts[connection.id] = chunk.counts.get(connection.id, 0) + 1
        entry = (t, self._data.bytes_in)
        if not entries or t >= entries[-1][0]:
            entries.append(entry)
        else:  # after every entry of the same time, as rosbag's insort_right
            entries.insert(bisect.bisect_right([e[0] for e in entries], t), entry)
        chunk.start, chunk.end = min(chunk.start, t), max(chunk.end, t)
        self._data.write(record_bytes({'op': _u8(OP_MSG_DATA), 'conn': _u32(connection.id),
                                       'time': _time(*t)}, data))
        if self._data.bytes_in > self.chunk_threshold:
            self._close_chunk()

    def _close_chunk(self):
        chunk, self._chunk = self._chunk, None
        self._chunks.append(chunk)
        self._data.finish()
        end = self._file.tell()
        self._file.seek(chunk.pos)
        self._file.write(self._chunk_header(end - self._data_pos, self._data.bytes_in))
        self._file.seek(end)
        for conn_id, entries in chunk.index.items():
            self._file.write(record_bytes(
                {'op': _u8(OP_INDEX_DATA), 'conn': _u32(conn_id), 'ver': _u32(1),
                 'count': _u32(len(entries))},
                b''.join(_time(*t) + _u32(offset) for t, offset in entries)))

    def close(self):
        """Close the open chunk, write the index and the final file header."""
        if self._file.closed:
            return
        if self._chunk is not None:
            self._close_chunk()
        index_pos = self._file.tell()
        for connection in self._connections:
            self._file.write(connection.record())
        for chunk in self._chunks:
            self._file.write(record_bytes(
                {'op': _u8(OP_CHUNK_INFO), 'ver': _u32(1), 'chunk_pos': _u64(chunk.pos),
                 'start_time': _time(*chunk.start), 'end_time': _time(*chunk.end),
                 'count': _u32(len(chunk.counts))},
                b''.join(_u32(c) + _u32(n) for c, n in chunk.counts.items())))
        self._file.seek(self._header_pos)
        self._write_file_header(index_pos, len(self._connections), len(self._chunks))
        self._file.close()
