"""Invariants of offline scoring on the sample run (no master).

- A rigid motion of the whole scenario changes no score and no error: the surveyed
  frame moved by G (ground truth and fiducials written transformed) and the SLAM map
  frame moved by another rigid motion H (a TUM trajectory of the odometry, H x pose,
  scored with `--trajectory` semantics). 3-D figures are invariant under any G; the
  2-D ones (XY distance) only under a G that keeps the vertical, so the full check
  uses a yaw-and-translation G and a second one a general G for the 3-D figures.
- The order of the lines of the coded-artifacts file changes nothing: identical JSON.

(Scoring the same bag twice giving byte-identical JSON is test_offline.py's.)
"""

import json
import os
import random

import numpy as np
import pytest

from subt_scoring.offline import offline
from subt_scoring.core.config import ScoringConfig
from subt_scoring.offline.offline import TfOptions

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ARTIFACTS = os.path.join(REPO, 'artifacts')
BAG = os.path.join(ARTIFACTS, 'sample_sr.bag')
MAIN = os.path.join(ARTIFACTS, 'sample_sr.bag.artifacts')
GT = os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt')
FIDUCIALS = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')
TOL = 1e-6

pytestmark = pytest.mark.skipif(not os.path.exists(BAG), reason='the sample bag is made by make bags')

SCALARS = ('rmse', 'min_error', 'max_error', 'rmse_2d', 'min_error_2d', 'max_error_2d',
           'relative_rmse', 'length_m', 'duration_s')


def rotation(rng, yaw_only=False):
    if yaw_only:
        a = rng.uniform(-np.pi, np.pi)
        return np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0, 0, 1.0]])
    q = rng.normal(size=4)
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def rigid(rng, yaw_only=False, scale=100.0):
    T = np.eye(4)
    T[:3, :3] = rotation(rng, yaw_only)
    T[:3, 3] = rng.uniform(-scale, scale, size=3)
    return T


def transform_points_file(src, dst, G):
    """A `label x y z` file with every point moved by G (comments kept)."""
    out = []
    for raw in open(src):
        tokens = raw.split('#')[0].split()
        if not tokens:
            out.append(raw.rstrip('\n'))
            continue
        p = G[:3, :3].dot([float(v) for v in tokens[1:4]]) + G[:3, 3]
        out.append('%s %.12f %.12f %.12f' % (tokens[0], p[0], p[1], p[2]))
    dst.write_text('\n'.join(out) + '\n')
    return str(dst)


def quaternion_matrix(q):
    x, y, z, w = q
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    return T


def matrix_quaternion(R):
    """(x, y, z, w) of a rotation matrix (Shepperd's method)."""
    t = np.trace(R)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
        q[i] = s / 4
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
    return np.array(q) / np.linalg.norm(q)


@pytest.fixture(scope='module')
def odometry():
    """(stamp text, 4x4 chinook/odom <- chinook/base) of every odometry sample of the bag."""
    import rosbag
    out = []
    with rosbag.Bag(BAG) as bag:
        for _, msg, _ in bag.read_messages(topics=['/tf']):
            for t in msg.transforms:
                if (t.header.frame_id, t.child_frame_id) == ('chinook/odom', 'chinook/base'):
                    tr, q = t.transform.translation, t.transform.rotation
                    T = quaternion_matrix((q.x, q.y, q.z, q.w))
                    T[:3, 3] = (tr.x, tr.y, tr.z)
                    out.append(('%d.%09d' % (t.header.stamp.secs, t.header.stamp.nsecs), T))
    return out


def write_tum(path, odometry, H):
    lines = ['# t x y z qx qy qz qw: chinook/base in map, map moved by a rigid motion']
    for stamp, T in odometry:
        M = H.dot(T)
        lines.append('%s %s %s' % (stamp, ' '.join('%.12f' % v for v in M[:3, 3]),
                                   ' '.join('%.12f' % v for v in matrix_quaternion(M[:3, :3]))))
    path.write_text('\n'.join(lines) + '\n')
    return str(path)


def score_trajectory(tmp_path, name, gt, fiducials, tum):
    cfg = ScoringConfig(ground_truth=gt, fiducials=fiducials, artifacts=MAIN,
                        results=str(tmp_path / (name + '.json')), algorithm='Odometry')
    return offline.score(cfg, TfOptions(trajectory=tum)).results


def assert_same_figures(a, b, G=None, two_d=True):
    assert (a['score'], a['reports']) == (b['score'], b['reports'])
    for key in SCALARS:
        if (key.endswith('_2d') and not two_d) or key not in a:
            continue  # the final block has no duration or length
        if a[key] is None:
            assert b[key] is None, key
        else:
            assert b[key] == pytest.approx(a[key], abs=TOL), key
    if two_d:
        assert a['score_2d'] == b['score_2d']
    assert len(a['reports_detail']) == len(b['reports_detail'])
    for da, db in zip(a['reports_detail'], b['reports_detail']):
        assert (da['label'], da['time'], da['status'], da['gt_index'], da['scored']) == \
               (db['label'], db['time'], db['status'], db['gt_index'], db['scored'])
        assert db['error'] == pytest.approx(da['error'], abs=TOL)
        if two_d:
            assert db['error_2d'] == pytest.approx(da['error_2d'], abs=TOL)
        if G is not None and da['position'] is not None:
            moved = G[:3, :3].dot(da['position']) + G[:3, 3]
            assert np.linalg.norm(moved - db['position']) < TOL
    for key in ('residuals', 'leave_one_out'):
        for label, value in a['alignment'].get(key, {}).items():
            other = b['alignment'][key][label]
            assert (other is None) if value is None else other == pytest.approx(value, abs=TOL)
    assert b['alignment']['rms_residual'] == pytest.approx(a['alignment']['rms_residual'], abs=TOL)


@pytest.fixture(scope='module')
def reference(tmp_path_factory, odometry):
    tmp = tmp_path_factory.mktemp('reference')
    tum = write_tum(tmp / 'odom.tum', odometry, np.eye(4))
    return score_trajectory(tmp, 'reference', GT, FIDUCIALS, tum)


@pytest.mark.parametrize('seed', [1, 2, 3])
def test_rigid_motion_of_the_scenario_changes_no_score_or_error(tmp_path, odometry, reference, seed):
    rng = np.random.default_rng(seed)
    G = rigid(rng, yaw_only=True)   # the surveyed frame: keeps the vertical (2-D figures)
    H = rigid(rng)                  # the SLAM's map frame: any rigid motion
    gt = transform_points_file(GT, tmp_path / 'gt.txt', G)
    fiducials = transform_points_file(FIDUCIALS, tmp_path / 'fiducials.txt', G)
    tum = write_tum(tmp_path / 'moved.tum', odometry, H)
    moved = score_trajectory(tmp_path, 'moved', gt, fiducials, tum)
    assert reference['score'] == 5 and reference['reports'] == 7  # the sample run's 5/7
    assert_same_figures(reference, moved, G)
    assert_same_figures(reference['final'], moved['final'], G)


def test_general_rigid_motion_changes_no_3d_figure(tmp_path, odometry, reference):
    rng = np.random.default_rng(7)
    G, H = rigid(rng), rigid(rng)
    gt = transform_points_file(GT, tmp_path / 'gt.txt', G)
    fiducials = transform_points_file(FIDUCIALS, tmp_path / 'fiducials.txt', G)
    moved = score_trajectory(tmp_path, 'moved', gt, fiducials,
                             write_tum(tmp_path / 'moved.tum', odometry, H))
    assert_same_figures(reference, moved, G, two_d=False)


@pytest.mark.parametrize('seed', [1, 2])
def test_line_order_of_the_coded_artifacts_changes_nothing(tmp_path, seed):
    def run(artifacts, name):
        cfg = ScoringConfig(ground_truth=GT, fiducials=FIDUCIALS, artifacts=artifacts,
                            results=str(tmp_path / name / 'r.json'), algorithm='Odometry')
        return json.dumps(offline.score(cfg, TfOptions(bags=[BAG], odom_only=True)).results,
                          sort_keys=True)

    raw = open(MAIN).read().splitlines()
    comments = [l for l in raw if l.startswith('#')]
    records = [l for l in raw if l.strip() and not l.startswith('#')]
    shuffled = list(records)
    while shuffled == records:
        random.Random(seed).shuffle(shuffled)
    os.makedirs(tmp_path / 'shuffled')
    path = tmp_path / 'shuffled' / os.path.basename(MAIN)  # same name: same run name
    path.write_text('\n'.join(comments + shuffled) + '\n')
    assert run(str(path), 'b') == run(MAIN, 'a')
