"""The rules every TF source of the package applies on top of tf2 (plain Python, no ROS).

The same rules in C++ (`cpp/include/subt_scoring/tf_rules.h`) serve the offline bag reader
and frame_aligner; this module serves the scoring node's rospy listener and lookups.

Repeated stamps. tf2 ignores a transform whose child already has a sample at that
stamp, and prints a two-line TF_REPEATED_DATA warning for each one: a bag where two
nodes publish one transform, or where a node on sim time publishes faster than /clock
advances, makes thousands (4,067 such warnings, 765 KB of stderr, for one 14-minute
bag). `TfRepeats` counts them per link instead, so the TF source hands tf2 each sample
once and says, once per link, how many repeated (`tf_repeated` in the results).

Refused values. tf2's `setTransform` refuses a transform with a NaN (TF_NAN_INPUT) or a
quaternion whose squared norm is not within `QUATERNION_TOLERANCE` of 1 (a driver that
never normalizes its orientation, a hand-written static transform `0 0 0 0`;
TF_DENORMALIZED_QUATERNION), or whose child is its own parent (a misconfigured static
publisher, TF_SELF_TRANSFORM) or has an empty frame id (TF_NO_FRAME_ID,
TF_NO_CHILD_FRAME_ID), static or not, and prints an error line for each one.
`TfInvalid` applies tf2's own test first, so such a sample never reaches tf2 and is
counted per link instead (`tf_invalid` in the results). It is not normalized and
accepted: tf2, rviz and every other ROS tool refuse it, and the scores are tf2's.

The edge rule. The coded-artifacts file keeps times to the microsecond (`%.6f`), TF
stamps have nanoseconds: a report at the last TF sample of a run, written
`1818.320000` while the sample is stamped `rospy.Time.from_sec(1818.32)` =
1818.319999999 s, is 1 ns past the data ("Lookup would require extrapolation
0.000000001s into the future"). `edge_stamp` makes a lookup that falls at most
`EDGE_TOLERANCE_NS` (1 us, the file's resolution) outside the chain's samples at the end
sample; anything further out stays refused with tf2's reason. Online it is the last
resort, tried once a report's TF is given up (samples still to come decide it first),
so online and offline give the same numbers.

The end of a pass. A looped playback (`rosbag play -l`) jumps ROS time back at the end of
the bag, and the run ends there; but /clock comes from the player directly and TF
through tf_filter, so the pass's last samples can still be on their way when the clock
has jumped (52 of them at 20x on a slow machine). `PassEnd` tells, per transform, the
samples that still continue the pass that ended from the next pass's.
"""

import math
from typing import Callable, Dict, Optional

#: The coded-artifacts file's resolution (`%.6f` seconds): the edge rule's tolerance.
EDGE_TOLERANCE_NS = 1000

#: tf2's tolerance on a quaternion's squared norm (buffer_core.cpp,
#: QUATERNION_NORMALIZATION_TOLERANCE, tf2 0.7: 10e-3).
QUATERNION_TOLERANCE = 10e-3

NEW, REPEAT, FIRST_REPEAT = 'new', 'repeat', 'first_repeat'
VALID, INVALID, FIRST_INVALID = 'valid', 'invalid', 'first_invalid'


def tf2_stamp_ns(secs, nsecs):
    """The stamp tf2 stores for a rospy stamp: tf2_py passes `to_sec()` (a double) to
    `ros::Time::fromSec` (floor, then the nanoseconds rounded half away from zero)."""
    t = float(secs) + float(nsecs) / 1e9
    sec = math.floor(t)
    frac = (t - sec) * 1e9
    nsec = int(math.floor(frac + 0.5)) if frac >= 0 else -int(math.floor(-frac + 0.5))
    return int(sec) * 1000000000 + nsec


def _count(counts, parent, child):
    """One more sample of the link in `counts`; True the first time for it."""
    link = '%s -> %s' % (parent, child)
    first = link not in counts
    counts[link] = counts.get(link, 0) + 1
    return first


def tf2_refuses(x, y, z, qx, qy, qz, qw):
    """True when tf2's setTransform refuses a transform for its values: a NaN anywhere,
    or |w^2 + x^2 + y^2 + z^2 - 1| not below `QUATERNION_TOLERANCE`, summed in tf2's
    order (an infinite component fails it too)."""
    if any(math.isnan(v) for v in (x, y, z, qx, qy, qz, qw)):
        return True
    return not abs((qw * qw + qx * qx + qy * qy + qz * qz) - 1.0) < QUATERNION_TOLERANCE


def tf2_frame_name(frame):
    """A frame id as tf2 stores it (one leading slash dropped)."""
    return frame[1:] if frame.startswith('/') else frame


def tf2_refuses_frames(parent, child):
    """True when tf2's setTransform refuses a transform for its frame ids: a child that
    is its own parent (TF_SELF_TRANSFORM), or an empty frame id (TF_NO_FRAME_ID,
    TF_NO_CHILD_FRAME_ID), as tf2 compares them (one leading slash dropped)."""
    parent, child = tf2_frame_name(parent), tf2_frame_name(child)
    return not parent or not child or parent == child


class TfInvalid:
    """Per link, the samples tf2 would refuse for their frame ids (`tf2_refuses_frames`)
    or their values (`tf2_refuses`); an empty frame id is shown as "".

    `check(parent, child, values)` with `values` = (x, y, z, qx, qy, qz, qw) -> VALID
    (hand it to tf2), INVALID (skip it) or FIRST_INVALID (skip it; the first time for its
    link: say so once). Not thread-safe: the caller holds its own lock.
    """

    def __init__(self):
        self.counts: Dict[str, int] = {}   # "parent -> child" -> refused samples

    def check(self, parent, child, values):
        if not tf2_refuses_frames(parent, child) and not tf2_refuses(*values):
            return VALID
        return FIRST_INVALID if _count(self.counts, *self.shown(parent, child)) else INVALID

    @staticmethod
    def shown(parent, child):
        """The link's frame ids as its count and its line show them (an empty one as "")."""
        return parent or '""', child or '""'


class TfRepeats:
    """Per link, the samples whose child already had a sample at that stamp.

    `check(parent, child, stamp_ns)` -> NEW (hand it to tf2), REPEAT (skip it) or
    FIRST_REPEAT (skip it; the first time for its link: say so once). `stamp_ns` as tf2
    stores it (`tf2_stamp_ns`). Not thread-safe: the caller holds its own lock.
    """

    def __init__(self):
        self._stamps: Dict[str, set] = {}
        self.counts: Dict[str, int] = {}   # "parent -> child" -> repeated samples

    def check(self, parent, child, stamp_ns):
        return self.count(parent, child) if self.seen(child, stamp_ns) else NEW

    def seen(self, child, stamp_ns):
        """True when `child` already has a sample at `stamp_ns` (not counted: `count`
        does that); False, and the stamp noted, when it is new."""
        stamps = self._stamps.setdefault(child, set())
        if stamp_ns in stamps:
            return True
        stamps.add(stamp_ns)
        return False

    def count(self, parent, child):
        """Count one repeated sample of the link: REPEAT, or FIRST_REPEAT the first time."""
        return FIRST_REPEAT if _count(self.counts, parent, child) else REPEAT


def repeat_text(link, count, first_stamp=None):
    """The one line a TF source says about a link's repeated stamps."""
    if first_stamp is not None:
        return ('TF %s repeats a stamp it already has (first at t=%s: two publishers, or a '
                'node on sim time publishing faster than /clock): each repeat is counted, '
                'not read again' % (link, first_stamp))
    return ('TF %s: %d sample%s repeated a stamp already read (counted in tf_repeated, not '
            'read again)' % (link, count, '' if count == 1 else 's'))


REFUSED_WHAT = ('a parent that is its own child, an empty frame id, a NaN, or a quaternion '
                'not normalized')


def invalid_text(link, count, first_stamp=None, values=None):
    """The one line a TF source says about a link's samples tf2 refuses."""
    if first_stamp is not None:
        return ('TF %s has a frame or value tf2 refuses (first at t=%s: translation %s, '
                'quaternion %s; %s): each such sample is counted, not read'
                % (link, first_stamp, ' '.join('%g' % v for v in values[:3]),
                   ' '.join('%g' % v for v in values[3:]), REFUSED_WHAT))
    return ('TF %s: %d sample%s with a frame or value tf2 refuses (%s; counted in tf_invalid, '
            'not read)' % (link, count, '' if count == 1 else 's', REFUSED_WHAT))


def edge_stamp(can: Callable[[int], bool], stamp_ns, tolerance_ns=EDGE_TOLERANCE_NS) -> Optional[int]:
    """The stamp a lookup at `stamp_ns` is made at: itself when `can(stamp_ns)`, else the
    end of the samples (found by bisection, to the nanosecond) when it lies within
    `tolerance_ns` after the last or before the first; None when neither.

    `can(stamp_ns) -> bool`: whether the TF source can place the chain at a stamp.
    """
    if can(stamp_ns):
        return stamp_ns
    for inside in (stamp_ns - tolerance_ns, stamp_ns + tolerance_ns):  # the last, the first
        if inside >= 0 and can(inside):
            return _boundary(can, inside, stamp_ns)
    return None


def _boundary(can, inside, outside):
    """The covered stamp next to the uncovered ones, between `inside` (covered) and
    `outside` (not), on either side of it: the samples are an interval."""
    while abs(outside - inside) > 1:
        mid = (inside + outside) // 2
        if can(mid):
            inside = mid
        else:
            outside = mid
    return inside


#: ROS time going back by more than this is a jump (a looped bag), not jitter
TIME_JUMP_NS = 1000000000


class PassEnd:
    """After ROS time jumped back: which of a transform's samples still belong to the
    pass that ended. `taken(child, stamp_ns)` notes each dynamic sample taken (before the
    jump and after); once the jump is seen, `continues(child, stamp_ns)` is True while
    the child's samples continue its pass (not stamped more than `TIME_JUMP_NS` before
    the newest taken: a connection keeps its order), and False from its first sample of
    the next pass on (the child is then closed)."""

    def __init__(self):
        self._newest: Dict[str, int] = {}
        self._closed = set()

    def taken(self, child, stamp_ns):
        newest = self._newest.get(child)
        if newest is None or stamp_ns > newest:
            self._newest[child] = stamp_ns

    def continues(self, child, stamp_ns):
        if child in self._closed:
            return False
        newest = self._newest.get(child)
        if newest is not None and stamp_ns + TIME_JUMP_NS < newest:
            self._closed.add(child)
            return False
        return True
