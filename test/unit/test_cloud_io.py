"""maps.cloud_io: PCD and PLY clouds read and written, and checked against other tools.

The readers are checked on files PCL's command-line tools (Debian's pcl-tools) and
open3d (Debian's python3-open3d) wrote from clouds whose coordinates are known exactly
(eighths of a metre below 1000 m: exact in float32 and in the 6 significant digits
open3d's ASCII PLY keeps); the writers by those tools reading our files. Damaged files
of each kind must be read or refused with a FormatError, never crash.
"""

import progress  # (test/progress.py: no deadline, a stall)
import os
import shutil
import struct
import subprocess
import textwrap

import numpy as np
import pytest

from conftest import run_damage_script
from subt_scoring import _cloud_io
from subt_scoring.errors import FormatError, SubtScoringError
from subt_scoring.core.cloud import Cloud
from subt_scoring.maps.cloud_io import read_point_cloud, write_point_cloud

KINDS = [('pcd', 'ascii'), ('pcd', 'binary'), ('pcd', 'binary_compressed'), ('ply', 'ascii'),
         ('ply', 'binary')]
PCL_MISSING = 'PCL tools are not installed (Debian: apt-get install pcl-tools; make system does)'
needs_pcl = pytest.mark.skipif(shutil.which('pcl_convert_pcd_ascii_binary') is None,
                               reason=PCL_MISSING)


def known_points(n=300, seed=0):
    """(n, 3) points in eighths of a metre, |v| < 1000: exact in float32 and in 6 digits."""
    rng = np.random.default_rng(seed)
    return rng.integers(-7999, 8000, size=(n, 3)) / 8.0


def open3d():
    try:
        import open3d as o3d
    except ImportError as e:
        pytest.skip('open3d is not importable (%s; Debian: apt-get install python3-open3d; '
                    'make system does)' % e)
    return o3d


def pcl(*args):
    """Run a PCL tool; its output, or the test fails with it."""
    run = progress.run([str(a) for a in args], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    assert run.returncode == 0, run.stdout
    return run.stdout


def header_of(path):
    with open(path, 'rb') as f:
        head = f.read(2000)
    end = head.find(b'end_header') if head.startswith(b'ply') else head.find(b'\nDATA ')
    return head[:head.find(b'\n', end + 1) + 1].decode('ascii')


def pcl_ascii_values(path, tmp_path):
    """The points of a PCD file as PCL reads them: PCL rewrites it as ASCII with 9 digits
    and numpy (not our reader) parses the lines."""
    out = tmp_path / ('pcl_ascii_%s' % os.path.basename(str(path)))
    pcl('pcl_convert_pcd_ascii_binary', path, out, 0, 9)
    text = out.read_text()
    return np.loadtxt(text.split('DATA ascii\n', 1)[1].splitlines(), ndmin=2)


# ----------------------------------------------------------------------- round trips

@pytest.mark.parametrize('ext,data', KINDS)
@pytest.mark.parametrize('dtype', ['float32', 'float64'])
def test_round_trip(tmp_path, ext, data, dtype):
    points = np.random.default_rng(1).normal(scale=300.0, size=(1000, 3))
    path = str(tmp_path / ('cloud.' + ext))
    write_point_cloud(path, Cloud(points, frame='darpa'), data=data, dtype=dtype)
    cloud = read_point_cloud(path)
    assert np.array_equal(cloud.points, points.astype(dtype).astype(np.float64))
    assert (cloud.dropped, cloud.source, cloud.frame) == (0, path, '')
    assert os.listdir(str(tmp_path)) == ['cloud.' + ext]  # no temporary file left


def test_defaults_are_binary_float32(tmp_path):
    points = known_points(10)
    write_point_cloud(str(tmp_path / 'a.pcd'), points)
    write_point_cloud(str(tmp_path / 'a.ply'), points)
    pcd, ply = header_of(tmp_path / 'a.pcd'), header_of(tmp_path / 'a.ply')
    assert 'SIZE 4 4 4\nTYPE F F F\n' in pcd and pcd.endswith('DATA binary\n')
    assert 'format binary_little_endian 1.0\n' in ply and 'property float x\n' in ply
    assert os.path.getsize(tmp_path / 'a.pcd') == len(pcd) + 10 * 12


@pytest.mark.parametrize('ext,data', KINDS)
def test_nan_and_inf_points_are_dropped_and_counted(tmp_path, ext, data):
    points = known_points(20)
    points[3, 0] = np.nan
    points[7, 2] = np.inf
    points[8, :] = -np.inf
    path = str(tmp_path / ('cloud.' + ext))
    write_point_cloud(path, points, data=data)
    cloud = read_point_cloud(path)
    assert cloud.dropped == 3
    assert np.array_equal(cloud.points, np.delete(points, [3, 7, 8], axis=0))


@pytest.mark.parametrize('ext,data', KINDS)
def test_empty_cloud(tmp_path, ext, data):
    path = str(tmp_path / ('empty.' + ext))
    write_point_cloud(path, np.empty((0, 3)), data=data)
    cloud = read_point_cloud(path)
    assert cloud.points.shape == (0, 3) and cloud.dropped == 0


def test_write_replaces_atomically_and_refuses_what_it_cannot_write(tmp_path):
    path = tmp_path / 'map.pcd'
    write_point_cloud(str(path), known_points(5))
    before = path.read_bytes()
    for name, kwargs, match in [
            ('map.pcd', {'data': 'zip'}, r'map.pcd: data=.zip.: a PCD file is written as ascii, '
                                         r'binary, binary_compressed'),
            ('map.ply', {'data': 'binary_compressed'}, r'a PLY file is written as ascii, binary'),
            ('map.pcd', {'dtype': 'int32'}, r'points are written as float32 or float64'),
            ('map.xyz', {}, r'map.xyz: cannot write a point cloud there: formats known: \.pcd '
                            r'PCD .*\.ply PLY')]:
        with pytest.raises(SubtScoringError, match=match):
            write_point_cloud(str(tmp_path / name), known_points(5), **kwargs)
    assert path.read_bytes() == before
    assert sorted(os.listdir(str(tmp_path))) == ['map.pcd']
    write_point_cloud(str(path), known_points(7), data='ascii')
    assert len(read_point_cloud(str(path))) == 7


# ----------------------------------------------------------------------- LZF

def test_lzf_round_trips():
    rng = np.random.default_rng(2)
    for data in [b'', b'a', b'ab' * 1000, bytes(100000), rng.bytes(20000),
                 rng.integers(0, 3, 50000).astype(np.uint8).tobytes(),
                 np.cumsum(rng.normal(size=30000)).astype(np.float32).tobytes()]:
        stream = _cloud_io.lzf_compress(data)
        assert _cloud_io.lzf_decompress(stream, len(data)).tobytes() == data
    assert len(_cloud_io.lzf_compress(bytes(100000))) < 1500


def test_lzf_decompresses_the_format_as_described():
    """Hand-made streams, not ours: a literal run, a short back-reference, a long one
    (length byte) overlapping what it writes."""
    stream = bytes([2]) + b'abc'                # literal run of 3
    stream += bytes([(1 << 5) | 0, 2])          # copy 3 from 3 back: abc
    stream += bytes([(7 << 5) | 0, 10, 0])      # copy 7 + 10 + 2 = 19 from 1 back: c...
    assert _cloud_io.lzf_decompress(stream, 3 + 3 + 19).tobytes() == b'abcabc' + b'c' * 19
    far = bytes([31]) + bytes(range(32)) + bytes([(2 << 5) | 0, 31])  # copy 4 from 32 back
    assert _cloud_io.lzf_decompress(far, 36).tobytes() == bytes(range(32)) + bytes(range(4))


@pytest.mark.parametrize('stream,size,match', [
    (bytes([5]) + b'abc', 6, 'a literal run of 6 bytes at stream byte 0, only 3 bytes of stream'),
    (bytes([2]) + b'abc', 2, 'literal run at stream byte 0 goes past the stated size'),
    (bytes([2]) + b'abc' + bytes([0x20, 3]), 6, 'to 4 bytes back, only 3 bytes decompressed'),
    (bytes([2]) + b'abc' + bytes([0x20]), 6, "offset byte at stream byte 4, the stream ends"),
    (bytes([2]) + b'abc' + bytes([0xe0]), 30, "length byte at stream byte 4, the stream ends"),
    (bytes([2]) + b'abc' + bytes([0x20, 0]), 5, 'goes past the stated size'),
    (bytes([2]) + b'abc', 4, 'the stream ends after 3 bytes of the stated 4'),
])
def test_lzf_refuses_damaged_streams(stream, size, match):
    with pytest.raises(ValueError, match=match):
        _cloud_io.lzf_decompress(stream, size)


# ----------------------------------------------------------------------- PCL's files

@pytest.fixture
def pcl_cloud(tmp_path):
    """(known points, a PCD file pcl_xyz2pcd made of them: PCL's binary_compressed)."""
    points = known_points()
    xyz = tmp_path / 'points.xyz'
    xyz.write_text(''.join('%.3f %.3f %.3f\n' % tuple(p) for p in points))
    pcl('pcl_xyz2pcd', xyz, tmp_path / 'pcl.pcd')
    return points, tmp_path / 'pcl.pcd'


@needs_pcl
@pytest.mark.parametrize('mode,data', [(0, 'ascii'), (1, 'binary'), (2, 'binary_compressed')])
def test_reads_pcl_pcd(tmp_path, pcl_cloud, mode, data):
    points, source = pcl_cloud
    out = tmp_path / ('pcl_%s.pcd' % data)
    pcl('pcl_convert_pcd_ascii_binary', source, out, mode)
    assert header_of(out).endswith('DATA %s\n' % data)
    cloud = read_point_cloud(str(out))
    assert np.array_equal(cloud.points, points) and cloud.dropped == 0


@needs_pcl
@pytest.mark.parametrize('mode,data', [(0, 'ascii'), (1, 'binary'), (2, 'binary_compressed')])
def test_reads_pcl_pcd_with_normals_before_xyz(tmp_path, pcl_cloud, mode, data):
    """pcl_normal_estimation's PointNormal cloud: FIELDS normal_x ... curvature x y z."""
    points, source = pcl_cloud
    normals = tmp_path / 'normals.pcd'
    pcl('pcl_normal_estimation', source, normals, '-k', 8)
    out = tmp_path / ('normals_%s.pcd' % data)
    pcl('pcl_convert_pcd_ascii_binary', normals, out, mode, 9)
    assert 'FIELDS normal_x normal_y normal_z curvature x y z\n' in header_of(out)
    assert np.array_equal(read_point_cloud(str(out)).points, points)


ORGANIZED = textwrap.dedent('''\
    # organized (3 x 2), x y z among fields of other types, sizes and counts
    VERSION 0.7
    FIELDS intensity x label y z descriptor
    SIZE 4 4 1 8 4 2
    TYPE F F U F F I
    COUNT 1 1 1 1 1 5
    WIDTH 3
    HEIGHT 2
    VIEWPOINT 0 0 0 1 0 0 0
    POINTS 6
    DATA ascii
    0.5 1.5 7 -2.25 3.125 1 2 3 4 5
    0.5 nan 7 nan nan 1 2 3 4 5
    0.25 -10.125 255 20.5 -30.75 -1 -2 -3 -4 -5
    1 0 0 0 0 0 0 0 0 0
    2 1 1 1 inf 1 1 1 1 1
    3 99.875 3 -99.875 0.125 9 9 9 9 9
    ''')
ORGANIZED_POINTS = [[1.5, -2.25, 3.125], [-10.125, 20.5, -30.75], [0, 0, 0],
                    [99.875, -99.875, 0.125]]


@needs_pcl
@pytest.mark.parametrize('mode,data', [(0, 'ascii'), (1, 'binary'), (2, 'binary_compressed')])
def test_reads_pcl_organized_cloud_with_other_fields(tmp_path, mode, data):
    source = tmp_path / 'organized.pcd'
    source.write_text(ORGANIZED)
    out = tmp_path / ('organized_%s.pcd' % data)
    pcl('pcl_convert_pcd_ascii_binary', source, out, mode)
    header = header_of(out)
    assert 'HEIGHT 2\n' in header and 'COUNT 1 1 1 1 1 5\n' in header
    assert header.endswith('DATA %s\n' % data)
    cloud = read_point_cloud(str(out))
    assert cloud.points.tolist() == ORGANIZED_POINTS and cloud.dropped == 2


@needs_pcl
def test_viewpoint_is_applied_as_pcl_transform_from_viewpoint(tmp_path, pcl_cloud):
    points, source = pcl_cloud
    half = 0.35  # half the angle, about the unit axis (0.3, -0.4, sqrt(0.75))
    q = np.array([np.cos(half), 0.3 * np.sin(half), -0.4 * np.sin(half),
                  np.sqrt(0.75) * np.sin(half)])
    t = np.array([10.5, -3.25, 2.0])
    viewed = tmp_path / 'viewed.pcd'
    pcl('pcl_pcd_change_viewpoint', source, viewed, '-viewpoint',
        ','.join('%.9f' % v for v in np.concatenate([t, q])))
    line = next(line for line in header_of(viewed).splitlines() if line.startswith('VIEWPOINT'))
    written = np.array(line.split()[1:], dtype=float)  # PCL keeps 6 digits
    np.testing.assert_allclose(written, np.concatenate([t, q]), atol=1e-5)
    moved = tmp_path / 'moved.pcd'
    pcl('pcl_transform_from_viewpoint', viewed, moved)
    t = written[:3]
    w, x, y, z = written[3:] / np.linalg.norm(written[3:])
    rotation = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    ours = read_point_cloud(str(viewed)).points
    # PCL transforms in float32 and stores float32: within a few float32 steps of 1000 m
    np.testing.assert_allclose(ours, read_point_cloud(str(moved)).points, rtol=0, atol=5e-4)
    np.testing.assert_allclose(ours, points @ rotation.T + t, rtol=0, atol=1e-9)


@needs_pcl
@pytest.mark.parametrize('mode,data', [(0, 'ascii'), (1, 'binary_little_endian')])
def test_reads_pcl_ply_with_its_face_and_camera_elements(tmp_path, pcl_cloud, mode, data):
    points, source = pcl_cloud
    out = tmp_path / ('pcl_%s.ply' % mode)
    pcl('pcl_pcd2ply', '-format', mode, source, out)
    header = header_of(out)
    assert 'format %s 1.0\n' % data in header
    assert header.index('element vertex') < header.index('element face') < \
        header.index('element camera')
    cloud = read_point_cloud(str(out))
    assert np.array_equal(cloud.points, points) and cloud.dropped == 0


@needs_pcl
@pytest.mark.parametrize('data', ['ascii', 'binary', 'binary_compressed'])
@pytest.mark.parametrize('dtype', ['float32', 'float64'])
def test_pcl_reads_our_pcd(tmp_path, data, dtype):
    points = known_points()
    path = tmp_path / 'ours.pcd'
    write_point_cloud(str(path), points, data=data, dtype=dtype)
    assert np.array_equal(pcl_ascii_values(path, tmp_path), points)


@needs_pcl
@pytest.mark.parametrize('data', ['ascii', 'binary'])
@pytest.mark.parametrize('dtype', ['float32', 'float64'])
def test_pcl_reads_our_ply(tmp_path, data, dtype):
    points = known_points()
    path = tmp_path / 'ours.ply'
    write_point_cloud(str(path), points, data=data, dtype=dtype)
    pcl('pcl_ply2pcd', path, tmp_path / 'from_ply.pcd')
    assert np.array_equal(pcl_ascii_values(tmp_path / 'from_ply.pcd', tmp_path), points)


# ----------------------------------------------------------------------- open3d's files

def open3d_cloud(o3d, points):
    rng = np.random.default_rng(3)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    cloud.normals = o3d.utility.Vector3dVector(rng.normal(size=points.shape))
    cloud.colors = o3d.utility.Vector3dVector(rng.random(size=points.shape))
    return cloud


@pytest.mark.parametrize('name,options,data', [
    ('a.pcd', {'write_ascii': True}, 'DATA ascii'),
    ('b.pcd', {}, 'DATA binary\n'),
    ('c.pcd', {'compressed': True}, 'DATA binary_compressed'),
    ('a.ply', {'write_ascii': True}, 'format ascii 1.0'),
    ('b.ply', {}, 'format binary_little_endian 1.0')])
def test_reads_open3d_files_with_normals_and_colours(tmp_path, name, options, data):
    o3d = open3d()
    points = known_points()
    path = str(tmp_path / name)
    assert o3d.io.write_point_cloud(path, open3d_cloud(o3d, points), **options)
    header = header_of(path)
    assert data in header and ('normal_x' in header or 'property double nx' in header)
    cloud = read_point_cloud(path)
    assert np.array_equal(cloud.points, points) and cloud.dropped == 0


OPEN3D_F8 = pytest.mark.xfail(strict=True, reason='open3d 0.16 reads binary PCD of F 8 x y z as '
                              'zeros, PCL\'s files too (test_pcl_reads_our_pcd checks ours)')


@pytest.mark.parametrize('ext,data,dtype', [
    pytest.param(ext, data, dtype, marks=[OPEN3D_F8] if (ext, dtype) == ('pcd', 'float64')
                 and data != 'ascii' else [])
    for ext, data in KINDS for dtype in ('float32', 'float64')])
def test_open3d_reads_our_files(tmp_path, ext, data, dtype):
    o3d = open3d()
    points = known_points()
    path = str(tmp_path / ('ours.' + ext))
    write_point_cloud(path, points, data=data, dtype=dtype)
    assert np.array_equal(np.asarray(o3d.io.read_point_cloud(path).points), points)


# ----------------------------------------------------------------------- PLY by hand

def ply_file(order, points, before_vertex=True):
    """A PLY file (order '<', '>' or 'ascii') with a face element of list properties
    before and after the vertices, and vertex properties of every size around x y z."""
    faces = [[0, 1, 2], [2, 3, 0, 1], []]
    header = ['ply', 'format %s 1.0' % {'<': 'binary_little_endian', '>': 'binary_big_endian',
                                         'ascii': 'ascii'}[order],
              'comment by hand', 'obj_info test']
    face = ['element face %d' % len(faces), 'property uchar flags',
            'property list uchar int vertex_indices', 'property list ushort double weights',
            'property short tag']
    vertex = ['element vertex %d' % len(points), 'property uint8 red', 'property double z',
              'property int16 a', 'property float32 x', 'property uint b', 'property float64 y',
              'property char c']
    header += (face + vertex if before_vertex else vertex + face) + ['end_header']
    text = ('\n'.join(header) + '\n').encode('ascii')

    def face_rows():
        if order == 'ascii':
            return b''.join(('7 %d %s %d %s 3\n' % (len(f), ' '.join(map(str, f)), len(f),
                                                     ' '.join('0.5' for _ in f))).encode()
                            for f in faces)
        return b''.join(struct.pack(order + 'BB%di' % len(f), 7, len(f), *f)
                        + struct.pack(order + 'H%dd' % len(f), len(f), *[0.5] * len(f))
                        + struct.pack(order + 'h', 3) for f in faces)

    if order == 'ascii':
        rows = b''.join(('200 %r -5 %r 70000 %r -1\n' % (p[2], p[0], p[1])).encode()
                        for p in points)
    else:
        rows = b''.join(struct.pack(order + 'Bdhf' + 'Idb', 200, p[2], -5, p[0], 70000, p[1], -1)
                        for p in points)
    return text + (face_rows() + rows if before_vertex else rows + face_rows())


@pytest.mark.parametrize('order', ['<', '>', 'ascii'])
@pytest.mark.parametrize('before_vertex', [True, False])
def test_ply_vertices_among_other_elements(tmp_path, order, before_vertex):
    points = known_points(50)
    path = tmp_path / 'hand.ply'
    path.write_bytes(ply_file(order, points, before_vertex))
    assert np.array_equal(read_point_cloud(str(path)).points, points)


def test_told_by_content_then_extension(tmp_path):
    points = known_points(5)
    write_point_cloud(str(tmp_path / 'a.ply'), points)
    os.rename(str(tmp_path / 'a.ply'), str(tmp_path / 'really_ply.pcd'))
    assert np.array_equal(read_point_cloud(str(tmp_path / 'really_ply.pcd')).points, points)
    write_point_cloud(str(tmp_path / 'b.pcd'), points)
    os.rename(str(tmp_path / 'b.pcd'), str(tmp_path / 'survey.bin'))
    assert np.array_equal(read_point_cloud(str(tmp_path / 'survey.bin')).points, points)
    (tmp_path / 'notes.txt').write_text('hello\n')
    with pytest.raises(SubtScoringError, match=r'notes.txt: not a point cloud file .*formats '
                                               r'known: \.pcd PCD .*\.ply PLY'):
        read_point_cloud(str(tmp_path / 'notes.txt'))
    (tmp_path / 'notes.ply').write_text('hello\n')
    with pytest.raises(FormatError, match=r"notes.ply:1: expected 'ply' \(a PLY file's first "
                                          r"line\): 'hello'"):
        read_point_cloud(str(tmp_path / 'notes.ply'))
    with pytest.raises(SubtScoringError, match='missing.pcd: no such file'):
        read_point_cloud(str(tmp_path / 'missing.pcd'))


# ----------------------------------------------------------------------- bad files

PCD = textwrap.dedent('''\
    # .PCD v0.7 - Point Cloud Data file format
    VERSION 0.7
    FIELDS x y z
    SIZE 4 4 4
    TYPE F F F
    COUNT 1 1 1
    WIDTH 2
    HEIGHT 1
    VIEWPOINT 0 0 0 1 0 0 0
    POINTS 2
    DATA ascii
    ''').encode()
PLY = (b'ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\n'
       b'property float y\nproperty float z\nend_header\n')


def compressed(stream, size):
    return PCD.replace(b'DATA ascii', b'DATA binary_compressed') + struct.pack(
        '<II', len(stream), size) + stream


@pytest.mark.parametrize('name,content,match', [
    ('short.pcd', PCD + b'1 2 3\n', r'short.pcd:13: expected 2 data lines \(as the header says\), '
                                    r'the file ends after 1'),
    ('long.pcd', PCD + b'1 2 3\n4 5 6\n7 8 9\n', r'long.pcd:14: expected 2 data lines .*: .7 8 9.'),
    ('columns.pcd', PCD + b'1 2 3\n4 5\n', r'columns.pcd:13: expected the 3 values of FIELDS x y z '
                                           r'\(COUNT 1 1 1\) a line, 2 values: .4 5.'),
    ('word.pcd', PCD + b'1 2 3\n4 five 6\n', r"word.pcd:13: expected .*'five' is not a number"),
    ('kind.pcd', PCD.replace(b'DATA ascii', b'DATA zip'),
     r"kind.pcd:11: expected DATA ascii, binary or binary_compressed: 'DATA zip'"),
    ('noz.pcd', PCD.replace(b'FIELDS x y z', b'FIELDS x y w'),
     r'noz.pcd:3: expected FIELDS with x, y and z, each once, z is missing'),
    ('type.pcd', PCD.replace(b'TYPE F F F', b'TYPE F F U'),
     r'type.pcd:5: expected x, y and z of TYPE F and SIZE 4 or 8, z is U 4'),
    ('size.pcd', PCD.replace(b'SIZE 4 4 4', b'SIZE 4 4'),
     r'size.pcd:4: expected SIZE and one byte size .*, 2 values for 3 fields'),
    ('points.pcd', PCD.replace(b'POINTS 2', b'POINTS 3'),
     r"points.pcd:10: expected POINTS equal to WIDTH x HEIGHT \(2 x 1 = 2\): 'POINTS 3'"),
    ('width.pcd', PCD.replace(b'WIDTH 2', b'WIDTH two'), r'width.pcd:7: expected WIDTH and the '
                                                         r'number of points a row'),
    ('huge.pcd', PCD.replace(b'WIDTH 2', b'WIDTH ' + b'9' * 5000),
     r"huge.pcd:7: expected WIDTH and the number of points a row .*: 'WIDTH 999.*\.\.\.'"),
    ('keyword.pcd', PCD.replace(b'HEIGHT 1', b'HEIGHX 1'),
     r"keyword.pcd:8: expected a PCD header line \(VERSION, .*\): 'HEIGHX 1'"),
    ('twice.pcd', PCD.replace(b'HEIGHT 1', b'WIDTH 2'), r'twice.pcd:8: expected one WIDTH line'),
    ('nodata.pcd', PCD.replace(b'DATA ascii\n', b''),
     r'nodata.pcd:10: expected the PCD header to go on, the file ends after 10 lines'),
    ('view.pcd', PCD.replace(b'0 0 0 1 0 0 0', b'0 0 0 2 0 0 0'),
     r'view.pcd:9: expected VIEWPOINT .* the quaternion has norm 2'),
    ('binary.pcd', PCD.replace(b'DATA ascii', b'DATA binary') + bytes(23),
     r'binary.pcd:11: expected 2 points of 12 bytes \(24 bytes\) after the header, the file '
     r'has 23'),
    ('lzf.pcd', compressed(bytes([0x20, 5]), 24),
     r'lzf.pcd:11: expected a binary_compressed block that decompresses to 2 points x 12 bytes'
     r' = 24 bytes, LZF: a back-reference at stream byte 0 to 6 bytes back'),
    ('lzfsize.pcd', compressed(_cloud_io.lzf_compress(bytes(24)), 25),
     r'lzfsize.pcd:11: expected .* = 24 bytes, its header states 25 bytes'),
    ('lzfshort.pcd', compressed(bytes([23]) + bytes(20), 24),
     r'lzfshort.pcd:11: expected .*LZF: a literal run of 24 bytes at stream byte 0, only 20'),
    ('lzfcut.pcd', compressed(bytes([23]) + bytes(24), 24)[:-3],
     r'lzfcut.pcd:11: expected the two sizes and an LZF stream of 25 bytes'),
    ('binary.ply', PLY + bytes(20), r'binary.ply:7: expected 2 vertices of 12 bytes \(24 bytes\)'),
    ('novertex.ply', PLY.replace(b'vertex', b'point'),
     r'novertex.ply:7: expected one element vertex before end_header, the header has 0'),
    ('format.ply', PLY.replace(b'binary_little_endian', b'binary_middle_endian'),
     r'format.ply:2: expected one format line'),
    ('int.ply', PLY.replace(b'float z', b'int z'),
     r'int.ply:3: expected vertex x, y and z of type float, double, float32 or float64, z is i4'),
    ('list.ply', PLY.replace(b'end_header', b'property list uchar int n\nend_header'),
     r'list.ply:3: expected vertex properties of one value each, n is a list'),
    ('text.ply', PLY.replace(b'binary_little_endian', b'ascii') + b'1 2 3\n',
     r'text.ply:9: expected 2 vertex lines, the file ends first'),
    ('face.ply', PLY.replace(b'element vertex', b'element face 3\nproperty list uchar int i\n'
                                                b'element vertex') + bytes([3, 0]),
     r'face.ply:9: expected 3 rows of element face before the vertices, the file ends in row 0'),
    ('binary.ply', b'ply\r\n\xff\n', r'binary.ply:2: expected a PLY header line of ASCII text'),
])
def test_bad_files_are_one_line_format_errors(tmp_path, name, content, match):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(FormatError, match=match) as error:
        read_point_cloud(str(path))
    assert str(error.value).startswith(str(path) + ':') and '\n' not in str(error.value)


# ----------------------------------------------------------------------- damaged files

_DAMAGE_SCRIPT = textwrap.dedent('''
    import os, sys, warnings
    from damage import damaged_copies
    warnings.simplefilter('error')  # a warning on a damaged file is a failure too
    from subt_scoring.errors import FormatError
    from subt_scoring.core.cloud import Cloud
    from subt_scoring.maps.cloud_io import read_point_cloud
    path, out, seed, count = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    out += os.path.splitext(path)[1]
    with open(path, 'rb') as f:
        data = f.read()
    outcomes = {'read': 0, 'refused': 0}
    for b in damaged_copies(data, seed, count):
        with open(out, 'wb') as f:
            f.write(b)
        try:
            cloud = read_point_cloud(out)
            assert isinstance(cloud, Cloud) and cloud.points.shape[1] == 3
            outcomes['read'] += 1
        except FormatError as e:
            assert str(e).startswith(out + ':') and '\\n' not in str(e), str(e)
            outcomes['refused'] += 1
    print(outcomes['read'], outcomes['refused'])
''')


@pytest.mark.parametrize('ext,data', KINDS + [('ply', 'hand'), ('pcd', 'organized')])
def test_damaged_files_are_read_or_refused_never_crashed_on(tmp_path, ext, data):
    """Copies truncated or with bytes overwritten (SUBT_FUZZ_EXAMPLES of each, 300 in make
    test) of small files of each kind, read in a child process that must not crash."""
    source = tmp_path / ('source.' + ext)
    if data == 'hand':
        source.write_bytes(ply_file('<', known_points(4)))
    elif data == 'organized':
        source.write_text(ORGANIZED)
    else:
        write_point_cloud(str(source), known_points(6), data=data)
    run_damage_script(_DAMAGE_SCRIPT, str(source), str(tmp_path / 'damaged'), 5)
