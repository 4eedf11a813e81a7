"""The tunnel geometry and the simulated LiDAR (subt_scoring.sim.tunnel, .lidar) and the
LiDAR run's committed files (subt_scoring.sim.lidar_run)."""

import json
import math
import os

import numpy as np
import pytest

from subt_scoring.core.lidar_odometry import xyz_from_cloud
from subt_scoring.core import course
from subt_scoring.sim import lidar, lidar_run, run, tunnel

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
ARTIFACTS = os.path.join(REPO, 'artifacts')


def straight(seed=1, rough=True, timber=False, niches=False):
    """One straight drift along x (0..100 m) on a flat floor."""
    t = tunnel.Tunnel([course.Drift('d', [(0.0, 0.0), (100.0, 0.0)])],
                      floor=tunnel.flat_floor, seed=seed)
    if not rough:
        t.roughness = tunnel.Roughness(seed, rms=0.0)
    if not timber:
        t.boxes = []
    if not niches:
        t.rects = [r for r in t.rects if 'niche' not in r.name]
    return t


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def test_sr_floor_is_run_floor_height():
    rng = np.random.RandomState(0)
    x, y = rng.uniform(-20, 150, 200), rng.uniform(-140, 40, 200)
    z, dx, dy = tunnel.sr_floor(x, y)
    for i in range(len(x)):
        assert np.allclose((z[i], dx[i], dy[i]), run.floor_height(x[i], y[i]), atol=1e-12)


def test_smooth_walls_floor_ceiling_at_the_computed_range():
    t = straight(rough=False)
    w = t.drift_widths['d']
    o = np.array([50.0, 0.3, 1.0])
    d = np.array([[0, 1, 0], [0, -1, 0], [0, 0, -1], [0, 0, 1],
                  unit([0, 1, 1]), unit([1, 0, -0.2])])
    r = t.cast(o, d, max_range=60.0)
    expected = [w / 2 - 0.3, w / 2 + 0.3, 1.0, tunnel.HEIGHT - 1.0,
                math.sqrt(2) * min(w / 2 - 0.3, tunnel.HEIGHT - 1.0), 1.0 / 0.2 * math.sqrt(1.04)]
    assert np.allclose(r, expected, atol=1e-9), (r, expected)
    # the end wall (lengthened by half a width) and nothing past max_range
    assert np.isclose(t.cast(o, np.array([[-1.0, 0, 0]]), 60.0)[0], 50.0 + w / 2)
    assert np.isinf(t.cast(o, np.array([[1.0, 0, 0]]), 40.0)[0])


def test_rough_wall_at_the_range_of_the_displaced_surface():
    t = straight(rough=True)
    w = t.drift_widths['d']
    o = np.array([50.0, 0.0, 1.5])
    returned = 0
    for x in np.linspace(47.0, 53.0, 13):
        d = unit([x - 50.0, w / 2, 0.0])[None]
        r = t.cast(o, d, 60.0)[0]
        if not np.isfinite(r):
            continue                       # no convergence on a bump: no return
        returned += 1
        p = o + r * d[0]
        # on the surface y = w/2 + h(p): the wall moved into the rock by h
        assert abs(p[1] - (w / 2 + t.roughness(p[None])[0])) < 2e-3, (x, p)
    assert returned >= 10
    assert 0.1 < np.std([t.roughness(np.array([[x, w / 2, 1.5]]))[0]
                         for x in np.linspace(0, 100, 400)]) < 0.25


def test_roughness_is_the_same_surface_from_two_poses():
    """A point one pose sees on a rough wall, floor or ceiling is where a second pose's
    ray towards it ends too (away from the edges, where the caster picks the surface the
    smooth ray meets first), and nearly everywhere in the SR tunnel."""
    for t, a, b, strict in (
            (straight(seed=3), np.array([40.0, 0.4, 0.6]), np.array([41.2, -0.5, 0.5]), True),
            (tunnel.sr_tunnel(seed=1),
             np.array([40.0, 0.4, float(tunnel.sr_floor(40.0, 0.4)[0]) + 0.6]),
             np.array([47.0, -0.6, float(tunnel.sr_floor(47.0, -0.6)[0]) + 0.5]), False)):
        dirs = lidar.beam_directions(8, 64)
        r = t.cast(a, dirs, 60.0)
        dirs, r = dirs[np.isfinite(r)], r[np.isfinite(r)]
        hits = a + r[:, None] * dirs
        dist = np.linalg.norm(hits - b, axis=1)
        keep = (dist > 0.5) & (dist < 10.0)
        if strict:
            w = t.drift_widths['d']
            keep &= (np.abs(hits[:, 1]) < w / 2 - 0.4) | \
                ((hits[:, 2] > 0.4) & (hits[:, 2] < tunnel.HEIGHT - 0.4))
        errors = []
        for p in hits[keep]:
            if strict:
                # steeper than the surface's slope (|grad h| <= ~0.7) from both poses:
                # there the ray meets the rough surface once. (A grazing ray may pass a
                # bump protruding from the surface: the caster refines the intersection
                # near the smooth surface only.)
                n = np.array([0.0, 1.0, 0.0]) if abs(p[1]) >= w / 2 - 0.4 else \
                    np.array([0.0, 0.0, 1.0])
                if min(abs(unit(p - a) @ n), abs(unit(p - b) @ n)) < 0.8:
                    continue
            rb = t.cast(b, unit(p - b)[None], 60.0)[0]
            # (a bump in front of it from b occludes it; nothing may pass behind it)
            if np.isfinite(rb) and rb > np.linalg.norm(p - b) - 0.05:
                errors.append(abs(rb - np.linalg.norm(p - b)))
        errors = np.array(errors)
        assert len(errors) >= 20
        if strict:
            # the same rough surface, to the Newton tolerance (a third of the range noise)
            assert errors.max() < 5e-3, errors.max()
        else:
            # (grazing rays passing protruding bumps are the rest)
            assert np.median(errors) < 1e-3 and np.mean(errors < 5e-3) > 0.75


def test_timber_post_is_hit_before_the_wall():
    t = straight(rough=False, timber=True)
    post = next(bx for bx in t.boxes if 'post' in bx.name and bx.c[1] > 0)
    o = np.array([post.c[0], 0.0, 1.0])
    r = t.cast(o, np.array([[0.0, 1.0, 0.0]]), 60.0)[0]
    assert np.isclose(r, post.c[1] - tunnel.TIMBER_SECTION / 2)


def test_niches_and_junctions_open_the_wall():
    t = tunnel.sr_tunnel(seed=1)
    # at the A Butt junction (x = 92.4) a ray to the right runs down A Butt
    o = np.array([92.4, 0.0, float(tunnel.sr_floor(92.4, 0.0)[0]) + 0.5])
    assert t.cast(o, np.array([[0.0, -1.0, 0.0]]), 60.0)[0] > 30.0
    niche = next(r for r in t.rects if 'niche' in r.name and r.name.startswith('Entry 1'))
    o = np.array([niche.c[0], 0.0, float(tunnel.sr_floor(niche.c[0], 0.0)[0]) + 0.5])
    side = np.sign(niche.c[1])
    r = t.cast(o, np.array([[0.0, side, 0.0]]), 60.0)[0]
    assert r > t.drift_widths['Entry 1'] / 2 + 0.8


def test_deterministic_from_the_seed():
    pose = np.eye(4)
    pose[:3, 3] = (30.0, 0.2, float(tunnel.sr_floor(30.0, 0.2)[0]) + 0.55)
    a = lidar.Lidar(tunnel.sr_tunnel(seed=1), seed=1).scan(pose, index=7)
    b = lidar.Lidar(tunnel.sr_tunnel(seed=1), seed=1).scan(pose, index=7)
    c = lidar.Lidar(tunnel.sr_tunnel(seed=2), seed=2).scan(pose, index=7)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert a[0].shape != c[0].shape or not np.array_equal(a[0], c[0])
    pts, rings, ranges = a
    n = lidar.BEAMS * lidar.COLUMNS
    assert 0.75 * n < len(pts) < 0.98 * n            # dropouts, grazing rays, max range
    assert np.allclose(np.linalg.norm(pts, axis=1), ranges, atol=1e-4)


def test_point_cloud2_round_trip():
    """Our serialization, decoded by genpy's sensor_msgs/PointCloud2 (the catkin build)."""
    sensor_msgs = pytest.importorskip('sensor_msgs.msg')
    pts = np.random.RandomState(1).uniform(-5, 5, (100, 3)).astype(np.float32)
    ours = lidar.point_cloud2(pts, np.arange(100, dtype=np.uint16) % 16, 5000000000)
    assert ours.md5sum == sensor_msgs.PointCloud2._md5sum
    msg = sensor_msgs.PointCloud2().deserialize(ours.data)
    assert msg.header.stamp.secs == 5 and msg.header.stamp.nsecs == 0
    assert msg.width == 100 and msg.point_step == 16 and msg.header.frame_id == lidar.FRAME
    assert np.array_equal(xyz_from_cloud(msg), pts.astype(float))  # what the adapters read


def generate(tmp_path_factory, name):
    out = tmp_path_factory.mktemp(name)
    r = lidar_run.LidarRun(seed=1, name=name)
    r.write_artifacts(str(out / (name + '.bag.artifacts')))
    truth = json.loads(run.dumps(r.truth(name + '.bag.artifacts')))
    return r, out, truth


@pytest.fixture(scope='module')
def generated(tmp_path_factory):
    return generate(tmp_path_factory, 'sr_lidar')


@pytest.fixture(scope='module')
def generated_loop(tmp_path_factory):
    return generate(tmp_path_factory, 'sr_lidar_loop')


def close(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(close(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(close(x, y) for x, y in zip(a, b))
    if isinstance(a, float):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)
    return a == b


def test_lidar_run_reproduces_committed_files(generated):
    r, out, truth = generated
    assert open(str(out / 'sr_lidar.bag.artifacts'), 'rb').read() == \
        open(os.path.join(ARTIFACTS, 'sr_lidar.bag.artifacts'), 'rb').read()
    assert close(truth, json.load(open(os.path.join(ARTIFACTS, 'sr_lidar.truth.json'))))


def test_lidar_run_route_inside_the_tunnel(generated):
    r, _, truth = generated
    assert 60.0 < truth['bag']['duration_s'] < 130.0
    labels = [e['label'] for e in truth['reports']['sr_lidar.bag.artifacts']]
    assert labels[:4] == ['fiducial_4', 'fiducial_5', 'fiducial_6', 'fiducial_7']
    assert len(labels) - 4 >= 2
    for k in range(0, r.n, 50):
        p = r.sensor_pose(k)[:3, 3]
        assert r.tunnel.inside(p), (k, p)


def test_loop_run_reproduces_committed_files_and_goes_round_the_loop(generated_loop):
    r, out, truth = generated_loop
    assert open(str(out / 'sr_lidar_loop.bag.artifacts'), 'rb').read() == \
        open(os.path.join(ARTIFACTS, 'sr_lidar_loop.bag.artifacts'), 'rb').read()
    assert close(truth, json.load(open(os.path.join(ARTIFACTS, 'sr_lidar_loop.truth.json'))))
    for k in range(0, r.n, 50):
        assert r.tunnel.inside(r.sensor_pose(k)[:3, 3]), k
    # the true path: every second, from the first cloud; past the A Butt junction twice,
    # more than 100 m of travel apart (the loop)
    poses = truth['true_path']['poses']
    assert poses[0]['stamp_ns'] == truth['bag']['first_stamp_ns']
    assert len(poses) == int(truth['bag']['duration_s']) + 1
    xy = np.array([np.array(p['T_darpa_base'])[:2, 3] for p in poses])
    near = np.flatnonzero(np.linalg.norm(xy - (92.4, 0.0), axis=1) < 3.0)
    travelled = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    assert travelled[near].max() - travelled[near].min() > 100.0
    labels = [e['label'] for e in truth['reports']['sr_lidar_loop.bag.artifacts']][4:]
    assert labels.count('fire_extinguisher') == 3 and labels.count('cell_phone') == 2
