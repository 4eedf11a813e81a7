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
"""

import threading
from typing import Optional

import numpy as np

from .metrics import CURVE_TOLERANCES, GroundTruthIndex, MapComparison, VoxelGrid, voxel_filter
from .sources import apply

#: points kept in the map frame, as they came, until the alignment is final
KEEP_LIMIT = 10_000_000


class LiveMap:
    """`index`: the surveyed cloud (filtered and cropped once); `tolerance`, `voxel`
    (metres); `last`: each message is the whole map."""

    def __init__(self, index: GroundTruthIndex, tolerance, voxel, last=False, source='',
                 keep_limit=KEEP_LIMIT):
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
        self._kept = []           # map-frame arrays, before the alignment is final
        self._kept_points = 0
        self._map_grid = None     # the kept points thinned (past keep_limit)
        self._grid = VoxelGrid(voxel)   # darpa, once final
        self._version = 0         # map states so far (one per message)
        self._alignment_version = 0
        self._scored_at = (0, 0)  # (map state, alignment) of the last comparison
        self._lock = threading.Lock()
        self._compare_lock = threading.Lock()

    # ---------------------------------------------------------------- taking messages
    def add(self, points_map, stamp_ns):
        """One message's points (N x 3, the map frame, metres)."""
        points_map = np.asarray(points_map, dtype=float).reshape(-1, 3)
        with self._lock:
            if self.last:
                self._kept, self._kept_points, self._map_grid = [], 0, None
                self._grid = VoxelGrid(self.voxel)
            if self.final:
                if len(points_map):
                    self._grid.add(apply(self.T_darpa_map, points_map))
            else:
                self._keep(points_map)
            self.updates += 1
            self._version += 1
            self.newest_ns = max(self.newest_ns, int(stamp_ns))

    def _keep(self, points_map):
        self._kept.append(points_map)
        self._kept_points += len(points_map)
        if self._kept_points > self.keep_limit:
            if self._map_grid is None:
                self._map_grid = VoxelGrid(self.voxel / 2.0 if self.voxel else 0)
                self.thinned = True
            for a in self._kept:
                self._map_grid.add(a)
            self._kept, self._kept_points = [], 0

    def _kept_arrays(self):
        out = [self._map_grid.points()] if self._map_grid is not None else []
        return out + self._kept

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
                self.final = True
                for a in self._kept_arrays():
                    if len(a):
                        self._grid.add(apply(T, a))
                self._kept, self._kept_points, self._map_grid = [], 0, None

    # ---------------------------------------------------------------- comparing
    @property
    def due(self):
        """True when the map or the alignment changed since the last comparison and the
        map can be placed in darpa."""
        with self._lock:
            return self.T_darpa_map is not None and self._version > 0 and \
                (self._version, self._alignment_version) != self._scored_at

    def _darpa_points(self, kept, T):
        """The map in darpa from a snapshot: the darpa grid's points (`kept` None), or the
        kept map-frame arrays moved by T and filtered."""
        if kept is None:
            return T
        kept = [a for a in kept if len(a)]
        if not kept:
            return np.zeros((0, 3))
        return voxel_filter(apply(T, np.vstack(kept)), self.voxel)

    def compare(self) -> Optional[MapComparison]:
        """Score the newest state (None without an alignment or a message yet)."""
        with self._compare_lock:
            with self._lock:
                if self.T_darpa_map is None or self._version == 0:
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
