"""TF from bags and TUM files (subt_scoring.offline.tf_source), without a master.

Bags are written here with rosbag; the C++ reader (subt_scoring._bag_tf) is checked
against rosbag's own message deserialization into the scoring node's tf2_ros buffer
on the sample run, against rosbag's compressed chunks, and against damaged bags.
"""

import math
import os
import textwrap

import numpy as np
import pytest
import rosbag
import rospy
from geometry_msgs.msg import TransformStamped
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from conftest import run_damage_script
from subt_scoring.offline import tf_source
from subt_scoring.errors import FormatError, SubtScoringError
from subt_scoring.offline.tf_source import read_bags, read_tum

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SAMPLE_BAG = os.path.join(REPO, 'artifacts', 'sample_sr.bag')
S = 1000000000
T0 = 1500000000 * S


def tf(stamp_ns, parent, child, xyz=(0.0, 0.0, 0.0), yaw=0.0):
    t = TransformStamped()
    t.header.stamp = rospy.Time(stamp_ns // S, stamp_ns % S)
    t.header.frame_id, t.child_frame_id = parent, child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = xyz
    t.transform.rotation.z, t.transform.rotation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return t


def when(stamp_ns):
    return rospy.Time(stamp_ns // S, stamp_ns % S)


def write_bag(path, messages):
    """messages: (topic, msg, stamp_ns)."""
    with rosbag.Bag(str(path), 'w') as bag:
        for topic, msg, stamp in messages:
            bag.write(topic, msg, when(stamp))
    return str(path)


@pytest.fixture
def run_bag(tmp_path):
    """odom -> base moving 1 m/s in x for 2 s at 10 Hz, the recording team's map (and
    a /chinook/map with a leading slash) in one two-transform message, a camera."""
    msgs = [('/tf_static', TFMessage([tf(T0, 'chinook/base', 'cam', (0.5, 0, 0))]), T0)]
    for k in range(21):
        stamp = T0 + k * S // 10
        msgs.append(('/tf', TFMessage([tf(stamp, 'chinook/odom', 'chinook/base', (k / 10, 0, 0))]),
                     stamp))
        if k % 5 == 0:
            msgs.append(('/tf', TFMessage([tf(stamp, 'map', 'chinook/odom', (100, 0, 0)),
                                           tf(stamp, '/chinook/map', 'x', (1, 0, 0)),
                                           tf(stamp, 'chinook/odom', 'wheel', (0, 1, 0))]), stamp))
    return write_bag(tmp_path / 'run.bag', msgs)


def position(lookup, *args):
    T, error = lookup(*args)
    assert T is not None, error
    return T[:3, 3]


def test_run_bag_is_stripped_like_tf_filter(run_bag):
    b = read_bags([run_bag])
    assert not b.has_frame('map') and not b.has_frame('chinook/map') and not b.has_frame('x')
    assert b.has_frame('wheel')  # same message as the stripped ones, kept
    assert b.stripped == 10 and b.messages == 1 + 21 + 5
    assert (b.first_ns, b.last_ns) == (T0, T0 + 2 * S)
    odom = b.lookup('chinook/odom')
    assert position(odom, 'cam', T0 + S // 4) == pytest.approx([0.75, 0, 0])  # interpolated
    T, error = b.lookup('map')('chinook/base', T0 + S)
    assert T is None and 'map' in error


def test_odometry_only_identity(run_bag):
    b = read_bags([run_bag], identity=('map', 'chinook/odom'))
    assert position(b.lookup('map'), 'chinook/base', T0 + S) == pytest.approx([1.0, 0, 0])


def test_gaps_know_every_identity_added(run_bag):
    """Each robot's odometry-only identity map -> odom is a static link of the TF tree
    the gap check walks: with two robots' identities the first's chain still reaches
    its map (the odometry's 10 Hz samples are the widest gap), as the second's does."""
    b = read_bags([run_bag], identity=('map', 'chinook/odom'))
    b.add_identity('husky/map', 'husky/odom')
    gaps = b.gaps()
    assert gaps.widest_gap('map', 'cam', T0 + S // 20) == (S // 10, 'chinook/odom', 'chinook/base',
                                                          T0, T0 + S // 10)
    assert gaps.widest_gap('map', 'chinook/odom', T0 + S // 20) is None  # static only
    assert gaps.check('map', 'cam', T0 + S // 20, S // 20) != ''


def test_slam_bag_is_taken_as_it_is(run_bag, tmp_path):
    slam = write_bag(tmp_path / 'slam.bag',
                     [('/tf', TFMessage([tf(T0 + k * S, 'map', 'chinook/odom', (k, 0, 0))]),
                       T0 + 5 * S + k) for k in range(3)])
    b = read_bags([run_bag], [slam])
    assert position(b.lookup('map'), 'chinook/base', T0 + S // 2) == pytest.approx([1.0, 0, 0])
    assert (b.first_ns, b.last_ns) == (T0, T0 + 2 * S)  # the run's span, not the SLAM bag's
    alone = read_bags([], [slam])
    assert (alone.first_ns, alone.last_ns) == (T0 + 5 * S, T0 + 5 * S + 2)


def test_position_lookup_matches_the_node_lookup(run_bag):
    b = read_bags([run_bag])
    node, fast = b.lookup('chinook/odom'), b.position_lookup('chinook/odom', 'cam')
    for k in range(0, 15):  # 0 .. 2 s
        stamp = T0 + k * S // 7
        T1, _ = node('cam', stamp)
        T2, _ = fast(stamp)
        assert np.allclose(T1, T2, atol=1e-12)
    T, error = fast(T0 + 3 * S)
    assert T is None and 'extrapolation' in error


def test_reader_equals_the_node_buffer():
    """The sample bag through rosbag's messages + strip_frames into a tf2_ros buffer, as
    the scoring node fills it during playback: the same lookups, bit for bit."""
    import tf2_ros
    from subt_scoring.ros.ros_conversions import TfLookup, strip_frames
    if not os.path.exists(SAMPLE_BAG):
        pytest.skip('the sample bag is made by make bags')
    reference = tf2_ros.Buffer(cache_time=rospy.Duration(7200), debug=False)
    with rosbag.Bag(SAMPLE_BAG) as bag:
        for topic, msg, _ in bag.read_messages(topics=['/tf', '/tf_static']):
            msg = TFMessage([_real(t) for t in msg.transforms])
            for t in strip_frames(msg, ['map', 'chinook/map']):
                if topic == '/tf':
                    reference.set_transform(t, 'ref')
                else:
                    reference.set_transform_static(t, 'ref')
    ours = read_bags([SAMPLE_BAG], strip=['map', 'chinook/map'])
    a = TfLookup(reference, 'chinook/odom')
    b = ours.lookup('chinook/odom')
    first, last = ours.first_ns, ours.last_ns
    for stamp in np.linspace(first, last, 997).astype(np.int64):
        for frame in ('chinook/base', 'chinook/multisense/left_camera_optical_frame'):
            Ta, ea = a(frame, int(stamp))
            Tb, eb = b(frame, int(stamp))
            assert (Ta is None) == (Tb is None) and ea == eb
            assert np.array_equal(Ta, Tb)


def _real(t):
    """A rosbag (dynamically generated) TransformStamped as geometry_msgs' own class."""
    out = TransformStamped()
    out.header.stamp = rospy.Time(t.header.stamp.secs, t.header.stamp.nsecs)
    out.header.frame_id, out.child_frame_id = t.header.frame_id, t.child_frame_id
    for part in ('translation', 'rotation'):
        src, dst = getattr(t.transform, part), getattr(out.transform, part)
        for axis in dst.__slots__:
            setattr(dst, axis, getattr(src, axis))
    return out


@pytest.mark.parametrize('compression', ['bz2', 'lz4'])
def test_compressed_chunks_read_as_plain_ones(tmp_path, run_bag, compression):
    packed = str(tmp_path / ('run_%s.bag' % compression))
    with rosbag.Bag(run_bag) as src, rosbag.Bag(packed, 'w', compression=compression,
                                                chunk_threshold=512) as dst:
        for topic, msg, t in src.read_messages(raw=True):
            dst.write(topic, msg, t, raw=True)
    with rosbag.Bag(packed) as b:
        assert b.get_compression_info().compression == compression
        assert len(b._chunks) > 3  # several chunks
    plain, other = read_bags([run_bag]), read_bags([packed])
    assert (other.messages, other.transforms, other.stripped) == (plain.messages, plain.transforms,
                                                                  plain.stripped)
    a, b = plain.lookup('chinook/odom'), other.lookup('chinook/odom')
    for k in range(0, 21):
        assert np.array_equal(a('cam', T0 + k * S // 10)[0], b('cam', T0 + k * S // 10)[0])


def heavy_bag(path, compression, blob):
    """1.2 s of 100 Hz odometry TF between 10 Hz messages of `blob` bytes (a LiDAR's
    share of a real bag): each blob closes a chunk, after the TF written before it."""
    from std_msgs.msg import UInt8MultiArray
    big = UInt8MultiArray(data=blob)
    with rosbag.Bag(str(path), 'w', compression=compression) as bag:
        for k in range(121):
            stamp = T0 + k * S // 100
            bag.write('/tf', TFMessage([tf(stamp, 'chinook/odom', 'chinook/base', (k / 100, 0, 0),
                                           0.001 * k)]), when(stamp))
            if k % 10 == 5:
                bag.write('/points', big, when(stamp))
    return str(path)


@pytest.mark.parametrize('compression', ['none', 'lz4', 'bz2'])
def test_only_the_tf_of_a_heavy_bag_is_read(tmp_path, compression):
    """Uncompressed chunks: only the TF records are read (their index says where);
    lz4 and bz2 chunks only as far as their last TF record (here, before the blob
    that closes each chunk). The TF is what was written, whichever way it is read."""
    # random bytes (incompressible: a chunk's stored bytes are its size) for lz4 and
    # none, fewer zeros for bz2, whose compressor is slow
    blob = bytes(1 << 20) if compression == 'bz2' else np.random.default_rng(3).bytes(3 << 20)
    path = heavy_bag(tmp_path / 'heavy.bag', compression, blob)
    with rosbag.Bag(path) as b:
        assert b.get_compression_info().compression == compression
        assert len(b._chunks) >= 12  # several chunks: the reader's threads load them
    b = read_bags([path], strip=[])
    assert b.messages == 121 and b.transforms == 121
    lookup = b.lookup('chinook/odom')
    for k in range(0, 121, 7):
        T, error = lookup('chinook/base', T0 + k * S // 100)
        assert T is not None, error
        assert T[:3, 3] == pytest.approx([k / 100, 0, 0], abs=1e-12)
        assert math.atan2(T[1, 0], T[0, 0]) == pytest.approx(0.001 * k, abs=1e-12)
    size = os.path.getsize(path)
    if compression == 'none':
        assert b.bytes_read < 0.01 * size  # 121 small records and the chunks' index
    elif compression == 'lz4':
        assert b.bytes_read < 0.5 * size  # each chunk's first 1 MB lz4 block of 3 MB


# Run in a child process, so that a crash fails the test instead of ending pytest.
_DAMAGE_SCRIPT = textwrap.dedent('''
    import sys
    from damage import damaged_copies
    from subt_scoring.errors import FormatError
    from subt_scoring.offline.tf_source import read_bags
    path, out, seed, count = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    data = open(path, 'rb').read()
    outcomes = {'read': 0, 'refused': 0}
    for b in damaged_copies(data, seed, count):
        with open(out, 'wb') as f:
            f.write(b)
        try:
            read_bags([out])
            outcomes['read'] += 1
        except FormatError as e:
            assert str(e).startswith(out + ': expected '), str(e)
            outcomes['refused'] += 1
    print(outcomes['read'], outcomes['refused'])
''')


@pytest.mark.parametrize('compression', ['none', 'bz2'])
def test_damaged_bags_are_refused_not_crashed_on(tmp_path, run_bag, compression):
    """Truncated bags and bags with bytes overwritten anywhere (header, chunk records,
    message lengths, index offsets): each is read or refused with a FormatError, in a
    child process that must not crash (rosbag's C++ reader segfaults on some)."""
    source = run_bag
    if compression != 'none':
        source = str(tmp_path / 'packed.bag')
        with rosbag.Bag(run_bag) as src, rosbag.Bag(source, 'w', compression=compression,
                                                    chunk_threshold=512) as dst:
            for topic, msg, t in src.read_messages(raw=True):
                dst.write(topic, msg, t, raw=True)
    run_damage_script(_DAMAGE_SCRIPT, source, str(tmp_path / 'damaged.bag'), 7)


def test_not_a_bag(tmp_path):
    path = tmp_path / 'text.bag'
    path.write_text('hello\n')
    with pytest.raises(FormatError, match='text.bag: expected a ROS bag'):
        read_bags([str(path)])
    with pytest.raises(SubtScoringError, match='missing.bag: no such file'):
        read_bags([str(tmp_path / 'missing.bag')])
    # a directory is a rosbag2 bag or nothing
    with pytest.raises(FormatError, match='expected a rosbag2 directory .*it has no metadata.yaml'):
        read_bags([str(tmp_path)])


def test_bag_without_tf(tmp_path):
    path = write_bag(tmp_path / 'chatter.bag', [('/chatter', String('hi'), T0)])
    with pytest.raises(FormatError, match=r'chatter.bag: expected a bag with /tf messages, it has '
                                          r'none \(topics: /chatter\)'):
        read_bags([path])
    static_only = write_bag(tmp_path / 'static.bag',
                            [('/tf_static', TFMessage([tf(T0, 'a', 'b')]), T0)])
    with pytest.raises(FormatError, match='it has only /tf_static'):
        read_bags([static_only])
    assert read_bags([], [static_only]).has_frame('b')  # a SLAM bag may have only static TF


def test_tf_topic_of_another_type(tmp_path):
    path = write_bag(tmp_path / 'wrong.bag', [('/tf', String('not tf'), T0)])
    with pytest.raises(FormatError, match='expected tf2_msgs/TFMessage messages on /tf, '
                                          'got std_msgs/String'):
        read_bags([path])


def test_progress_is_reported(run_bag):
    calls = []
    read_bags([run_bag], progress=lambda done, total, path: calls.append((done, total)))
    assert calls[-1] == (27, 27)


# ---------------------------------------------------------------------- TUM files


def write_tum(tmp_path, text, name='traj.tum'):
    path = tmp_path / name
    path.write_bytes(text.encode())
    return str(path)


TUM = ('# t x y z qx qy qz qw\n'
       '\n'
       '100.0 0 0 0 0 0 0 1\r\n'
       '102.0 2 4 0 0 0 0.7071067811865476 0.7071067811865476  # yaw 90 deg\n'
       '104.5 2 4 1 0 0 -0.7071067811865476 -0.7071067811865476\n')


def yaw_of(T):
    return math.degrees(math.atan2(T[1, 0], T[0, 0]))


def test_tum_interpolates_linearly_and_by_slerp(tmp_path):
    traj = read_tum(write_tum(tmp_path, TUM), 'base', 'map')
    assert traj.stamps_ns == [100 * S, 102 * S, 104500000000]
    T, _ = traj.pose(100 * S + S // 2)  # a quarter of the way
    assert T[:3, 3] == pytest.approx([0.5, 1.0, 0.0])
    assert yaw_of(T) == pytest.approx(22.5)
    c, s = math.cos(math.radians(22.5)), math.sin(math.radians(22.5))
    assert np.allclose(T[:3, :3], [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-12)
    T, _ = traj.pose(101 * S)
    assert T[:3, 3] == pytest.approx([1.0, 2.0, 0.0]) and yaw_of(T) == pytest.approx(45.0)
    # the last line's quaternion is the same rotation with the other sign: no spin
    T, _ = traj.pose(103 * S)
    assert T[:3, 3] == pytest.approx([2.0, 4.0, 0.4]) and yaw_of(T) == pytest.approx(90.0)
    T, _ = traj.pose(102 * S)  # exactly on a line
    assert np.allclose(T, [[0, -1, 0, 2], [1, 0, 0, 4], [0, 0, 1, 0], [0, 0, 0, 1]], atol=1e-12)


def test_tum_slerp_keeps_constant_angular_speed(tmp_path):
    # 0 -> 170 deg about an inclined axis: a normalised lerp would not be uniform
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    half = math.radians(170) / 2
    q = list(axis * math.sin(half)) + [math.cos(half)]
    traj = read_tum(write_tum(tmp_path, '0 0 0 0 0 0 0 1\n1 0 0 0 %r %r %r %r\n' % tuple(q)),
                    'base', 'map')
    for r in (0.1, 0.3, 0.5, 0.9):
        T, _ = traj.pose(int(r * S))
        angle = math.degrees(math.acos((np.trace(T[:3, :3]) - 1) / 2))
        assert angle == pytest.approx(170 * r, abs=1e-9)


def test_tum_refuses_stamps_outside_its_span(tmp_path):
    path = write_tum(tmp_path, TUM)
    traj = read_tum(path, 'base', 'map')
    for stamp in (100 * S - 1, 104500000001):
        T, reason = traj.pose(stamp)
        assert T is None
        assert 'outside the time span [100.000000, 104.500000]' in reason and path in reason
    assert traj.pose(100 * S)[0] is not None and traj.pose(104500000000)[0] is not None


def test_tum_lookup_only_for_its_frame(tmp_path):
    traj = read_tum(write_tum(tmp_path, TUM), 'chinook/base', 'map')
    assert traj.lookup('map')('chinook/base', 101 * S)[0] is not None
    T, reason = traj.lookup('map')('camera', 101 * S)
    assert T is None and 'gives only chinook/base in map, not camera in map' in reason
    T, reason = traj.lookup('chinook/odom')('chinook/base', 101 * S)
    assert T is None and 'not chinook/base in chinook/odom' in reason


@pytest.mark.parametrize('text, message', [
    ('1 2 3 4 5 6 7\n', r":1: expected 8 columns 't x y z qx qy qz qw', got 7: '1 2 3 4 5 6 7'"),
    ('# c\n1 0 0 0 0 0 0 1\n2 0 0 zero 0 0 0 1\n', r":3: expected 8 columns .*z 'zero' is not a "
                                                     r"finite number"),
    ('1 0 0 0 0 0 0 nan\n', r":1: .*qw 'nan' is not a finite number"),
    ('-1 0 0 0 0 0 0 1\n', r":1: .*t '-1' is not ROS time in seconds"),
    ('1 0 0 0 0 0 0 0\n', r":1: .*the quaternion is zero"),
    ('1 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n', r":2: expected times in increasing order, t=1 is not "
                                           r"after line 1's"),
    ('# nothing\n\n', r"traj.tum: expected at least one pose line"),
])
def test_tum_format_errors(tmp_path, text, message):
    path = write_tum(tmp_path, text)
    with pytest.raises(FormatError, match=message) as e:
        read_tum(path, 'base')
    assert str(e.value).startswith(path)


def test_tum_missing_file(tmp_path):
    with pytest.raises(SubtScoringError, match='nope.tum: no such file'):
        read_tum(str(tmp_path / 'nope.tum'), 'base')


def test_tum_line_round_trip(tmp_path):
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    T[:3, 3] = [1.5, -2, 3]
    text = tf_source.format_tum_line(1566248111460000001, T)
    assert text == ('1566248111.460000001 1.500000000 -2.000000000 3.000000000 '
                    '0.000000000 0.000000000 0.707106781 0.707106781')
    traj = read_tum(write_tum(tmp_path, text + '\n'), 'base')
    assert np.allclose(traj.pose(1566248111460000001)[0], T, atol=1e-9)
