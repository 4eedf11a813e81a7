"""The live map scorer's state (the map_scoring node's core), with no ROS import.

Map messages arrive faster than a comparison with millions of surveyed points can be
made, and the alignment to darpa is refined while they do. So the two are kept apart:

- `add(points_map)` gathers every message, in the map frame, through a voxel grid
  (accumulated) or in place of the last one (`last`): no message is ever dropped, so the
  final map is the same however busy the machine is;
- `compare()` scores the newest state with the newest alignment (`set_alignment`); a
  state replaced by a newer one before a comparison got to it is counted as skipped,
  never scored late. One comparison at a time: the CPU it takes is bounded by one core.

The final numbers (`compare()` once every message is in) are those of `subt_score map`
on the same messages, TF and alignment.
"""

import threading
from typing import Optional

import numpy as np

from .metrics import CURVE_TOLERANCES, GroundTruthIndex, MapComparison, VoxelGrid
from .sources import apply


class LiveMap:
    """`index`: the surveyed cloud (filtered and cropped once); `tolerance`, `voxel`
    (metres); `last`: each message is the whole map."""

    def __init__(self, index: GroundTruthIndex, tolerance, voxel, last=False, source=''):
        self.index = index
        self.tolerance = float(tolerance)
        self.voxel = voxel
        self.last = bool(last)
        self.source = source
        self.grid = VoxelGrid(voxel)
        self.T_darpa_map: Optional[np.ndarray] = None
        self.updates = 0          # messages gathered
        self.scored = 0           # comparisons made
        self.skipped = 0          # map states replaced before a comparison got to them
        self.newest_ns = 0        # stamp of the newest message gathered
        self._version = 0         # map states so far (one per message)
        self._alignment_version = 0
        self._scored_at = (0, 0)  # (map state, alignment) of the last comparison
        self._lock = threading.Lock()
        self._compare_lock = threading.Lock()

    def add(self, points_map, stamp_ns):
        """One message's points (N x 3, the map frame, metres) gathered."""
        points_map = np.asarray(points_map, dtype=float).reshape(-1, 3)
        with self._lock:
            if self.last:
                self.grid = VoxelGrid(self.voxel)
            if len(points_map):
                self.grid.add(points_map)
            self.updates += 1
            self._version += 1
            self.newest_ns = max(self.newest_ns, int(stamp_ns))

    def set_alignment(self, T_darpa_map):
        """The newest fiducial alignment (4x4, map -> darpa); a change makes the map due
        for a comparison again."""
        T = np.asarray(T_darpa_map, dtype=float)
        with self._lock:
            if self.T_darpa_map is None or not np.array_equal(T, self.T_darpa_map):
                self.T_darpa_map = T
                self._alignment_version += 1

    @property
    def due(self):
        """True when the map or the alignment changed since the last comparison and the
        map can be placed in darpa."""
        with self._lock:
            return self.T_darpa_map is not None and self._version > 0 and \
                (self._version, self._alignment_version) != self._scored_at

    def compare(self) -> Optional[MapComparison]:
        """Score the newest state (None without an alignment or a message yet)."""
        with self._compare_lock:
            with self._lock:
                if self.T_darpa_map is None or self._version == 0:
                    return None
                state = (self._version, self._alignment_version)
                points, T = self.grid.points(), self.T_darpa_map
                if state[0] > self._scored_at[0]:
                    self.skipped += state[0] - self._scored_at[0] - 1
                self._scored_at = state
                self.scored += 1
            return self.index.compare(apply(T, points), self.tolerance, CURVE_TOLERANCES,
                                      source=self.source)

    def counts(self):
        """(messages gathered, comparisons made, states skipped)."""
        with self._lock:
            return self.updates, self.scored, self.skipped
