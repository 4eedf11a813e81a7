"""TF for offline scoring: a TF buffer filled from bags, or a TUM trajectory file.

Bags (ROS 1, rosbag2 sqlite3 or MCAP: `bags.open_bag` tells them apart) are read
`/tf` and `/tf_static` only, straight into a TF buffer (no playback, no master):
each container's reader decodes its transforms into a `_bag_tf.TfLoad`, and
`BagTf.add_bag` puts every load into the C++ buffer the same way. That buffer is
tf2's `BufferCore` rule for rule, without ROS (cpp/include/subt_scoring/tf_buffer.h;
test/test_tf_parity.cpp holds it to tf2), with the stamps passed through double
seconds as tf2_py passes them, so a lookup here gives the numbers and the wording of
the node's `TfLookup` during playback.

From a recorded run's bags (`strip=True`) every transform whose parent or child is
in the strip list is dropped, exactly as the `tf_filter` node does it
(`ros_conversions.strip_frames`); a recorded SLAM output is taken as it is.

A TUM trajectory (`t x y z qx qy qz qw` a line) gives the pose of one frame in the
map frame; poses between two lines are interpolated (position linearly, rotation
by slerp), and nothing is extrapolated.

Both apply the package's TF rules (`tf_rules`; for bags in C++, `tf_rules.h`, at the one
insertion `BagTf.add`, so every container gets them): a sample whose stamp its child
already has is counted per link, not read again (`BagTf.repeated_stamps`), so is one
tf2 refuses for its values (a NaN, a quaternion not normalized: `BagTf.invalid_transforms`),
and a lookup `at_edge` at most 1 us outside the samples is made at the end sample.
"""

import bisect
import logging
import math
import os
import re
from typing import List, Optional, Sequence, Tuple

import numpy as np

from .. import _bag_tf
from ..bags import Bag, Progress, no_such_file, open_bag
from ..errors import FormatError, SubtScoringError
from ..formats import format_stamp, parse_stamp_ns
from ..core.geometry import matrix_to_quaternion, transform_matrix
from ..core.tf_gaps import TfGaps
from ..core.tf_rules import EDGE_TOLERANCE_NS


log = logging.getLogger(__name__)


class BagTf:
    """A TF buffer holding the TF of one or more bags, and the run's time span.

    The buffer is the C++ `subt_scoring._bag_tf.BagTf`: a buffer with tf2's semantics
    the bags' transforms are put into in record-time order, looked up with tf2's
    canTransform/lookupTransform rules and the stamp conversions of tf2_py, so that a lookup
    here gives the scoring node's numbers and wording.

    `first_ns`/`last_ns`: the record times (ROS time, ns) of the first and last
    /tf or /tf_static message of the run's bags (those added with `timing=True`),
    which is the span the scoring node sees as playback's clock.
    """

    def __init__(self, cache_time_s):
        self.core = _bag_tf.BagTf(float(cache_time_s))
        self.first_ns: Optional[int] = None
        self.last_ns: Optional[int] = None
        self.messages = 0
        self.transforms = 0
        self.stripped = 0
        self.repeated = 0
        self.bytes_read = 0
        self.bags: List[str] = []

    # ------------------------------------------------------------------ filling

    def add_identity(self, parent, child):
        """A static identity parent -> child (odometry only: map -> <robot>/odom)."""
        self.core.add_static_identity(parent, child, 'odom_only')

    def add_bag(self, bag: Bag, strip_frames_list: Sequence[str] = (), timing=True,
                progress: Optional[Progress] = None, done=0, total=0, keep_earlier=False):
        """Read the bag's /tf and /tf_static into the buffer; returns messages read.

        A transform is dropped when its parent or child is in `strip_frames_list`
        (leading slashes ignored), the rule of the tf_filter node; with `keep_earlier`,
        also when its child frame already has a parent from a bag read before (a
        recording made with score.launch record:= repeats the run's own TF: the run's
        copy is kept, the recording adds the rest).
        """
        load = _bag_tf.TfLoad([f.lstrip('/') for f in strip_frames_list])
        bag.read_tf(load, progress, done, total)
        stats = self.core.add(load, os.path.basename(bag.path.rstrip('/')), keep_earlier)
        count = stats['messages']
        self.messages += count
        self.transforms += stats['transforms']
        self.stripped += stats['stripped']
        self.repeated += stats['repeated']
        self.bytes_read += stats['bytes_read']
        self.bags.append(bag.path)
        if timing and count:
            f, l = stats['first_ns'], stats['last_ns']
            self.first_ns = f if self.first_ns is None else min(self.first_ns, f)
            self.last_ns = l if self.last_ns is None else max(self.last_ns, l)
        return count

    # ------------------------------------------------------------------ lookups

    def has_frame(self, frame):
        """True when some transform read names `frame` (as parent or child)."""
        return bool(self.core.has_frame(frame))

    def gaps(self) -> TfGaps:
        """Where the TF read has samples (for refusing lookups across gaps)."""
        gaps = TfGaps()
        for parent, child, static, stamps in self.core.edges():
            gaps.add_many(parent, child, stamps.tolist(), static)
        return gaps

    def schedule(self):
        """{child: (parent, stamps_ns, record_ns)} of every dynamic transform read: its
        samples (int64 arrays) in the order playback publishes them, with the record time
        of each (lockstep.Lockstep)."""
        return {child.lstrip('/'): (parent.lstrip('/'), stamps, records)
                for parent, child, stamps, records in self.core.schedule()}

    @property
    def repeated_stamps(self):
        """{"parent -> child": samples not read because their child already had a sample
        at that stamp} (tf_rules: counted, where tf2 would print two lines each)."""
        return dict(self.core.repeated_stamps())

    @property
    def invalid_transforms(self):
        """{"parent -> child": samples not read because tf2 refuses their values: a NaN,
        or a quaternion not normalized} (tf_rules: counted, where tf2 would print a line
        each; not normalized and accepted, as no ROS tool accepts them)."""
        return dict(self.core.invalid_transforms())

    def lookup(self, target_frame, at_edge=False):
        """`lookup(frame, stamp_ns) -> (T_target_frame 4x4 or None, error)`, as the node's.
        `at_edge`: with the edge rule (a stamp at most 1 us outside the chain's samples
        is looked up at their end; `tf_rules`)."""
        core = self.core

        def lookup(frame, stamp_ns):
            pose, reason = core.lookup(target_frame, frame, stamp_ns, at_edge)
            if pose is None:
                return None, reason
            return transform_matrix(pose[:3], pose[3:]), ''
        return lookup

    def position_lookup(self, target_frame, frame):
        """`lookup(stamp_ns) -> (T_target_frame, error)` for many samples (the run length).

        The same tf2 lookup as `lookup`, without its separate can-transform check
        (which only words the error) and with the matrix made in C++.
        """
        matrix = self.core.matrix
        return lambda stamp_ns: matrix(target_frame, frame, stamp_ns)


def read_bags(bags: Sequence[str] = (), slam_bags: Sequence[str] = (),
              strip: Sequence[str] = ('map', 'chinook/map'),
              identity: Optional[Tuple[str, str]] = None, min_cache_time_s=7200.0,
              progress: Optional[Progress] = None) -> BagTf:
    """A `BagTf` from a run's bags (stripped) and recorded SLAM bags (as they are).

    The run's time span comes from `bags`, or from `slam_bags` when there are none.
    With both, a SLAM bag adds only transforms of frames the run's bags give no parent
    (a recording of the whole /tf, `score.launch record:=`, adds the SLAM's own).
    `identity` (parent, child) adds a static identity transform (odometry only).
    The buffer keeps the whole run (the longer of `min_cache_time_s` and its span).
    """
    if not bags and not slam_bags:
        raise SubtScoringError('no bag to read TF from')
    opened = [(open_bag(path, need_tf=True), True) for path in bags]
    opened += [(open_bag(path, need_tf=False), False) for path in slam_bags]
    span_s = (max(b.end_ns for b, _ in opened) - min(b.start_ns for b, _ in opened)) / 1e9
    # (a damaged index can claim any span: tf2's cache time must fit its 32-bit seconds)
    tf = BagTf(min(max(float(min_cache_time_s), span_s + 60.0), 1e9))
    total = sum(b.tf_messages + b.static_messages for b, _ in opened)
    done = 0
    for b, is_run in opened:
        done += tf.add_bag(b, strip if is_run else (), timing=is_run or not bags,
                           progress=progress, done=done, total=total,
                           keep_earlier=not is_run and bool(bags))
    if progress is not None:
        progress(total, total, '')
    if identity is not None:
        tf.add_identity(*identity)
    log.info('read %d TF messages (%d transforms kept, %d stripped, %d of the SLAM bags '
             'already in the run\'s) from %s', tf.messages, tf.transforms, tf.stripped,
             tf.repeated, ', '.join(tf.bags))
    return tf


# ---------------------------------------------------------------------- TUM files

TUM_COLUMNS = 't x y z qx qy qz qw'
_TUM_EXPECTED = '8 columns %r' % TUM_COLUMNS
_FLOAT = re.compile(r'^[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?$', re.ASCII)


def _slerp(q0, q1, r):
    """Spherical interpolation between unit quaternions (x, y, z, w), 0 <= r <= 1."""
    d = float(np.dot(q0, q1))
    if d < 0.0:  # the shorter way round
        q1, d = -q1, -d
    if d > 0.9999995:  # nearly equal: the normalised lerp is exact to rounding
        q = q0 + r * (q1 - q0)
        return q / np.linalg.norm(q)
    theta = math.acos(min(1.0, d))
    s = math.sin(theta)
    return (math.sin((1.0 - r) * theta) / s) * q0 + (math.sin(r * theta) / s) * q1


class TumTrajectory:
    """Poses of `frame` in `parent_frame` from a TUM file, interpolated between lines.

    Each line is `t x y z qx qy qz qw`: ROS time (s), position (m), unit quaternion.
    Lines must be in strictly increasing time. A stamp outside the first..last line
    has no pose (no extrapolation).
    """

    def __init__(self, path, frame, parent_frame, stamps_ns, positions, quaternions):
        self.path = os.fspath(path)
        self.frame = frame
        self.parent_frame = parent_frame
        self.stamps_ns = list(stamps_ns)
        self.positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        self.quaternions = np.asarray(quaternions, dtype=float).reshape(-1, 4)

    @property
    def first_ns(self):
        return self.stamps_ns[0]

    @property
    def last_ns(self):
        return self.stamps_ns[-1]

    def span_text(self):
        return '[%s, %s]' % (format_stamp(self.first_ns), format_stamp(self.last_ns))

    def pose(self, stamp_ns, tolerance_ns=0):
        """(T_parent_frame 4x4 or None, reason) at `stamp_ns`; a stamp at most
        `tolerance_ns` outside the lines is at the first or last one (the edge rule)."""
        stamps = self.stamps_ns
        if stamps[0] - tolerance_ns <= stamp_ns < stamps[0]:
            stamp_ns = stamps[0]
        elif stamps[-1] < stamp_ns <= stamps[-1] + tolerance_ns:
            stamp_ns = stamps[-1]
        if stamp_ns < stamps[0] or stamp_ns > stamps[-1]:
            return None, ('t=%s is outside the time span %s of the trajectory %s'
                          % (format_stamp(stamp_ns), self.span_text(), self.path))
        i = bisect.bisect_left(stamps, stamp_ns)
        if stamps[i] == stamp_ns:
            return transform_matrix(self.positions[i], self.quaternions[i]), ''
        t0, t1 = stamps[i - 1], stamps[i]
        r = (stamp_ns - t0) / (t1 - t0)
        p = self.positions[i - 1] + r * (self.positions[i] - self.positions[i - 1])
        q = _slerp(self.quaternions[i - 1], self.quaternions[i], r)
        return transform_matrix(p, q), ''

    repeated_stamps = {}  # a trajectory file's lines are in strictly increasing time
    invalid_transforms = {}

    def gaps(self) -> TfGaps:
        """The trajectory's lines as the samples of one transform."""
        gaps = TfGaps()
        gaps.add_many(self.parent_frame, self.frame, self.stamps_ns)
        return gaps

    def lookup(self, target_frame, at_edge=False):
        """`lookup(frame, stamp_ns)` like `BagTf.lookup`: only this trajectory's frame."""
        tolerance = EDGE_TOLERANCE_NS if at_edge else 0

        def lookup(frame, stamp_ns):
            if target_frame != self.parent_frame or frame != self.frame:
                return None, ('the trajectory %s gives only %s in %s, not %s in %s'
                              % (self.path, self.frame, self.parent_frame, frame, target_frame))
            return self.pose(stamp_ns, tolerance)
        return lookup

    def position_lookup(self, target_frame, frame):
        lookup = self.lookup(target_frame)
        return lambda stamp_ns: lookup(frame, stamp_ns)


def read_path(bags: Sequence[str], topic: str, frame: str) -> TumTrajectory:
    """The last `nav_msgs/Path` on `topic` in the bags (a SLAM's final trajectory of
    `frame`, after its last loop closure) as a trajectory in the path's frame.

    Raises SubtScoringError when no bag has a Path there or the poses are not in
    increasing time.
    """
    last, where = None, None
    for path in bags:
        found = open_bag(path, need_tf=None).last_path(topic)
        if found is not None:
            last, where = found, path
    if last is None or not last.stamps_ns:
        raise SubtScoringError('%s: no nav_msgs/Path with poses on %s'
                               % (', '.join(bags) or 'no bag', topic))
    stamps = last.stamps_ns
    if any(b <= a for a, b in zip(stamps, stamps[1:])):
        raise SubtScoringError('%s: the path on %s is not in increasing time' % (where, topic))
    return TumTrajectory('%s:%s' % (where, topic), frame, last.frame_id.lstrip('/'), stamps,
                         last.positions, last.quaternions)


def read_tum(path, frame, parent_frame='map') -> TumTrajectory:
    """A TUM trajectory file: the pose of `frame` in `parent_frame` per line.

    Raises FormatError naming the file, the line and the expected columns.
    """
    path = os.fspath(path)
    try:
        with open(path, 'r', encoding='utf-8', newline='') as f:
            text = f.read()
    except FileNotFoundError:
        raise no_such_file(path) from None
    except IsADirectoryError:
        raise SubtScoringError('%s: is a directory, not a trajectory file' % path) from None
    except UnicodeDecodeError as e:
        raise FormatError(path, 0, 'UTF-8 text', detail=str(e)) from None
    except OSError as e:
        raise SubtScoringError('%s: %s' % (path, e.strerror or e)) from None
    stamps, positions, quaternions = [], [], []
    last_line = 0
    for number, raw in enumerate(text.splitlines(), start=1):
        tokens = raw.split('#', 1)[0].split()
        if not tokens:
            continue
        if len(tokens) != 8:
            raise FormatError(path, number, _TUM_EXPECTED, raw, detail='got %d' % len(tokens))
        try:
            stamp = parse_stamp_ns(tokens[0])
        except ValueError:
            raise FormatError(path, number, _TUM_EXPECTED, raw,
                              detail='t %r is not ROS time in seconds' % tokens[0]) from None
        values = []
        for token, name in zip(tokens[1:], TUM_COLUMNS.split()[1:]):
            if not _FLOAT.match(token) or not math.isfinite(float(token)):
                raise FormatError(path, number, _TUM_EXPECTED, raw,
                                  detail='%s %r is not a finite number' % (name, token))
            values.append(float(token))
        q = np.array(values[3:])
        scale = float(np.max(np.abs(q)))
        q = q / scale if scale > 0 else q  # |q|^2 of huge components would overflow
        norm = float(np.linalg.norm(q))
        if scale < 1e-9 or norm < 1e-9:
            raise FormatError(path, number, _TUM_EXPECTED, raw,
                              detail='the quaternion is zero')
        if stamps and stamp <= stamps[-1]:
            raise FormatError(path, number, 'times in increasing order', raw,
                              detail='t=%s is not after line %d\'s' % (tokens[0], last_line))
        stamps.append(stamp)
        positions.append(values[:3])
        quaternions.append(q / norm)
        last_line = number
    if not stamps:
        raise FormatError(path, 0, 'at least one pose line %r' % TUM_COLUMNS,
                          detail='the file has none')
    return TumTrajectory(path, frame, parent_frame, stamps, positions, quaternions)


def format_tum_line(stamp_ns, T):
    """One TUM line for the pose T (4x4): time with 9 decimals, metres, x y z w."""
    T = np.asarray(T, dtype=float)
    q = matrix_to_quaternion(T[:3, :3])
    return '%d.%09d %s %s' % (stamp_ns // 1000000000, stamp_ns % 1000000000,
                              ' '.join('%.9f' % v for v in T[:3, 3]),
                              ' '.join('%.9f' % v for v in q))
