"""The rules every TF source of the package applies on top of tf2 (plain Python, no ROS).

The same rules in C++ (`include/subt_scoring/tf_rules.h`) serve the offline bag reader
and frame_aligner; this module serves the scoring node's rospy listener and lookups.

Repeated stamps. tf2 ignores a transform whose child already has a sample at that
stamp, and prints a two-line TF_REPEATED_DATA warning for each one: a bag where two
nodes publish one transform, or where a node on sim time publishes faster than /clock
advances, makes thousands (4,067 such warnings, 765 KB of stderr, for one 14-minute
bag). `TfRepeats` counts them per link instead, so the TF source hands tf2 each sample
once and says, once per link, how many repeated (`tf_repeated` in the results).

The edge rule. The coded-artifacts file keeps times to the microsecond (`%.6f`), TF
stamps have nanoseconds: a report at the last TF sample of a run, written
`1818.320000` while the sample is stamped `rospy.Time.from_sec(1818.32)` =
1818.319999999 s, is 1 ns past the data ("Lookup would require extrapolation
0.000000001s into the future"). `edge_stamp` makes a lookup that falls at most
`EDGE_TOLERANCE_NS` (1 us, the file's resolution) outside the chain's samples at the end
sample; anything further out stays refused with tf2's reason. Online it is the last
resort, tried once a report's TF is given up (samples still to come decide it first),
so online and offline give the same numbers.
"""

import math
from typing import Callable, Dict, Optional

#: The coded-artifacts file's resolution (`%.6f` seconds): the edge rule's tolerance.
EDGE_TOLERANCE_NS = 1000

NEW, REPEAT, FIRST_REPEAT = 'new', 'repeat', 'first_repeat'


def tf2_stamp_ns(secs, nsecs):
    """The stamp tf2 stores for a rospy stamp: tf2_py passes `to_sec()` (a double) to
    `ros::Time::fromSec` (floor, then the nanoseconds rounded half away from zero)."""
    t = float(secs) + float(nsecs) / 1e9
    sec = math.floor(t)
    frac = (t - sec) * 1e9
    nsec = int(math.floor(frac + 0.5)) if frac >= 0 else -int(math.floor(-frac + 0.5))
    return int(sec) * 1000000000 + nsec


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
        stamps = self._stamps.setdefault(child, set())
        if stamp_ns not in stamps:
            stamps.add(stamp_ns)
            return NEW
        link = '%s -> %s' % (parent, child)
        first = link not in self.counts
        self.counts[link] = self.counts.get(link, 0) + 1
        return FIRST_REPEAT if first else REPEAT

    def clear(self):
        self._stamps.clear()
        self.counts.clear()


def repeat_text(link, count, first_stamp=None):
    """The one line a TF source says about a link's repeated stamps."""
    if first_stamp is not None:
        return ('TF %s repeats a stamp it already has (first at t=%s: two publishers, or a '
                'node on sim time publishing faster than /clock): each repeat is counted, '
                'not read again' % (link, first_stamp))
    return ('TF %s: %d sample%s repeated a stamp already read (counted in tf_repeated, not '
            'read again)' % (link, count, '' if count == 1 else 's'))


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
