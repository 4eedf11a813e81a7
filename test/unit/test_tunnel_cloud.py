"""The sample runs' surveyed-cloud stand-in (subt_scoring.sim.tunnel_cloud) and the EX
tunnel: the samples lie on the surfaces the simulated LiDAR sees, as densely as asked,
the same bytes on any CPU, and a map of the LiDAR's scans scores as it should."""

import progress  # (test/progress.py: no deadline, a stall)
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from subt_scoring.maps.metrics import score_map
from subt_scoring.core import course
from subt_scoring.sim import lidar, tunnel, tunnel_cloud

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
#: where Entry 2 meets A Butt (SR): two drifts and a niche, every wall axis-aligned
JUNCTION = (80.0, 8.0, 100.0, 25.0)
#: the A Butt junction and B Butt's bends (SR): every kind of piece and corner
BENDS = (60.0, -40.0, 130.0, 20.0)
NO_AVX512 = 'AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL'


def without_timber(t):
    t.boxes = []
    return t


@pytest.fixture(scope='module')
def sr_bends():
    t = without_timber(tunnel.sr_tunnel(1))
    return t, tunnel_cloud.surface_points(t, 0.1, timber=False, region=BENDS)


def test_ex_floor_is_course_floor_height_ex():
    rng = np.random.RandomState(0)
    x, y = rng.uniform(-20, 360, 200), rng.uniform(-20, 10, 200)
    z, dx, dy = tunnel.ex_floor(x, y)
    for i in range(len(x)):
        assert np.allclose((z[i], dx[i], dy[i]), course.floor_height_ex(x[i], y[i]), atol=1e-12)
    t = tunnel.ex_tunnel(1)
    assert {r.name.split('/')[0] for r in t.rects} >= {d.name for d in course.EX_DRIFTS}
    assert t.inside((40.0, 0.5, float(tunnel.ex_floor(40.0, 0.5)[0]) + 1.0))


def test_straight_smooth_drift_has_exactly_its_grid():
    t = without_timber(tunnel.Tunnel([course.Drift('d', [(0.0, 0.0), (50.0, 0.0)])],
                                     floor=tunnel.flat_floor, seed=1))
    t.rects = [r for r in t.rects if 'niche' not in r.name]
    t.roughness = tunnel.Roughness(1, rms=0.0)
    r = t.rects[0]
    s = 0.1
    p = tunnel_cloud.surface_points(t, s)
    cells = lambda length: math.ceil(length / s - 1e-9)  # noqa: E731
    walls = 2 * (cells(2 * r.a) + cells(2 * r.b)) * cells(t.height)
    area = 2 * (2 * r.a * 2 * r.b) + 2 * (2 * r.a + 2 * r.b) * t.height
    assert len(p) == walls + 2 * cells(2 * r.a) * cells(2 * r.b)
    assert len(p) == pytest.approx(area / s ** 2, rel=0.01)
    assert p[:, 2].min() == 0.0 and p[:, 2].max() == t.height


def union_area_and_perimeter(t, region, step=0.01):
    """Area and boundary length of the union of t's (axis-aligned) rectangles inside
    region, counted on a fine grid: area by cells, perimeter by the grid lines' crossings
    (exact for axis-aligned edges)."""
    x0, y0, x1, y1 = region
    xs, ys = np.arange(x0, x1, step) + step / 2, np.arange(y0, y1, step) + step / 2
    X, Y = np.meshgrid(xs, ys, indexing='ij')
    xy = np.stack([X.ravel(), Y.ravel()], axis=1)
    inside = tunnel_cloud._in_rects(xy, t.rects, margin=0.0).reshape(X.shape)
    crossings = (np.count_nonzero(np.diff(inside, axis=0))
                 + np.count_nonzero(np.diff(inside, axis=1)))
    return inside.sum() * step * step, crossings * step


def test_point_count_is_about_surface_area_over_spacing_squared():
    t = without_timber(tunnel.sr_tunnel(1))
    near = [r for r in t.rects if r.distance(((JUNCTION[0] + JUNCTION[2]) / 2,
                                              (JUNCTION[1] + JUNCTION[3]) / 2)) < 13.2]
    assert all(min(abs(r.u[0]), abs(r.u[1])) < 1e-12 for r in near)   # axis-aligned here
    area, perimeter = union_area_and_perimeter(t, JUNCTION)
    for s in (0.1, 0.2):
        p = tunnel_cloud.surface_points(t, s, timber=False, region=JUNCTION)
        expected = (2 * area + perimeter * t.height) / s ** 2
        assert len(p) == pytest.approx(expected, rel=0.04), (len(p), expected)


def nearest_centre_line(xy):
    best, best_d = None, math.inf
    for drift in course.SR_DRIFTS:
        pts = np.asarray(drift.points)
        for a, b in zip(pts[:-1], pts[1:]):
            s = np.clip(np.dot(xy - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
            c = a + s * (b - a)
            if np.linalg.norm(xy - c) < best_d:
                best, best_d = c, np.linalg.norm(xy - c)
    return best


def test_samples_lie_on_the_surface_the_lidar_sees(sr_bends):
    # a ray from the nearest centre-line point (1.5 m up; a niche's centre for a sample of
    # the niche: seen from the drift, its end walls are too grazing for the caster) towards
    # each of 400 samples meets the caster's rough surface at the sample
    t, p = sr_bends
    niches = [r for r in t.rects if 'niche' in r.name]
    rng = np.random.default_rng(1)
    off = []
    for q in p[rng.choice(len(p), 400, replace=False)]:
        niche = [r for r in niches if r.distance(q) < 0.6]
        c = niche[0].c if niche else nearest_centre_line(q[:2])
        o = np.array([c[0], c[1], float(t.floor(c[0], c[1])[0]) + 1.5])
        v = q - o
        dist = np.linalg.norm(v)
        off.append(t.cast(o, (v / dist)[None, :], 80.0)[0] - dist)
    off = np.array(off)
    on = np.abs(off) < 0.03
    # the rest: a bump of the rough rock in front of the sample (negative), or a ray
    # grazing a bump the caster passes (its documented limit)
    assert np.count_nonzero(on) >= 0.97 * len(off), np.sort(off[~on])
    assert np.count_nonzero(off > 0.03) <= 0.01 * len(off), np.sort(off[~on])


def test_no_wall_sample_inside_another_piece():
    # smooth surfaces, so every sample is on its face to the 1 mm rounding
    t = without_timber(tunnel.sr_tunnel(1))
    t.roughness = tunnel.Roughness(1, rms=0.0)
    p = tunnel_cloud.surface_points(t, 0.1, region=BENDS)
    f = t.floor(p[:, 0], p[:, 1])[0]
    flat = (np.abs(p[:, 2] - f) < 0.002) | (np.abs(p[:, 2] - f - t.height) < 0.002)
    walls = p[~flat]
    assert len(walls) > 0.4 * len(p)
    assert not tunnel_cloud._in_rects(walls[:, :2], t.rects, margin=0.002).any()
    assert tunnel_cloud._in_rects(walls[:, :2], t.rects, margin=-0.002).all()
    assert tunnel_cloud._in_rects(p[flat][:, :2], t.rects, margin=-0.002).all()
    # floor samples over two overlapping pieces are kept once: as dense as elsewhere
    floor = p[np.abs(p[:, 2] - f) < 0.002]
    junction = (np.abs(floor[:, 0] - 92.4) < 1.5) & (np.abs(floor[:, 1]) < 1.5)
    assert np.count_nonzero(junction) == pytest.approx(3.0 * 3.0 / 0.01, rel=0.1)


def test_timber_faces_are_on_the_boxes_in_the_free_space():
    t = tunnel.sr_tunnel(1)
    rock = tunnel_cloud.surface_points(t, 0.1, timber=False, region=JUNCTION)
    every = tunnel_cloud.surface_points(t, 0.1, timber=True, region=JUNCTION)
    assert np.array_equal(every[:len(rock)], rock)
    wood = every[len(rock):]
    assert len(wood) > 500
    on_face = np.zeros(len(wood), dtype=bool)
    for b in t.boxes:
        local = (wood - b.c) @ b.R
        within = np.all(np.abs(local) <= b.h + 0.001, axis=1)
        on_face |= within & np.any(np.abs(np.abs(local) - b.h) <= 0.001, axis=1)
    assert on_face.all()
    assert not tunnel_cloud._in_boxes(wood, t.boxes, margin=0.001).any()
    assert not tunnel_cloud._in_boxes(rock, t.boxes, margin=0.001).any()
    f = t.floor(wood[:, 0], wood[:, 1])[0]
    assert np.all((wood[:, 2] > f - 0.001) & (wood[:, 2] < f + t.height + 0.001))


PIECE = r'''
import hashlib, sys
import numpy as np
from subt_scoring.sim import tunnel, tunnel_cloud
p = tunnel_cloud.surface_points(tunnel.sr_tunnel(1), 0.1, region=(85.0, -10.0, 105.0, 10.0))
print(hashlib.md5(p.astype('<f4').tobytes()).hexdigest(), len(p))
'''


def test_the_same_bytes_with_and_without_avx512():
    def run(extra_env):
        env = dict(os.environ, PYTHONPATH=os.path.join(REPO, 'src'), **extra_env)
        proc = progress.run([sys.executable, '-c', PIECE], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
        assert proc.returncode == 0, proc.stderr[-2000:]
        return proc.stdout.split()
    md5, n = run({})
    assert int(n) > 10000
    assert run({'NPY_DISABLE_CPU_FEATURES': NO_AVX512}) == [md5, n]


def test_lidar_map_at_true_poses_covers_the_drift_and_deviates_almost_nowhere():
    # 31 scans along the SR entrance drift's centre-line (x -10..80), at the true poses
    t = tunnel.sr_tunnel(1)
    sensor = lidar.Lidar(t, seed=1)
    scans = []
    for k, x in enumerate(np.arange(-10.0, 81.0, 3.0)):
        T = np.eye(4)
        T[:3, 3] = (x, 0.0, float(tunnel.sr_floor(x, 0.0)[0]))
        T = T @ lidar.mount_transform()
        pts, _, _ = sensor.scan(T, index=k)
        scans.append(pts.astype(np.float64) @ T[:3, :3].T + T[:3, 3])
    box = (-16.0, -4.0, -5.0, 85.0, 4.0, 10.0)
    gt = tunnel_cloud.surface_points(t, 0.1, region=(-20.0, -5.0, 90.0, 5.0))
    r = score_map(np.concatenate(scans), gt, crop=box, source='lidar at true poses')
    curve = {c['tolerance_m']: c for c in r.metrics.curve}
    assert curve[0.25]['deviation'] < 1.0, r.metrics
    assert curve[1.0]['deviation'] < 0.2, r.metrics
    assert curve[1.0]['coverage'] > 90.0, r.metrics
    assert r.metrics.median_m < 0.05
