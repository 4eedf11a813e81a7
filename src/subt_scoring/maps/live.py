"""The live map scorer's state (the map_scoring node's core), with no ROS import.

Map messages arrive faster than a comparison with millions of surveyed points can be
made, and the alignment to darpa is refined while they do. So the two are kept apart:

- `add(points_map)` takes every message, in the map frame: no message is ever dropped,
  so the final map is the same however busy the machine is;
- `compare()` scores the newest map with the newest alignment (`set_alignment`); a
  state replaced by a newer one before a comparison got to it is counted as skipped,
  never scored late. One comparison at a time: the CPU it takes is bounded by one core.

The map is voxel-filtered in darpa, once, as offline (`sources.accumulate`): while the
alignment may still change (the aligner has not yet processed every fiducial line of
the run), messages are kept as they came, in the map frame; once it is final
(`set_alignment(T, final=True)`), they go into the darpa voxel grid in their order,
and every later message goes there as it comes. So the final numbers are those of
`subt_score map` on the same messages, TF and alignment. Only if the kept points pass
`KEEP_LIMIT` before that are they thinned in the map frame (a grid of half the leaf),
and then filtered a second time in darpa; `thinned` says so.

A message already in darpa (SubT Challenge data: `add(..., in_darpa=True)`) needs no
alignment: a map of such messages only is compared without any, and with `given` (no
aligner at all) it is final from the start. `placement(frame, ...)` says how a
message's frame is placed.
"""

import threading
from typing import Optional

import numpy as np

from .metrics import CURVE_TOLERANCES, GroundTruthIndex, MapComparison, VoxelGrid, voxel_filter
from .sources import apply

#: points kept in the map frame, as they came, until the alignment is final
KEEP_LIMIT = 10_000_000

#: how a live map message is placed (`placement`)
AS_IT_IS = 'darpa'    # in darpa already
BY_TF = 'tf'          # TF at its stamp into the map frame, then the alignment
LEFT_OUT = 'skip'


def placement(frame, map_frame, darpa_frame='darpa', aligner=True):
    """(AS_IT_IS, BY_TF or LEFT_OUT, why when left out) for a message in `frame`;
    `aligner`: an aligner's alignment will come (without one, only darpa is placed)."""
    frame = frame.lstrip('/')
    if not frame:
        return LEFT_OUT, 'the message names no frame (an empty frame_id)'
    if frame == darpa_frame:
        return AS_IT_IS, ''
    if not aligner:
        return LEFT_OUT, ('it is in %s, not in %s, and there is no aligner (~alignment_topic '
                          'is empty: the map must be in %s)' % (frame, darpa_frame, darpa_frame))
    return BY_TF, ''


class LiveMap:
    """`index`: the surveyed cloud (filtered and cropped once); `tolerance`, `voxel`
    (metres); `last`: each message is the whole map; `given`: no aligner, every message
    is in darpa (final from the start)."""

    def __init__(self, index: GroundTruthIndex, tolerance, voxel, last=False, source='',
                 keep_limit=KEEP_LIMIT, given=False):
        self.index = index
        self.tolerance = float(tolerance)
        self.voxel = voxel
        self.last = bool(last)
        self.source = source
        self.keep_limit = int(keep_limit)
        self.T_darpa_map: Optional[np.ndarray] = None
        self.final = False        # the alignment will not change any more
        self.thinned = False      # kept points were thinned in the map frame
        self.updates = 0          # messages taken
        self.scored = 0           # comparisons made
        self.skipped = 0          # map states replaced before a comparison got to them
        self.newest_ns = 0        # stamp of the newest message taken
        self.given = bool(given)  # no aligner: darpa messages only
        self.in_darpa = 0         # messages taken that were in darpa already
        self._kept = []           # (array, in darpa), before the alignment is final
        self._kept_points = 0
        self._map_grid = None     # the kept points thinned (past keep_limit)
        self._darpa_thin = None   # likewise, the kept darpa ones
        self._map_frame_kept = 0  # map-frame messages in the map (they need the alignment)
        self._grid = VoxelGrid(voxel)   # darpa, once final
        self._version = 0         # map states so far (one per message)
        self._alignment_version = 0
        self._scored_at = (0, 0)  # (map state, alignment) of the last comparison
        self._lock = threading.Lock()
        self._compare_lock = threading.Lock()
        if self.given:
            self.final = True

    # ---------------------------------------------------------------- taking messages
    def add(self, points_map, stamp_ns, in_darpa=False):
        """One message's points (N x 3, metres): in the map frame, or `in_darpa`."""
        points_map = np.asarray(points_map, dtype=float).reshape(-1, 3)
        if self.given and not in_darpa:
            raise ValueError('a map with no aligner takes messages in darpa only')
        with self._lock:
            if self.last:
                self._kept, self._kept_points = [], 0
                self._map_grid = self._darpa_thin = None
                self._map_frame_kept = 0
                self._grid = VoxelGrid(self.voxel)
            self._map_frame_kept += not in_darpa
            if self.final:
                # (a map-frame message after the end of a run without alignment: nothing)
                if len(points_map) and (in_darpa or self.T_darpa_map is not None):
                    self._grid.add(points_map if in_darpa else apply(self.T_darpa_map, points_map))
            else:
                self._keep(points_map, in_darpa)
            self.updates += 1
            self.in_darpa += bool(in_darpa)
            self._version += 1
            self.newest_ns = max(self.newest_ns, int(stamp_ns))

    def _keep(self, points, in_darpa):
        self._kept.append((points, bool(in_darpa)))
        self._kept_points += len(points)
        if self._kept_points > self.keep_limit:
            leaf = self.voxel / 2.0 if self.voxel else 0
            if self._map_grid is None:
                self._map_grid, self._darpa_thin = VoxelGrid(leaf), VoxelGrid(leaf)
                self.thinned = True
            for a, d in self._kept:
                (self._darpa_thin if d else self._map_grid).add(a)
            self._kept, self._kept_points = [], 0

    def _kept_arrays(self):
        """[(array, in darpa)] of the kept points, thinned ones first."""
        out = [] if self._map_grid is None else [(self._map_grid.points(), False),
                                                 (self._darpa_thin.points(), True)]
        return out + self._kept

    @property
    def alignment_given(self):
        """True when every message taken was in darpa already: nothing was fitted."""
        return self.updates > 0 and self.in_darpa == self.updates

    def _needs_alignment(self):
        return self._map_frame_kept > 0 and self.T_darpa_map is None

    def set_alignment(self, T_darpa_map, final=False):
        """The newest fiducial alignment (4x4, map -> darpa); `final`: it will not change
        (the aligner has processed every fiducial line, or the run is over). A change
        makes the map due for a comparison again."""
        T = np.asarray(T_darpa_map, dtype=float)
        with self._lock:
            if self.final:
                return
            if self.T_darpa_map is None or not np.array_equal(T, self.T_darpa_map):
                self.T_darpa_map = T
                self._alignment_version += 1
            if final:
                self._make_final()

    def _make_final(self):
        """(locked) The kept messages into the darpa grid, in their order."""
        self.final = True
        for a, in_darpa in self._kept_arrays():
            if len(a):
                self._grid.add(a if in_darpa else apply(self.T_darpa_map, a))
        self._kept, self._kept_points = [], 0
        self._map_grid = self._darpa_thin = None

    def finish(self):
        """The run is over: the newest alignment is final. Without one a map of darpa
        messages only is final as it is; one with map-frame messages cannot be placed
        (`compare` then gives None)."""
        with self._lock:
            if self.final or self._needs_alignment():
                return
            self._make_final()

    # ---------------------------------------------------------------- comparing
    @property
    def due(self):
        """True when the map or the alignment changed since the last comparison and the
        map can be placed in darpa."""
        with self._lock:
            return not self._needs_alignment() and self._version > 0 and \
                (self._version, self._alignment_version) != self._scored_at

    def _darpa_points(self, kept, T):
        """The map in darpa from a snapshot: the darpa grid's points (`kept` None), or the
        kept arrays, the map-frame ones moved by T, filtered."""
        if kept is None:
            return T
        kept = [a if in_darpa else apply(T, a) for a, in_darpa in kept if len(a)]
        if not kept:
            return np.zeros((0, 3))
        return voxel_filter(np.vstack(kept), self.voxel)

    def compare(self) -> Optional[MapComparison]:
        """Score the newest state (None without an alignment or a message yet)."""
        with self._compare_lock:
            with self._lock:
                if self._needs_alignment() or self._version == 0:
                    return None
                state = (self._version, self._alignment_version)
                # (the arrays kept are never changed in place: filtering them is done
                # outside the lock, while messages go on being taken)
                snapshot = (None, self._grid.points()) if self.final else \
                    (self._kept_arrays(), self.T_darpa_map)
                if state[0] > self._scored_at[0]:
                    self.skipped += state[0] - self._scored_at[0] - 1
                self._scored_at = state
                self.scored += 1
            return self.index.compare(self._darpa_points(*snapshot), self.tolerance,
                                      CURVE_TOLERANCES, source=self.source)

    def counts(self):
        """(messages taken, comparisons made, states skipped)."""
        with self._lock:
            return self.updates, self.scored, self.skipped
