"""The TF rules (repeated stamps, the 1 us edge rule) in every TF source, without a master.

Each rule is checked against tf2 itself: the offline reader's C++ buffer
(`subt_scoring._bag_tf`, include/subt_scoring/tf_rules.h), the rospy side's
`tf_rules` with tf2_py's BufferCore (what the scoring node's listener fills), and TUM
trajectories. Stamps are made the way the issue describes them: the bag's TF through
`Time.from_sec`, the coded-artifacts file's times as `%.6f` writes them.
"""

import json
import os
import subprocess
import sys

import genpy
import numpy as np
import pytest
import rosbag
import rospy
import tf2_py
from geometry_msgs.msg import TransformStamped
from tf2_msgs.msg import TFMessage

from subt_scoring.core import tf_rules
from subt_scoring.formats import parse_stamp_ns
from subt_scoring.ros.ros_conversions import TfLookup
from subt_scoring.core.tf_rules import EDGE_TOLERANCE_NS, TfRepeats, edge_stamp, tf2_stamp_ns
from subt_scoring.offline.tf_source import read_bags, read_tum

S = 1000000000


def tf(stamp, parent, child, x=0.0):
    t = TransformStamped()
    t.header.stamp = stamp
    t.header.frame_id, t.child_frame_id = parent, child
    t.transform.translation.x = x
    t.transform.rotation.w = 1.0
    return t


def from_sec(seconds):
    """A stamp as a rospy node makes it from float seconds (truncated to the ns)."""
    return genpy.Time.from_sec(seconds)


def file_ns(seconds):
    """The coded-artifacts file's time of `seconds`: '%.6f', read back exactly."""
    return parse_stamp_ns('%.6f' % seconds)


# 50 Hz odometry from 1817.9000004 s (0.4 us past the microsecond the file writes) to
# from_sec(1818.32) = 1818.319999999 s
FIRST_S, LAST_S = 1817.9000004, 1818.32
STAMPS = [from_sec(FIRST_S + k * 0.02) for k in range(21)] + [from_sec(LAST_S)]


def test_the_stamps_are_what_the_issue_describes():
    assert from_sec(1818.32).to_nsec() == 1818319999999
    assert file_ns(1818.32) == 1818320000000            # 1 ns past the last sample
    assert 399 <= STAMPS[0].to_nsec() - file_ns(FIRST_S) <= 400  # 0.4 us before the first


def test_tf2_stamp_is_what_tf2_py_stores():
    core = tf2_py.BufferCore(rospy.Duration(100.0))
    rng = np.random.RandomState(3)
    for secs, nsecs in [(1818, 319999999), (1566248111, 460000000), (1566248111, 460000001),
                        (0, 999999999)] + [(int(s), int(n)) for s, n in zip(
                            rng.randint(0, 2 ** 31, 200), rng.randint(0, S, 200))]:
        core.clear()
        core.set_transform(tf(rospy.Time(secs, nsecs), 'a', 'b'), 'test')
        stored = core.lookup_transform_core('a', 'b', rospy.Time(0)).header.stamp
        assert tf2_stamp_ns(secs, nsecs) == stored.to_nsec(), (secs, nsecs)


def test_repeats_are_counted_per_link_once_each():
    r = TfRepeats()
    assert r.check('odom', 'base', 5) == tf_rules.NEW
    assert r.check('odom', 'base', 6) == tf_rules.NEW
    assert r.check('odom', 'base', 5) == tf_rules.FIRST_REPEAT
    assert r.check('odom', 'base', 5) == tf_rules.REPEAT
    assert r.check('map', 'odom', 5) == tf_rules.NEW      # another child: its own stamps
    assert r.check('odom2', 'base', 6) == tf_rules.FIRST_REPEAT  # tf2 keys on the child
    assert r.counts == {'odom -> base': 2, 'odom2 -> base': 1}


def core_with(stamps):
    core = tf2_py.BufferCore(rospy.Duration(100.0))
    for s in stamps:
        core.set_transform(tf(s, 'odom', 'base', s.to_sec() - FIRST_S), 'test')
    return core


def can_in(core):
    return lambda ns: core.can_transform_core('odom', 'base', rospy.Time(ns // S, ns % S))[0]


@pytest.mark.parametrize('stamp_ns, expected', [
    (file_ns(LAST_S), from_sec(LAST_S).to_nsec()),           # 1 ns after the last sample
    (file_ns(FIRST_S), STAMPS[0].to_nsec()),                 # 0.4 us before the first
    (STAMPS[5].to_nsec() + 7, STAMPS[5].to_nsec() + 7),      # inside: itself
    (from_sec(LAST_S).to_nsec() + EDGE_TOLERANCE_NS, from_sec(LAST_S).to_nsec()),
    (STAMPS[0].to_nsec() - EDGE_TOLERANCE_NS, STAMPS[0].to_nsec()),
    (from_sec(LAST_S).to_nsec() + EDGE_TOLERANCE_NS + 1, None),   # further out: refused
    (STAMPS[0].to_nsec() - 2000, None),
])
def test_edge_stamp_with_tf2(stamp_ns, expected):
    assert edge_stamp(can_in(core_with(STAMPS)), stamp_ns) == expected


def test_offline_reader_applies_both_rules(tmp_path):
    # the same bag twice in one read would be refused by the CLI; here: every sample
    # written twice, as two publishers do
    twice = str(tmp_path / 'twice.bag')
    with rosbag.Bag(twice, 'w') as bag:
        for stamp in STAMPS:
            for _ in range(2):
                bag.write('/tf', TFMessage([tf(stamp, 'odom', 'base', stamp.to_sec() - FIRST_S)]),
                          stamp)
    source = read_bags([twice], strip=())
    assert source.repeated_stamps == {'odom -> base': len(STAMPS)}
    plain, edge = source.lookup('odom'), source.lookup('odom', at_edge=True)
    for stamp_ns, x in [(file_ns(LAST_S), LAST_S - FIRST_S), (file_ns(FIRST_S), 0.0)]:
        T, reason = plain('base', stamp_ns)
        assert T is None and 'extrapolation' in reason
        T, reason = edge('base', stamp_ns)
        assert reason == '' and T[0, 3] == pytest.approx(x, abs=1e-9)
    T, reason = edge('base', from_sec(LAST_S).to_nsec() + 2000)
    assert T is None and 'extrapolation 0.000002' in reason


def test_reader_prints_nothing_for_repeats(tmp_path):
    """tf2 would print two lines per repeat; the reader prints none (a child process, so
    stderr is its own)."""
    path = str(tmp_path / 'twice.bag')
    with rosbag.Bag(path, 'w') as bag:
        for stamp in STAMPS:
            for _ in range(3):
                bag.write('/tf', TFMessage([tf(stamp, 'odom', 'base')]), stamp)
    code = ('import sys; from subt_scoring.offline.tf_source import read_bags; '
            'print(read_bags([sys.argv[1]], strip=()).repeated_stamps)')
    out = subprocess.run([sys.executable, '-c', code, path], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "{'odom -> base': %d}" % (2 * len(STAMPS))
    assert 'TF_REPEATED_DATA' not in out.stderr and out.stderr == ''


class _Buffer:
    """tf2_py's BufferCore behind tf2_ros.Buffer's two calls TfLookup makes."""

    def __init__(self, core):
        self.core = core

    def can_transform(self, target, source, t, return_debug_tuple=False):
        ok, error = self.core.can_transform_core(target, source, t)
        return (ok, error) if return_debug_tuple else ok

    def lookup_transform(self, target, source, t):
        return self.core.lookup_transform_core(target, source, t)


def test_node_lookup_applies_the_edge_rule_only_when_asked():
    buffer = _Buffer(core_with(STAMPS))
    plain, edge = TfLookup(buffer, 'odom'), TfLookup(buffer, 'odom', at_edge=True)
    T, reason = plain('base', file_ns(LAST_S))
    assert T is None and 'extrapolation 0.000000001s into the future' in reason
    T, reason = edge('base', file_ns(LAST_S))
    assert reason == '' and T[0, 3] == pytest.approx(LAST_S - FIRST_S, abs=1e-9)
    T, reason = edge('base', file_ns(FIRST_S))
    assert reason == '' and T[0, 3] == pytest.approx(0.0, abs=1e-9)
    T, reason = edge('base', file_ns(FIRST_S) - 1000)
    assert T is None and 'past' in reason


def test_tum_trajectory_edges(tmp_path):
    path = tmp_path / 't.tum'
    path.write_text('1.000000400 0 0 0 0 0 0 1\n2.000000000 1 0 0 0 0 0 1\n')
    traj = read_tum(str(path), 'base', 'map')
    plain, edge = traj.lookup('map'), traj.lookup('map', at_edge=True)
    assert plain('base', 1 * S)[0] is None
    assert edge('base', 1 * S)[0][0, 3] == 0.0
    assert edge('base', 2 * S + 1000)[0][0, 3] == 1.0
    assert edge('base', 2 * S + 1001)[0] is None


# ---------------------------------------------------------------- values tf2 refuses

def q_scaled(norm2):
    """The identity rotation with squared norm `norm2` (w only)."""
    return (0.0, 0.0, 0.0, float(np.sqrt(norm2)))


NAN, INF = float('nan'), float('inf')
# (translation, quaternion) cases around tf2's test; which of them tf2 refuses is found
# from tf2 itself (tf2_py's BufferCore), never assumed here
VALUE_CASES = [((0, 0, 0), q_scaled(n)) for n in (1.0, 1.0099, 1.0101, 0.9901, 0.9899, 1.01, 0.99)] + [
    ((0, 0, 0), (0.0, 0.0, 0.0, 0.0)),                    # a hand-written "0 0 0 0"
    ((0, 0, 0), tuple(float(np.float32(v)) for v in (0.1, 0.2, 0.3, np.sqrt(0.86)))),  # float32
    ((0, 0, 0), (0.2, 0.4, 0.6, 0.8)),                    # never normalized (norm^2 1.2)
    ((0, 0, 0), (0.0, 0.0, 0.0, INF)),
    ((0, 0, 0), (0.0, NAN, 0.0, 1.0)),
    ((NAN, 0, 0), (0.0, 0.0, 0.0, 1.0)),                  # tf2's TF_NAN_INPUT
    ((INF, 0, 0), (0.0, 0.0, 0.0, 1.0)),                  # tf2 takes it
]


def valued(stamp, parent, child, translation, rotation):
    t = tf(stamp, parent, child)
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = translation
    r = t.transform.rotation
    r.x, r.y, r.z, r.w = rotation
    return t


def tf2_takes(translation, rotation):
    core = tf2_py.BufferCore(rospy.Duration(10.0))
    core.set_transform(valued(rospy.Time(1), 'a', 'b', translation, rotation), 'test')
    return core.can_transform_core('a', 'b', rospy.Time(1))[0]


def test_the_value_rule_is_tf2s(capfd):
    taken = [tf2_takes(*case) for case in VALUE_CASES]
    capfd.readouterr()
    assert [not tf_rules.tf2_refuses(*(tuple(v) + tuple(q))) for v, q in VALUE_CASES] == taken
    # the cases lie on both sides of the tolerance; tf2 refuses "0 0 0 0" and a quaternion
    # never normalized, not a float32-rounded one
    assert set(taken[:7]) == {True, False}
    assert taken[7:] == [False, True, False, False, False, False, True]


# (parent, child) cases around tf2's frame-id checks; which of them tf2 refuses is found
# from tf2 itself (nothing inserted: it holds no frame), never assumed here
FRAME_CASES = [('a', 'a'), ('/a', 'a'), ('a', '/a'), ('', 'b'), ('a', ''), ('/', 'b'), ('a', 'b'),
               ('/a', 'b'), ('a', '//a')]


def tf2_takes_frames(parent, child):
    core = tf2_py.BufferCore(rospy.Duration(10.0))
    core.set_transform(valued(rospy.Time(1), parent, child, (0, 0, 0), (0, 0, 0, 1)), 'test')
    return core.all_frames_as_string() != ''


def test_the_frame_rule_is_tf2s(capfd):
    taken = [tf2_takes_frames(*case) for case in FRAME_CASES]
    capfd.readouterr()
    assert [not tf_rules.tf2_refuses_frames(*case) for case in FRAME_CASES] == taken
    # tf2 refuses a self-transform (a leading slash aside) and an empty id, as the issue says
    assert taken == [False, False, False, False, False, False, True, True, True]


def test_invalid_are_counted_per_link_once_each():
    bad, good = (0, 0, 0, 0, 0, 0, 0), (0, 0, 0, 0, 0, 0, 1)
    r = tf_rules.TfInvalid()
    assert r.check('odom', 'base', good) == tf_rules.VALID
    assert r.check('odom', 'base', bad) == tf_rules.FIRST_INVALID
    assert r.check('odom', 'base', bad) == tf_rules.INVALID
    assert r.check('base', 'camera', bad) == tf_rules.FIRST_INVALID
    assert r.check('base', 'base', good) == tf_rules.FIRST_INVALID       # its own parent
    assert r.check('', 'mast', good) == tf_rules.FIRST_INVALID           # no frame id
    assert r.counts == {'odom -> base': 2, 'base -> camera': 1, 'base -> base': 1, '"" -> mast': 1}


def invalid_stream():
    """[(topic, TransformStamped)]: odom -> base at 10 Hz, every third sample's value
    one of VALUE_CASES in turn; after one refused sample a valid one at its very stamp
    (tf2 takes it: it never held the refused one); a static base -> camera "0 0 0 0" and
    a valid static base -> lidar."""
    out = [('/tf_static', valued(rospy.Time(10), 'base', 'camera', (0, 0, 0), (0, 0, 0, 0))),
           ('/tf_static', valued(rospy.Time(10), 'base', 'lidar', (1, 0, 0), (0, 0, 0, 1)))]
    cases = iter(VALUE_CASES * 3)
    for k in range(60):
        stamp = rospy.Time(10) + rospy.Duration(0.1 * k)
        value = next(cases) if k % 3 == 1 else ((0.1 * k, 0.02 * k * k, 0), (0, 0, np.sin(0.01 * k),
                                                                           np.cos(0.01 * k)))
        out.append(('/tf', valued(stamp, 'odom', 'base', *value)))
        if k == 7:  # VALUE_CASES[2], refused
            out.append(('/tf', valued(stamp, 'odom', 'base', (7.0, 0, 0), (0, 0, 0, 1))))
    # frame ids tf2 refuses: a transform of a frame to itself, a static one with no parent
    out.append(('/tf', valued(rospy.Time(12), 'odom', 'odom', (1, 0, 0), (0, 0, 0, 1))))
    out.append(('/tf_static', valued(rospy.Time(10), '', 'mast', (0, 0, 1), (0, 0, 0, 1))))
    return out


def reference_core(stream):
    """tf2 itself fed every sample (it refuses what it refuses), and the count per link
    of the samples it did not take, found by asking it after each one."""
    core = tf2_py.BufferCore(rospy.Duration(100.0))
    refused = {}
    for topic, t in stream:
        probe = tf2_py.BufferCore(rospy.Duration(10.0))
        probe.set_transform(t, 'probe')
        if probe.all_frames_as_string() == '':   # it holds no frame: refused
            link = '%s -> %s' % (t.header.frame_id or '""', t.child_frame_id or '""')
            refused[link] = refused.get(link, 0) + 1
        if topic == '/tf_static':
            core.set_transform_static(t, 'test')
        else:
            core.set_transform(t, 'test')
    return core, refused


LOOKED_UP = ('base', 'lidar', 'camera')   # in odom
LOOKUP_STAMPS = [rospy.Time(10) + rospy.Duration(0.01 * k) for k in range(600)]  # 10 ms


def lookups_agree(reference, translations):
    """`translations[frame]`: the frame's position in odom ([x, y, z] or None) at each of
    LOOKUP_STAMPS, as the source under test gives it: tf2's own where tf2 gives one,
    None where tf2 gives none."""
    for frame in LOOKED_UP:
        for stamp, got in zip(LOOKUP_STAMPS, translations[frame]):
            ok = reference.can_transform_core('odom', frame, stamp)[0]
            assert (got is not None) == ok, (frame, stamp)
            if ok:
                r = reference.lookup_transform_core('odom', frame, stamp).transform.translation
                assert got == pytest.approx([r.x, r.y, r.z], abs=1e-12, nan_ok=True), (frame, stamp)


def test_reader_counts_invalid_and_prints_nothing(tmp_path, capfd):
    stream = invalid_stream()
    reference, refused = reference_core(stream)
    capfd.readouterr()
    assert refused['base -> camera'] == 1 and refused['odom -> base'] >= 10
    assert refused['odom -> odom'] == refused['"" -> mast'] == 1
    path = str(tmp_path / 'invalid.bag')
    with rosbag.Bag(path, 'w') as bag:
        for topic, t in stream:
            bag.write(topic, TFMessage([t]), t.header.stamp)
    source = read_bags([path], strip=())
    assert source.invalid_transforms == refused
    assert source.repeated_stamps == {}      # the good sample after a refused one is new
    lookup = source.lookup('odom')
    translations = {}
    for frame in LOOKED_UP:
        Ts = [lookup(frame, stamp.to_nsec())[0] for stamp in LOOKUP_STAMPS]
        translations[frame] = [None if T is None else T[:3, 3].tolist() for T in Ts]
    captured = capfd.readouterr()
    assert 'TF_DENORMALIZED_QUATERNION' not in captured.err and 'TF_NAN_INPUT' not in captured.err
    assert 'TF_SELF_TRANSFORM' not in captured.err and 'TF_NO_FRAME_ID' not in captured.err
    assert captured.err == ''
    lookups_agree(reference, translations)


LISTENER = r'''
import json, sys
import numpy as np
import rospy, tf2_ros
from tf2_msgs.msg import TFMessage
from subt_scoring.ros.ros_conversions import TfListener, TfLookup
sys.path.insert(0, sys.argv[1])
from test_tf_rules import LOOKED_UP, LOOKUP_STAMPS, invalid_stream
rospy.rostime.set_rostime_initialized(True)   # wall time: no master, no /clock
buffer = tf2_ros.Buffer(rospy.Duration(100.0), debug=False)
first = []
listener = TfListener(buffer, on_first_invalid=lambda link, stamp, values: first.append(link))
for topic, t in invalid_stream():
    message = TFMessage([t])
    message._connection_header = {'callerid': '/test'}
    (listener.static_callback if topic == '/tf_static' else listener.callback)(message)
lookup = TfLookup(buffer, 'odom')
translations = {}
for frame in LOOKED_UP:
    Ts = [lookup(frame, stamp.to_nsec())[0] for stamp in LOOKUP_STAMPS]
    translations[frame] = [None if T is None else T[:3, 3].tolist() for T in Ts]
repeated, invalid = listener.counts(final=True)
print(json.dumps({'invalid': invalid, 'repeated': repeated, 'first': first,
                  'translations': translations}))
'''


def test_node_listener_counts_invalid_and_prints_nothing(capfd):
    """The scoring node's listener (real rospy callbacks, real tf2_ros.Buffer), in a
    child process: it leaves rospy's time set."""
    reference, refused = reference_core(invalid_stream())
    capfd.readouterr()
    out = subprocess.run([sys.executable, '-c', LISTENER, os.path.dirname(__file__)],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert 'TF_DENORMALIZED_QUATERNION' not in out.stderr and 'TF_NAN_INPUT' not in out.stderr
    assert out.stderr == ''
    got = json.loads(out.stdout)
    assert got['invalid'] == refused and got['repeated'] == {}
    assert got['first'] == ['base -> camera', 'odom -> base', 'odom -> odom', '"" -> mast']
    lookups_agree(reference, got['translations'])


LOOPED = r'''
import json, sys
import rospy, tf2_ros
from tf2_msgs.msg import TFMessage
from subt_scoring.ros import ros_conversions
from subt_scoring.ros.ros_conversions import TfListener, TfLookup
sys.path.insert(0, sys.argv[1])
from test_tf_rules import tf
rospy.rostime.set_rostime_initialized(True)
buffer = tf2_ros.Buffer(rospy.Duration(1000.0), debug=False)
first = []
listener = TfListener(buffer, on_first_repeat=lambda link, stamp: first.append((link, stamp)))

def at(clock_s, *stamps_s):
    rospy.rostime._set_rostime(rospy.Time.from_sec(clock_s))   # sim time, as /clock sets it
    message = TFMessage([tf(rospy.Time.from_sec(s), 'odom', 'base', s) for s in stamps_s])
    message._connection_header = {'callerid': '/player'}
    listener.callback(message)

if sys.argv[2] == 'loop':
    for k in range(101):                 # the first pass: 90 s .. 100 s, the clock with it
        at(90.0 + 0.1 * k, 90.0 + 0.1 * k)
    at(100.0, 99.9)                      # a second publisher: a repeat at the clock
    at(100.0, 90.0)                      # the next pass's first TF, before its clock
    early = listener.counts()[0]
    at(90.05, 90.1)                      # the clock jumps back: the run has ended
    at(90.2, 90.2)
else:                                    # a SLAM that repeats a stamp 50 s old
    at(50.0, 50.0)
    at(100.0, 100.0)
    at(100.0, 50.0)
    early = listener.counts()[0]         # held for LATE_REPEAT_WALL_S
    ros_conversions.LATE_REPEAT_WALL_S = 0.0
    at(100.1, 100.1)                     # then counted at the next message
lookup = TfLookup(buffer, 'odom')
print(json.dumps({'early': early, 'repeated': listener.counts(final=True)[0], 'first': first,
                  'jump': listener.jump, 'latest_ns': listener.latest_ns,
                  'x_at_99_95': lookup('base', 99950000000)[0][0][3].item()}))
'''


def looped(case):
    out = subprocess.run([sys.executable, '-c', LOOPED, os.path.dirname(__file__), case],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_node_listener_ends_at_a_jump_back_and_keeps_the_pass():
    """A looped bag: the clock goes back 9.95 s. The listener reads no more TF, keeps the
    first pass in its buffer (a report still waiting is placed with it), and the next
    pass's first sample, come before its clock, is not counted as a repeat."""
    got = looped('loop')
    assert got['jump'] == [100 * S, genpy.Time.from_sec(90.05).to_nsec()]  # the clock as set
    assert got['early'] == {'odom -> base': 1}
    assert got['repeated'] == {'odom -> base': 1}
    assert got['first'] == [['odom -> base', '99.900000000']]
    assert got['latest_ns'] == 100 * S           # 90.2 s of the next pass not read
    assert got['x_at_99_95'] == pytest.approx(99.95, abs=1e-9)


def test_node_listener_counts_a_late_repeat_without_a_jump():
    """A repeat stamped 50 s behind the clock is held (it could be a looped bag's next
    pass) and counted once no jump follows."""
    got = looped('late')
    assert got['jump'] is None
    assert got['early'] == {}
    assert got['repeated'] == {'odom -> base': 1}
    assert got['first'] == [['odom -> base', '50.000000000']]
    assert got['latest_ns'] == genpy.Time.from_sec(100.1).to_nsec()


def test_the_end_of_a_pass_is_told_from_the_next_pass_per_transform():
    """A looped playback: after the clock jumped back, the pass's last samples still on
    their way through tf_filter are taken; a transform's first sample of the next pass
    closes it (tf_rules.PassEnd)."""
    from subt_scoring.core.tf_rules import PassEnd
    S = 1000000000
    t0 = 1566248111 * S
    p = PassEnd()
    for i in range(100):                                # the first pass, 10 Hz
        p.taken('base', t0 + i * S // 10)
        p.taken('arm', t0 + i * S // 10 + 5)
    # the clock has jumped; base's last samples still come, then its second pass
    assert p.continues('base', t0 + 100 * S // 10)
    p.taken('base', t0 + 100 * S // 10)
    assert p.continues('base', t0 + 101 * S // 10)
    assert p.continues('base', t0 + 9 * S)              # within 1 s of its newest: jitter
    assert not p.continues('base', t0)                  # its second pass
    assert not p.continues('base', t0 + 102 * S // 10)  # closed from then on
    assert p.continues('arm', t0 + 100 * S // 10 + 5)   # arm's pass still goes on
    assert p.continues('new', t0)                       # never seen: nothing to tell
