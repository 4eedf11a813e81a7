"""A simulated Ouster-like spinning LiDAR, ray-cast against `sim.tunnel` geometry.

OS1-16-like: 16 beams evenly over +-16.6 deg elevation, 512 columns over 360 deg of
azimuth, 10 Hz, ranges 0.5-60 m, range noise N(0, 1.5 cm), 3 % random dropouts (and no
return past 60 m or from a ray grazing a bump, see sim.tunnel). Every scan is cast from
one pose (the TRUE pose at its stamp: no motion distortion, so the SLAM need not
deskew). Points are in the sensor frame `chinook/ouster` (x forward, y left, z up),
mounted on `chinook/base` at MOUNT_XYZ with no rotation. The cloud is unorganised
(height 1): dropped returns are left out. Noise and dropouts are seeded per scan
(seed, scan index), so a run is deterministic. Ranges are whole millimetres, as an Ouster
reports them; the geometry is `core.portable` arithmetic, so the clouds are the same bytes
on every processor.
"""

import math

import numpy as np

from ..bags import ros1_messages
from ..core import portable

FRAME = 'chinook/ouster'
TOPIC = '/chinook/ouster/points'
BEAMS = 16
COLUMNS = 512
RATE_HZ = 10.0
ELEVATION_DEG = 16.6
MIN_RANGE = 0.5
MAX_RANGE = 60.0
RANGE_NOISE = 0.015
DROPOUT = 0.03
#: T_base_ouster: on the chassis, 0.55 m above the base (floor-level) frame
MOUNT_XYZ = (0.05, 0.0, 0.55)


def mount_transform():
    T = np.eye(4)
    T[:3, 3] = MOUNT_XYZ
    return T


def beam_directions(beams=BEAMS, columns=COLUMNS, elevation_deg=ELEVATION_DEG):
    """Unit directions in the sensor frame, (beams * columns) x 3, beam-major."""
    el = np.radians(np.linspace(-elevation_deg, elevation_deg, beams))
    az = np.arange(columns) * (2.0 * math.pi / columns)
    E, A = np.meshgrid(el, az, indexing='ij')
    (sE, cE), (sA, cA) = portable.sincos(E), portable.sincos(A)
    return np.stack([cE * cA, cE * sA, sE], axis=-1).reshape(-1, 3)


class Lidar:
    def __init__(self, tunnel, seed=1, beams=BEAMS, columns=COLUMNS, noise=RANGE_NOISE,
                 dropout=DROPOUT, max_range=MAX_RANGE, min_range=MIN_RANGE):
        self.tunnel = tunnel
        self.seed = seed
        self.beams, self.columns = beams, columns
        self.noise, self.dropout = noise, dropout
        self.max_range, self.min_range = max_range, min_range
        self.dirs = beam_directions(beams, columns)
        self.rings = np.repeat(np.arange(beams, dtype=np.uint16), columns)

    def scan(self, T_world_sensor, index=0, noiseless=False):
        """(points N x 3 float32 in the sensor frame, ring per point, true ranges) of one
        scan from the world pose of the sensor."""
        R, o = T_world_sensor[:3, :3], T_world_sensor[:3, 3]
        r = self.tunnel.cast(o, portable.matmul(self.dirs, R.T), self.max_range)
        keep = np.isfinite(r) & (r >= self.min_range)
        if not noiseless:
            rng = np.random.RandomState((self.seed * 1000003 + index) % (2 ** 32))
            r = r + self.noise * portable.standard_normal(rng, len(r))
            keep &= rng.uniform(size=len(r)) >= self.dropout
        # whole millimetres, as an Ouster reports its ranges
        r = np.where(keep, r, 0.0)
        r = np.rint(r * 1000.0) / 1000.0
        pts = (self.dirs[keep] * r[keep, None]).astype(np.float32)
        return pts, self.rings[keep], r[keep]

    def as_dict(self):
        return {'model': 'Ouster OS1-16-like', 'beams': self.beams, 'columns': self.columns,
                'elevation_deg': [-ELEVATION_DEG, ELEVATION_DEG], 'rate_hz': RATE_HZ,
                'min_range_m': self.min_range, 'max_range_m': self.max_range,
                'range_noise_m': self.noise, 'dropout': self.dropout, 'frame': FRAME,
                'topic': TOPIC, 'mount_xyz': list(MOUNT_XYZ),
                'cast_from': 'the true pose at the stamp (no motion distortion)'}


def point_cloud2(points, rings, stamp_ns, frame=FRAME):
    """sensor_msgs/PointCloud2 (bags.ros1_messages) with float32 x y z intensity (point
    step 16) at `stamp_ns`; intensity carries the beam (ring) index times 10 (there is
    no reflectivity model)."""
    n = len(points)
    a = np.empty((n, 4), dtype='<f4')
    a[:, :3] = points
    a[:, 3] = rings.astype(np.float32) * 10.0
    f32 = ros1_messages.FLOAT32
    return ros1_messages.point_cloud2(
        stamp_ns, frame, 1, n, [('x', 0, f32, 1), ('y', 4, f32, 1), ('z', 8, f32, 1),
                                ('intensity', 12, f32, 1)], 16, 16 * n, a.tobytes())


