"""Point cloud files: PCD (PCL's, as DARPA ships its survey clouds) and PLY, read and written.

As open3d's `io`: one `read_point_cloud`, told by the content (a PLY file starts with
`ply`, a PCD file with its header keywords) and, failing that, by the extension; one
reader per format behind it. ROS-free; numpy does the data (no loop per point), the C++
module `_cloud_io` the LZF of PCD's `binary_compressed`.

    read_point_cloud(path) -> cloud.Cloud
    write_point_cloud(path, cloud, data='binary', dtype='float32')

Reading keeps x, y and z (as float64 metres, in the file's frame, `Cloud.frame` '')
and skips every other field; points with a NaN or infinite coordinate are left out
and counted in `Cloud.dropped`. A damaged file is a `FormatError` naming the file, the
line (the header line, or for binary data the line that ends the header) and what was
expected, never a crash: every size is checked before it is used.

PCD (PCL's format, https://pointclouds.org/documentation/tutorials/pcd_file_format.html):
- header: VERSION, FIELDS (or the old COLUMNS), SIZE, TYPE, COUNT (default 1 each),
  WIDTH, HEIGHT (default 1), VIEWPOINT (default identity), POINTS (must be
  WIDTH x HEIGHT), then DATA; `#` comments and blank lines allowed, any other keyword
  is an error. Organized clouds (HEIGHT > 1) are read as WIDTH x HEIGHT points, row by row.
- x, y and z: TYPE F, SIZE 4 or 8, COUNT 1, in any order among the fields; other fields
  of any TYPE (F, I, U), SIZE (1, 2, 4, 8) and COUNT are skipped.
- DATA ascii (one point a line; values of F 4 fields are rounded to float32 as PCL
  reads them), binary (records of the fields packed, little-endian) and
  binary_compressed (uint32 compressed size, uint32 uncompressed size, then one LZF
  stream of the fields stored column by column: every point's first field, then every
  point's second...). Bytes after the data are ignored (PCL pads its compressed files).
- VIEWPOINT `tx ty tz qw qx qy qz` is applied: points are returned as
  `R(q) p + t`, as `pcl_transform_from_viewpoint` does (PCL itself keeps the points
  as stored and the viewpoint beside them). The quaternion must be of unit norm
  (within 1e-3).

PLY (http://paulbourke.net/dataformats/ply/):
- `format ascii 1.0`, `binary_little_endian 1.0` and `binary_big_endian 1.0`.
- the `vertex` element's x, y and z (float, double, float32 or float64, any order);
  its other scalar properties (char ... double, int8 ... float64) are skipped. Other
  elements before and after it (a `face` with its list properties, PCL's `camera`)
  are stepped over (in ASCII one line a row); a vertex element with a list property
  is refused.

Writing is atomic (a temporary file in the same directory renamed over the target):
PCD with `data` 'binary' (default), 'binary_compressed' or 'ascii'; PLY with 'binary'
(binary_little_endian, default) or 'ascii'; x y z as `dtype` float32 (default) or
float64; VIEWPOINT identity.
"""

import io
import os
import re
import struct
import warnings

import numpy as np

from ..atomic import write_bytes_atomic
from ..errors import ConfigError, FormatError, SubtScoringError
from ..core.cloud import Cloud, finite

FORMATS = {'.pcd': 'PCD (PCL; DATA ascii, binary, binary_compressed)',
           '.ply': 'PLY (ascii, binary_little_endian; binary_big_endian read too)'}

_PCD_KEYWORDS = ('VERSION', 'FIELDS', 'COLUMNS', 'SIZE', 'TYPE', 'COUNT', 'WIDTH', 'HEIGHT',
                 'VIEWPOINT', 'POINTS', 'DATA')
_PCD_DATA = ('ascii', 'binary', 'binary_compressed')
_PCD_SIZES = (1, 2, 4, 8)
_PLY_TYPES = {'char': 'i1', 'uchar': 'u1', 'short': 'i2', 'ushort': 'u2', 'int': 'i4',
              'uint': 'u4', 'float': 'f4', 'double': 'f8', 'int8': 'i1', 'uint8': 'u1',
              'int16': 'i2', 'uint16': 'u2', 'int32': 'i4', 'uint32': 'u4', 'float32': 'f4',
              'float64': 'f8'}
_PLY_FORMATS = {'ascii': None, 'binary_little_endian': '<', 'binary_big_endian': '>'}
# LZF's densest run: a 3-byte back-reference copying 264 bytes
_LZF_MAX_RATIO = 88
_UNSIGNED = re.compile(r'[0-9]{1,18}\Z')  # 18 digits: within int64, and int() takes it
_CONTROL = re.compile('[\x00-\x08\x0a-\x1f\x7f]')
_ASCII_CHUNK_ROWS = 100000


# ------------------------------------------------------------------------------ reading

def read_point_cloud(path):
    """The cloud in the PCD or PLY file `path` (`cloud.Cloud`: points in the file's
    frame, metres, NaN/inf points dropped and counted; `source` the path).

    FormatError on a damaged or unsupported file; SubtScoringError for a file that
    cannot be read or is neither PCD nor PLY."""
    path = os.fspath(path)
    data = _read_file(path)
    kind = _sniff(data) or os.path.splitext(path)[1].lower()
    if kind == '.pcd':
        return _PcdReader(path, data).read()
    if kind == '.ply':
        return _PlyReader(path, data).read()
    raise SubtScoringError('%s: not a point cloud file this package reads (neither its content '
                           'nor its extension says which); formats known: %s'
                           % (path, _known_formats()))


def _known_formats():
    return ', '.join('%s %s' % item for item in FORMATS.items())


def _read_file(path):
    try:
        with open(path, 'rb') as f:
            return f.read()
    except FileNotFoundError:
        raise SubtScoringError('%s: no such file' % path) from None
    except IsADirectoryError:
        raise SubtScoringError('%s: a directory, not a point cloud file' % path) from None
    except OSError as e:
        raise SubtScoringError('%s: cannot be read (%s)' % (path, e.strerror or e)) from None


def _sniff(data):
    """'.ply' or '.pcd' when the first bytes say so, else None."""
    if data[:4] in (b'ply\n', b'ply\r'):
        return '.ply'
    for raw in data[:4096].split(b'\n')[:64]:
        text = raw.strip()
        if not text or text.startswith(b'#'):
            continue
        word = text.split()[0]
        return '.pcd' if word in [k.encode() for k in _PCD_KEYWORDS] else None
    return None


class _Header:
    """The lines of a text header at the start of `data`, one at a time."""

    def __init__(self, path, data, what):
        self.path = path
        self.data = data
        self.what = what
        self.pos = 0
        self.line_number = 0

    def next_line(self):
        """(line number, text without its line end) of the next line; FormatError at the
        end of the file or on a line that is not ASCII."""
        if self.pos >= len(self.data):
            raise FormatError(self.path, self.line_number, 'the %s header to go on' % self.what,
                              detail='the file ends after %d lines' % self.line_number)
        end = self.data.find(b'\n', self.pos)
        if end < 0:
            end = len(self.data)
        raw = self.data[self.pos:end]
        self.pos = end + 1
        self.line_number += 1
        try:
            text = raw.decode('ascii')
        except UnicodeDecodeError:
            raise FormatError(self.path, self.line_number,
                              'a %s header line of ASCII text' % self.what,
                              line=_shown(raw)) from None
        text = text.rstrip('\r')
        if _CONTROL.search(text):
            raise FormatError(self.path, self.line_number,
                              'a %s header line of printable text' % self.what, line=_shown(text))
        return self.line_number, text

    @property
    def data_start(self):
        """Byte offset after the last line returned."""
        return min(self.pos, len(self.data))


def _shown(line, limit=120):
    """A header line as an error message shows it: cut to `limit` characters."""
    if len(line) > limit:
        return line[:limit] + (b'...' if isinstance(line, bytes) else '...')
    return line


def _starts(sizes):
    """[0, s0, s0 + s1, ...]: where each of `sizes` starts, in Python integers (a damaged
    header's sizes may not fit numpy's)."""
    starts = [0]
    for size in sizes:
        starts.append(starts[-1] + size)
    return starts


def _unsigned(path, line_number, token, what, line):
    if not _UNSIGNED.match(token):
        raise FormatError(path, line_number, what, line=_shown(line))
    return int(token)


class _PcdReader:
    """One PCD file: the header checked field by field, then the DATA section read."""

    def __init__(self, path, data):
        self.path = path
        self.data = data

    def read(self):
        self._read_header()
        kind = self.lines['DATA'][1][0]
        if kind == 'ascii':
            points = self._read_ascii()
        elif kind == 'binary':
            points = self._read_binary()
        else:
            points = self._read_compressed()
        points, dropped = finite(points)
        points = self._apply_viewpoint(points)
        return Cloud(points, dropped=dropped, source=self.path)

    # ---------------------------------------------------------------------- the header

    def _fail(self, key, expected, detail=None):
        number, _, text = self.lines[key]
        raise FormatError(self.path, number, expected, line=_shown(text), detail=detail)

    def _read_header(self):
        header = _Header(self.path, self.data, 'PCD')
        self.lines = {}
        while 'DATA' not in self.lines:
            number, text = header.next_line()
            stripped = text.strip()
            if not stripped or stripped.startswith('#'):
                continue
            key, *values = stripped.split()
            if key not in _PCD_KEYWORDS:
                raise FormatError(self.path, number, 'a PCD header line (%s)'
                                  % ', '.join(_PCD_KEYWORDS), line=_shown(text))
            if key == 'COLUMNS':  # PCD 0.5's name of FIELDS
                key = 'FIELDS'
            if key in self.lines:
                raise FormatError(self.path, number, 'one %s line in the header' % key,
                                  detail='line %d is one already' % self.lines[key][0],
                                  line=_shown(text))
            self.lines[key] = (number, values, text)
        self.data_line = self.lines['DATA'][0]
        self.data_start = header.data_start

        last = self.lines['DATA'][0]
        for key in ('FIELDS', 'SIZE', 'TYPE', 'WIDTH'):
            if key not in self.lines:
                raise FormatError(self.path, last, 'a %s line before DATA' % key,
                                  detail='the header has none')
        data = self.lines['DATA'][1]
        if len(data) != 1 or data[0] not in _PCD_DATA:
            self._fail('DATA', 'DATA ascii, binary or binary_compressed')
        if 'VERSION' in self.lines and len(self.lines['VERSION'][1]) != 1:
            self._fail('VERSION', 'VERSION and one version number (0.7)')

        self.fields = self.lines['FIELDS'][1]
        n = len(self.fields)
        if n == 0:
            self._fail('FIELDS', 'FIELDS and the name of each field')
        self.sizes = self._per_field('SIZE', 'SIZE and one byte size (1, 2, 4 or 8) a field')
        if any(s not in _PCD_SIZES for s in self.sizes):
            self._fail('SIZE', 'SIZE and one byte size (1, 2, 4 or 8) a field')
        self.types = self.lines['TYPE'][1]
        if len(self.types) != n or any(t not in ('F', 'I', 'U') for t in self.types):
            self._fail('TYPE', 'TYPE and one type (F, I or U) for each of the %d fields' % n)
        if 'COUNT' in self.lines:
            self.counts = self._per_field('COUNT', 'COUNT and one element count (>= 1) a field')
            if any(c < 1 for c in self.counts):
                self._fail('COUNT', 'COUNT and one element count (>= 1) a field')
        else:
            self.counts = [1] * n

        self.columns = {}  # 'x' -> field index
        for axis in 'xyz':
            where = [i for i, name in enumerate(self.fields) if name == axis]
            if len(where) != 1:
                self._fail('FIELDS', 'FIELDS with x, y and z, each once',
                           detail='%s %s' % (axis, 'is missing' if not where else
                                             'is there %d times' % len(where)))
            i = where[0]
            if self.types[i] != 'F' or self.sizes[i] not in (4, 8):
                self._fail('TYPE' if self.types[i] != 'F' else 'SIZE',
                           'x, y and z of TYPE F and SIZE 4 or 8',
                           detail='%s is %s %d' % (axis, self.types[i], self.sizes[i]))
            if self.counts[i] != 1:
                self._fail('COUNT', 'x, y and z of COUNT 1',
                           detail='%s has COUNT %d' % (axis, self.counts[i]))
            self.columns[axis] = i

        width = self._single('WIDTH', 'WIDTH and the number of points a row (an integer >= 0)')
        height = (self._single('HEIGHT', 'HEIGHT and the number of rows (an integer >= 0)')
                  if 'HEIGHT' in self.lines else 1)
        self.count = width * height
        if 'POINTS' in self.lines:
            points = self._single('POINTS', 'POINTS and the number of points (an integer >= 0)')
            if points != self.count:
                self._fail('POINTS', 'POINTS equal to WIDTH x HEIGHT (%d x %d = %d)'
                           % (width, height, self.count))

        self.viewpoint = None
        if 'VIEWPOINT' in self.lines:
            expected = 'VIEWPOINT tx ty tz qw qx qy qz (7 finite numbers, a unit quaternion)'
            try:
                v = np.array([float(t) for t in self.lines['VIEWPOINT'][1]], dtype=np.float64)
            except ValueError:
                self._fail('VIEWPOINT', expected)
            if v.shape != (7,) or not np.isfinite(v).all():
                self._fail('VIEWPOINT', expected)
            norm = np.linalg.norm(v[3:])
            if abs(norm - 1.0) > 1e-3:
                self._fail('VIEWPOINT', expected, detail='the quaternion has norm %.6g' % norm)
            q = v[3:] / norm
            if not (np.array_equal(v[:3], [0, 0, 0]) and np.array_equal(q, [1, 0, 0, 0])):
                self.viewpoint = (v[:3], q)

        # bytes of one point's field i in a record
        self.field_bytes = [s * c for s, c in zip(self.sizes, self.counts)]
        self.point_size = sum(self.field_bytes)

    def _per_field(self, key, expected):
        _, values, text = self.lines[key]
        if len(values) != len(self.fields):
            self._fail(key, expected, detail='%d values for %d fields'
                       % (len(values), len(self.fields)))
        return [_unsigned(self.path, self.lines[key][0], v, expected, text) for v in values]

    def _single(self, key, expected):
        number, values, text = self.lines[key]
        if len(values) != 1:
            self._fail(key, expected)
        return _unsigned(self.path, number, values[0], expected, text)

    def _dtype(self, i):
        return '<f%d' % self.sizes[i]

    def _short(self, needed, what):
        available = len(self.data) - self.data_start
        if available < needed:
            raise FormatError(self.path, self.data_line, what,
                              detail='the file has %d bytes after the header' % available)

    # ---------------------------------------------------------------------- the data

    def _read_ascii(self):
        first_column = _starts(self.counts)
        usecols = [int(first_column[self.columns[a]]) for a in 'xyz']
        kinds = [np.float32 if self.sizes[self.columns[a]] == 4 else np.float64 for a in 'xyz']
        table = _ascii_table(self.path, self.data, self.data_start, len(self.data),
                             self.data_line + 1, self.count, int(first_column[-1]),
                             'the %d values of FIELDS %s (COUNT %s) a line'
                             % (sum(self.counts), ' '.join(self.fields),
                                ' '.join(map(str, self.counts))))
        points = np.empty((self.count, 3), dtype=np.float64)
        with np.errstate(over='ignore', invalid='ignore'):
            for k in range(3):
                # an F 4 field holds a float32: the value PCL reads from the same text
                points[:, k] = table[:, usecols[k]].astype(kinds[k])
        return points

    def _read_binary(self):
        needed = self.count * self.point_size
        self._short(needed, '%d points of %d bytes (%d bytes) after the header'
                    % (self.count, self.point_size, needed))
        offsets = _starts(self.field_bytes)
        dtype = np.dtype({'names': ['x', 'y', 'z'],
                          'formats': [self._dtype(self.columns[a]) for a in 'xyz'],
                          'offsets': [int(offsets[self.columns[a]]) for a in 'xyz'],
                          'itemsize': self.point_size})
        records = np.frombuffer(self.data, dtype=dtype, count=self.count, offset=self.data_start)
        return _columns(records)

    def _read_compressed(self):
        from .. import _cloud_io
        self._short(8, 'the binary_compressed sizes (two uint32) after the header')
        compressed, size = struct.unpack_from('<II', self.data, self.data_start)
        needed = self.count * self.point_size
        expected = ('a binary_compressed block that decompresses to %d points x %d bytes = %d '
                    'bytes' % (self.count, self.point_size, needed))
        if size != needed:
            raise FormatError(self.path, self.data_line, expected,
                              detail='its header states %d bytes' % size)
        self._short(8 + compressed, 'the two sizes and an LZF stream of %d bytes (as stated) '
                    'after the header' % compressed)
        if size > _LZF_MAX_RATIO * compressed:
            raise FormatError(self.path, self.data_line, expected,
                              detail='%d bytes of LZF cannot hold that much' % compressed)
        start = self.data_start + 8
        try:
            raw = _cloud_io.lzf_decompress(memoryview(self.data)[start:start + compressed], size)
        except ValueError as e:
            raise FormatError(self.path, self.data_line, expected,
                              detail='LZF: %s' % e) from None
        # column by column: all of field 0's values, then all of field 1's, ...
        block = _starts([self.count * b for b in self.field_bytes])
        return _columns({axis: np.frombuffer(raw, dtype=self._dtype(self.columns[axis]),
                                             count=self.count, offset=block[self.columns[axis]])
                         for axis in 'xyz'})

    def _apply_viewpoint(self, points):
        if self.viewpoint is None:
            return points
        t, (w, x, y, z) = self.viewpoint
        rotation = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        return points @ rotation.T + t


class _PlyReader:
    """One PLY file: the header's elements, then the vertex element's x, y and z."""

    def __init__(self, path, data):
        self.path = path
        self.data = data

    def read(self):
        self._read_header()
        if self.byte_order is None:
            points = self._read_ascii()
        else:
            points = self._read_binary()
        points, dropped = finite(points)
        return Cloud(points, dropped=dropped, source=self.path)

    def _read_header(self):
        header = _Header(self.path, self.data, 'PLY')
        number, text = header.next_line()
        if text != 'ply':
            raise FormatError(self.path, number, "'ply' (a PLY file's first line)",
                              line=_shown(text))
        self.byte_order = False  # not seen yet
        # elements: [name, count, line number, properties]; a property is
        # (name, numpy type) or (name, count type, item type) for a list
        self.elements = []
        while True:
            number, text = header.next_line()
            words = text.split()
            if not words or words[0] in ('comment', 'obj_info'):
                continue
            key = words[0]
            if key == 'format':
                if (self.byte_order is not False or len(words) != 3
                        or words[1] not in _PLY_FORMATS or words[2] != '1.0'):
                    raise FormatError(self.path, number, 'one format line: format ascii 1.0, '
                                      'binary_little_endian 1.0 or binary_big_endian 1.0',
                                      line=_shown(text))
                self.byte_order = _PLY_FORMATS[words[1]]
            elif key == 'element':
                if len(words) != 3:
                    raise FormatError(self.path, number, 'element <name> <count>',
                                      line=_shown(text))
                count = _unsigned(self.path, number, words[2],
                                  'element <name> <count (an integer >= 0)>', text)
                self.elements.append([words[1], count, number, []])
            elif key == 'property':
                self._property(number, text, words)
            elif key == 'end_header':
                break
            else:
                raise FormatError(self.path, number, 'a PLY header line (format, element, '
                                  'property, comment, obj_info or end_header)',
                                  line=_shown(text))
        self.end_line = number
        self.data_start = header.data_start
        if self.byte_order is False:
            raise FormatError(self.path, number, 'a format line before end_header',
                              detail='the header has none')
        vertices = [i for i, e in enumerate(self.elements) if e[0] == 'vertex']
        if len(vertices) != 1:
            raise FormatError(self.path, number, 'one element vertex before end_header',
                              detail='the header has %d' % len(vertices))
        self.vertex = vertices[0]
        _, self.count, vertex_line, properties = self.elements[self.vertex]
        names = [p[0] for p in properties]
        self.columns = {}
        for axis in 'xyz':
            where = [i for i, name in enumerate(names) if name == axis]
            if len(where) != 1:
                raise FormatError(self.path, vertex_line, 'element vertex with the properties '
                                  'x, y and z, each once',
                                  detail='%s %s' % (axis, 'is missing' if not where else
                                                    'is there %d times' % len(where)))
            prop = properties[where[0]]
            if len(prop) != 2 or prop[1] not in ('f4', 'f8'):
                raise FormatError(self.path, vertex_line, 'vertex x, y and z of type float, '
                                  'double, float32 or float64',
                                  detail='%s is %s' % (axis, 'a list' if len(prop) != 2 else
                                                       prop[1]))
            self.columns[axis] = where[0]
        if any(len(p) != 2 for p in properties):
            raise FormatError(self.path, vertex_line, 'vertex properties of one value each',
                              detail='%s is a list' % next(p[0] for p in properties if len(p) != 2))

    def _property(self, number, text, words):
        if not self.elements:
            raise FormatError(self.path, number, 'an element line before its properties',
                              line=_shown(text))
        types = '/'.join(sorted(set(_PLY_TYPES)))
        if len(words) == 3 and words[1] in _PLY_TYPES:
            prop = (words[2], _PLY_TYPES[words[1]])
        elif (len(words) == 5 and words[1] == 'list' and words[2] in _PLY_TYPES
              and words[3] in _PLY_TYPES and _PLY_TYPES[words[2]][0] in 'iu'):
            prop = (words[4], _PLY_TYPES[words[2]], _PLY_TYPES[words[3]])
        else:
            raise FormatError(self.path, number, 'property <type> <name> or property list '
                              '<integer type> <type> <name>, a type one of %s' % types,
                              line=_shown(text))
        self.elements[-1][3].append(prop)

    def _read_ascii(self):
        # one line a row, in ASCII as every writer does it
        before = sum(e[1] for e in self.elements[:self.vertex])
        properties = self.elements[self.vertex][3]
        return _ascii_points(self.path, self.data, self.data_start, self.end_line + 1, before,
                             self.count, len(properties),
                             'the %d vertex properties (%s) a line'
                             % (len(properties), ' '.join(p[0] for p in properties)),
                             [self.columns[a] for a in 'xyz'],
                             [properties[self.columns[a]][1] for a in 'xyz'])

    def _read_binary(self):
        order = self.byte_order
        offset = self.data_start
        for name, count, number, properties in self.elements[:self.vertex]:
            offset = self._skip_element(offset, name, count, properties)
        properties = self.elements[self.vertex][3]
        sizes = [np.dtype(p[1]).itemsize for p in properties]
        row = sum(sizes)
        needed = self.count * row
        available = len(self.data) - offset
        if available < needed:
            raise FormatError(self.path, self.end_line, '%d vertices of %d bytes (%d bytes)'
                              % (self.count, row, needed),
                              detail='the file has %d bytes from byte %d' % (available, offset))
        starts = _starts(sizes)
        dtype = np.dtype({'names': ['x', 'y', 'z'],
                          'formats': [order + properties[self.columns[a]][1] for a in 'xyz'],
                          'offsets': [int(starts[self.columns[a]]) for a in 'xyz'],
                          'itemsize': row})
        records = np.frombuffer(self.data, dtype=dtype, count=self.count, offset=offset)
        return _columns(records)

    def _skip_element(self, offset, name, count, properties):
        """The byte offset after `count` rows of element `name` from `offset`. Rows of
        scalars have one size; rows with lists are walked (PLY puts an element before
        vertex rarely, so this loop is over few rows)."""
        order = self.byte_order
        end = len(self.data)
        fixed = all(len(p) == 2 for p in properties)
        if fixed:
            offset += count * sum(np.dtype(p[1]).itemsize for p in properties)
            if offset > end:
                raise FormatError(self.path, self.end_line, '%d rows of element %s before '
                                  'the vertices' % (count, name),
                                  detail='the file ends first')
            return offset
        steps = []
        for p in properties:
            if len(p) == 2:
                steps.append((np.dtype(p[1]).itemsize, None, 0))
            else:
                steps.append((0, struct.Struct(order + np.dtype(p[1]).char),
                              np.dtype(p[2]).itemsize))
        for row in range(count):
            for size, count_type, item in steps:
                if count_type is not None:
                    if offset + count_type.size > end:
                        raise FormatError(self.path, self.end_line, '%d rows of element %s '
                                          'before the vertices' % (count, name),
                                          detail='the file ends in row %d' % row)
                    n = count_type.unpack_from(self.data, offset)[0]
                    if n < 0:
                        raise FormatError(self.path, self.end_line, 'list lengths >= 0 in '
                                          'element %s' % name,
                                          detail='row %d has %d' % (row, n))
                    size = count_type.size + n * item
                offset += size
            if offset > end:
                raise FormatError(self.path, self.end_line, '%d rows of element %s before '
                                  'the vertices' % (count, name),
                                  detail='the file ends in row %d' % row)
        return offset


def _columns(values):
    """(N, 3) float64 of values['x'], ['y'] and ['z'] (float32 or float64 arrays)."""
    points = np.empty((len(values['x']), 3), dtype=np.float64)
    # a float32 signalling NaN (a damaged file's bytes) warns as it widens: it is a NaN
    with np.errstate(invalid='ignore'):
        for k, axis in enumerate('xyz'):
            points[:, k] = values[axis]
    return points


# ------------------------------------------------------------------------ ASCII data

def _line_ends(data, start, end):
    """Byte offsets of the line ends ('\\n', or `end` for a last line without one)
    in data[start:end]."""
    ends = np.flatnonzero(np.frombuffer(data, dtype=np.uint8, count=end - start,
                                        offset=start) == 10) + start
    if end > start and data[end - 1] != 10:
        ends = np.append(ends, end)
    return ends


def _ascii_points(path, data, start, first_line, skip, count, ncols, expected, usecols, types):
    """PLY ASCII: `count` rows after `skip` lines from byte `start`; (count, 3) float64
    of the columns `usecols`, each rounded to its numpy type."""
    ends = _line_ends(data, start, len(data))
    if len(ends) < skip + count:
        raise FormatError(path, first_line + len(ends), '%d vertex lines%s'
                          % (count, ' after the %d lines of the elements before them' % skip
                             if skip else ''),
                          detail='the file ends first')
    begin = int(ends[skip - 1]) + 1 if skip else start
    stop = int(ends[skip + count - 1]) if count else begin
    table = _ascii_table(path, data, begin, stop, first_line + skip, count, ncols, expected)
    points = np.empty((count, 3), dtype=np.float64)
    with np.errstate(over='ignore', invalid='ignore'):
        for k in range(3):
            points[:, k] = table[:, usecols[k]].astype(types[k])
    return points


def _ascii_table(path, data, start, end, first_line, rows, ncols, expected):
    """data[start:end] as `rows` lines of `ncols` numbers (blank lines aside): a
    (rows, ncols) float64 array. FormatError naming the first line that is not so."""
    text = data[start:end]
    if rows == 0:
        if text.strip():
            raise FormatError(path, first_line, 'no data lines (the header says 0 points)',
                              line=_shown(text.split(b'\n', 1)[0].decode('latin-1')))
        return np.empty((0, ncols), dtype=np.float64)
    try:
        with warnings.catch_warnings():
            # blank text: no rows, which the shape check below reports
            warnings.simplefilter('ignore', UserWarning)
            table = np.loadtxt(io.BytesIO(text), dtype=np.float64, comments=None, ndmin=2,
                               encoding='latin-1')
    except ValueError as e:
        _ascii_error(path, text, first_line, rows, ncols, expected, str(e))
    if table.shape != (rows, ncols):
        _ascii_error(path, text, first_line, rows, ncols, expected,
                     '%d lines of %d values' % table.shape)
    return table


def _ascii_error(path, text, first_line, rows, ncols, expected, reason):
    """Raise the FormatError for ASCII data that numpy refused: the first line of the
    wrong shape or with a value that is not a number (a loop over lines: only on the way
    to an error)."""
    seen = 0
    last = first_line - 1  # the last line with values
    for number, raw in enumerate(text.split(b'\n'), start=first_line):
        line = raw.decode('latin-1').rstrip('\r')
        values = line.split()
        if not values:
            continue
        seen += 1
        last = number
        if seen > rows:
            raise FormatError(path, number, '%d data lines (as the header says), then the '
                              'end of the file' % rows, line=_shown(line))
        if len(values) != ncols:
            raise FormatError(path, number, expected, line=_shown(line),
                              detail='%d values' % len(values))
        for v in values:
            try:
                float(v)
            except ValueError:
                raise FormatError(path, number, expected, line=_shown(line),
                                  detail='%r is not a number' % _shown(v, 20)) from None
    if seen < rows:  # named by the line the next point should have been on
        raise FormatError(path, last + 1, '%d data lines (as the header says)' % rows,
                          detail='the file ends after %d' % seen)
    raise FormatError(path, first_line, expected,
                      detail=reason.encode('unicode_escape').decode('ascii')[:200])


# ------------------------------------------------------------------------------ writing

def write_point_cloud(path, cloud, data='binary', dtype='float32'):
    """Write `cloud` (a `cloud.Cloud`, or an (N, 3) array of points) to `path`, atomically,
    in the format its extension names: .pcd with `data` 'binary' (default),
    'binary_compressed' or 'ascii'; .ply with 'binary' (binary_little_endian, default) or
    'ascii'. x y z as `dtype` 'float32' (default: PCD F 4, PLY float) or 'float64'
    (F 8, double). ConfigError (a SubtScoringError) for an unknown extension or option."""
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext not in FORMATS:
        raise ConfigError('%s: cannot write a point cloud there: formats known: %s'
                          % (path, _known_formats()))
    kinds = _PCD_DATA if ext == '.pcd' else ('ascii', 'binary')
    if data not in kinds:
        raise ConfigError('%s: data=%r: a %s file is written as %s' % (
            path, data, ext[1:].upper(), ', '.join(kinds)))
    try:
        dtype = np.dtype(dtype)
    except TypeError:
        dtype = None
    if dtype not in (np.dtype(np.float32), np.dtype(np.float64)):
        raise ConfigError('%s: dtype=%r: points are written as float32 or float64'
                          % (path, dtype))
    points = cloud.points if isinstance(cloud, Cloud) else Cloud(cloud).points
    values = points.astype(dtype.newbyteorder('<'))
    if ext == '.pcd':
        chunks = _pcd_chunks(values, data)
    else:
        chunks = _ply_chunks(values, data)
    write_bytes_atomic(path, chunks)


def _pcd_chunks(values, data):
    n = len(values)
    size = values.dtype.itemsize
    header = ('# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\n'
              'SIZE {0} {0} {0}\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {1}\nHEIGHT 1\n'
              'VIEWPOINT 0 0 0 1 0 0 0\nPOINTS {1}\nDATA {2}\n').format(size, n, data)
    yield header.encode('ascii')
    if data == 'ascii':
        yield from _ascii_lines(values)
    elif data == 'binary':
        yield _bytes_of(values)
    else:
        from .. import _cloud_io
        columns = np.ascontiguousarray(values.T)  # x of every point, then y, then z
        stream = _cloud_io.lzf_compress(_bytes_of(columns))
        yield struct.pack('<II', len(stream), columns.nbytes)
        yield stream


def _ply_chunks(values, data):
    kind = 'float' if values.dtype.itemsize == 4 else 'double'
    header = ('ply\nformat {0} 1.0\ncomment subt_scoring\nelement vertex {1}\n'
              'property {2} x\nproperty {2} y\nproperty {2} z\nend_header\n').format(
                  'ascii' if data == 'ascii' else 'binary_little_endian', len(values), kind)
    yield header.encode('ascii')
    if data == 'ascii':
        yield from _ascii_lines(values)
    else:
        yield _bytes_of(values)


def _bytes_of(values):
    """An array's bytes in C order, as a flat uint8 array (no copy when contiguous)."""
    return np.ascontiguousarray(values).reshape(-1).view(np.uint8)


def _ascii_lines(values):
    """The points as text lines, in chunks: %.9g (float32) or %.17g (float64) read back
    to the same value."""
    line = ('%.9g %.9g %.9g\n' if values.dtype.itemsize == 4 else '%.17g %.17g %.17g\n')
    for i in range(0, len(values), _ASCII_CHUNK_ROWS):
        chunk = values[i:i + _ASCII_CHUNK_ROWS]
        yield ((line * len(chunk)) % tuple(chunk.ravel().tolist())).encode('ascii')
