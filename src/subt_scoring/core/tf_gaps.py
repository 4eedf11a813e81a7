"""TF gaps: refuse a lookup that tf2 would interpolate across a long gap in the data.

tf2 interpolates between the two samples of a transform either side of a stamp, however
far apart they are: a report in the middle of a 6 s hole in the odometry gets the pose
on the straight line between the robot's poses before and after it, which may be
metres from where it was. A roboticist expects no position rather than a made-up one,
so a report whose chain (report frame up to the map frame) has a dynamic transform
whose samples either side of the stamp are more than `max_tf_gap` apart is not
placed: its status is `no_transform`, and the reason names the transform and the gap.

`TfGaps` keeps, per child frame, its parent and the stamps of its dynamic transforms
(static ones have no gaps). The scoring node fills it from the transforms its TF
listener receives; offline scoring from the bag reader. Plain Python, no ROS.
"""

import bisect
import threading
from typing import Dict, Iterable, List, Optional, Tuple

from ..formats import format_stamp


def _frame(name):
    return name.lstrip('/')


class TfGaps:
    def __init__(self):
        self._parent: Dict[str, str] = {}
        self._stamps: Dict[str, List[int]] = {}
        self._static = set()
        self._lock = threading.Lock()  # the node adds from TF threads, looks up in its loop

    def add(self, parent, child, stamp_ns, static=False):
        """One transform of `child` in `parent` at `stamp_ns` (ns)."""
        with self._lock:
            self._add(_frame(parent), _frame(child), stamp_ns, static)

    def _add(self, parent, child, stamp_ns, static):
        self._parent[child] = parent
        if static:
            self._static.add(child)
            return
        stamps = self._stamps.setdefault(child, [])
        if not stamps or stamp_ns > stamps[-1]:
            stamps.append(stamp_ns)
        elif stamp_ns != stamps[-1]:
            i = bisect.bisect_left(stamps, stamp_ns)
            if i == len(stamps) or stamps[i] != stamp_ns:
                stamps.insert(i, stamp_ns)

    def add_many(self, parent, child, stamps_ns: Iterable[int], static=False):
        """Many stamps of one transform at once (any order)."""
        child = _frame(child)
        with self._lock:
            self._parent[child] = _frame(parent)
            if static:
                self._static.add(child)
                return
            merged = set(self._stamps.get(child, ()))
            merged.update(int(s) for s in stamps_ns)
            self._stamps[child] = sorted(merged)

    def samples(self):
        """{child: (parent, its dynamic transform's stamps, sorted ns)} of every dynamic
        transform noted (a copy)."""
        with self._lock:
            return {child: (self._parent[child], list(stamps))
                    for child, stamps in self._stamps.items() if child not in self._static}

    def _up(self, frame):
        """frame, its parent, its parent's parent, ... (stopping at a loop)."""
        chain, seen = [frame], {frame}
        while chain[-1] in self._parent:
            parent = self._parent[chain[-1]]
            if parent in seen:
                break
            chain.append(parent)
            seen.add(parent)
        return chain

    def widest_gap(self, target, source, stamp_ns) -> Optional[Tuple[int, str, str, int, int]]:
        """(gap ns, parent, child, before ns, after ns) of the chain's dynamic transform
        with the widest span of samples around `stamp_ns`, or None when no transform of
        the chain has samples on both sides (tf2 itself then says what is missing)."""
        with self._lock:
            return self._widest_gap(target, source, stamp_ns)

    def _widest_gap(self, target, source, stamp_ns):
        up_source, up_target = self._up(_frame(source)), self._up(_frame(target))
        on_target = set(up_target)
        common = next((f for f in up_source if f in on_target), None)
        if common is None:
            return None
        children = up_source[:up_source.index(common)] + up_target[:up_target.index(common)]
        widest = None
        for child in children:
            if child in self._static:
                continue
            stamps = self._stamps.get(child)
            if not stamps:
                continue
            i = bisect.bisect_left(stamps, stamp_ns)
            if i < len(stamps) and stamps[i] == stamp_ns:
                continue  # a sample at the stamp itself
            if i == 0 or i == len(stamps):
                continue  # extrapolation: tf2 refuses it
            before, after = stamps[i - 1], stamps[i]
            if widest is None or after - before > widest[0]:
                widest = (after - before, self._parent[child], child, before, after)
        return widest

    def check(self, target, source, stamp_ns, max_gap_ns) -> str:
        """'' when the lookup may interpolate, else why not."""
        widest = self.widest_gap(target, source, stamp_ns)
        if widest is None or widest[0] <= max_gap_ns:
            return ''
        gap, parent, child, before, after = widest
        return ('TF gap: %s in %s has no transform between t=%s and t=%s (%.2f s apart, more '
                'than max_tf_gap %.2f s), so it is not interpolated across'
                % (child, parent, format_stamp(before), format_stamp(after), gap / 1e9,
                   max_gap_ns / 1e9))


def gap_checked(lookup, gaps: TfGaps, target_frame, max_gap_s):
    """`lookup(frame, stamp_ns) -> (T or None, reason)` that also refuses TF gaps wider
    than `max_gap_s` (0: no check) in the chain from `frame` to `target_frame`."""
    if not max_gap_s or max_gap_s <= 0:
        return lookup
    max_gap_ns = int(round(max_gap_s * 1e9))

    def checked(frame, stamp_ns):
        T, reason = lookup(frame, stamp_ns)
        if T is None:
            return T, reason
        reason = gaps.check(target_frame, frame, stamp_ns, max_gap_ns)
        return (None, reason) if reason else (T, '')
    return checked
