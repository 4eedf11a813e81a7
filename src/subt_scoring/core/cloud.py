"""The package's point cloud: an (N, 3) float64 array of points in one frame.

As open3d's `PointCloud`, one small type over the array; operations are functions that
return a new cloud (`metrics.voxel_filter`, `metrics.crop`), file I/O is `cloud_io`.
"""

from dataclasses import dataclass, replace
from typing import Optional

import numpy as np


@dataclass
class Cloud:
    """`points`: (N, 3) float64, metres, in `frame` ('' when the source names none);
    `stamp_ns`: ROS time of the cloud (None for a file); `dropped`: points left out when
    it was read because a coordinate was NaN or infinite; `source`: where it came from,
    for messages (a path, `bag:topic`)."""
    points: np.ndarray
    frame: str = ''
    stamp_ns: Optional[int] = None
    dropped: int = 0
    source: str = ''

    def __post_init__(self):
        p = np.asarray(self.points, dtype=np.float64)
        if p.size == 0:
            p = p.reshape(0, 3)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError('a cloud is (N, 3) points, got shape %s' % (p.shape,))
        self.points = p

    def __len__(self):
        return len(self.points)

    def with_points(self, points, **changes):
        """A copy holding `points` (and any other field changed)."""
        return replace(self, points=points, **changes)


def finite(points):
    """(the rows of `points` whose three coordinates are finite, how many were not)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    good = np.isfinite(p)
    # the flat test first: a row-wise all() over (N, 3) is 10x slower, and most clouds
    # (tens of millions of points in a survey) have nothing to drop
    if good.all():
        return p, 0
    keep = good.all(axis=1)
    return p[keep], int(len(p) - np.count_nonzero(keep))
