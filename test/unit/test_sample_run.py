"""The deterministic sample run (scripts/make_sample_run, subt_scoring.sim.run).

Checks the committed artifacts/ text files are what the generator makes, the bag's TF
against the truth file, the coded points against the true poses, and that the wheel
odometry drifts the way the demo needs: computed here with this file's own Kabsch on the
four fiducials, independently of the package's alignment and scoring code. No ROS
master; the bag is read with rosbag.
"""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from subt_scoring import formats
from subt_scoring.sim import run as sim

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ARTIFACTS = os.path.join(REPO, 'artifacts')
GT = os.path.join(REPO, 'ground_truth')
SCRIPT = os.path.join(REPO, 'scripts', 'make_sample_run')
NAME = 'sample_sr'
TEXT_FILES = (NAME + '.bag.artifacts', NAME + '_faults.bag.artifacts', NAME + '.truth.json')
MAIN, FAULTS = TEXT_FILES[0], TEXT_FILES[1]
T0_NS = 1566248111460000000
STEP_NS = 20000000
THRESHOLD = 5.0


@pytest.fixture(scope='module')
def generated(tmp_path_factory):
    out = tmp_path_factory.mktemp('sample_run')
    subprocess.run([sys.executable, SCRIPT, '--out-dir', str(out)], check=True,
                   capture_output=True, cwd=str(out))
    return str(out)


@pytest.fixture(scope='module')
def truth(generated):
    with open(os.path.join(generated, NAME + '.truth.json')) as f:
        return json.load(f)


def _stamp_ns(t):
    return t.secs * 1000000000 + t.nsecs


def _matrix(tq):
    """Our own quaternion (x, y, z, w) + translation -> 4x4."""
    t, q = np.asarray(tq[:3], float), np.asarray(tq[3:], float)
    x, y, z, w = q / np.linalg.norm(q)
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    T[:3, 3] = t
    return T


def _tq(transform):
    tr, r = transform.translation, transform.rotation
    return [tr.x, tr.y, tr.z, r.x, r.y, r.z, r.w]


@pytest.fixture(scope='module')
def bag_tf(generated):
    import rosbag
    odom, maps, static, receive = {}, [], [], []
    with rosbag.Bag(os.path.join(generated, NAME + '.bag')) as bag:
        connections = {c.topic: c.header for c in bag._connections.values()}
        for topic, msg, t in bag.read_messages():
            receive.append((topic, _stamp_ns(t)))
            for ts in msg.transforms:
                key = (ts.header.frame_id, ts.child_frame_id)
                stamp = _stamp_ns(ts.header.stamp)
                if topic == '/tf_static':
                    static.append((key, stamp, _tq(ts.transform)))
                elif key == ('chinook/odom', 'chinook/base'):
                    assert stamp not in odom
                    odom[stamp] = _tq(ts.transform)
                elif key == ('map', 'chinook/odom'):
                    maps.append((stamp, _tq(ts.transform)))
                else:
                    raise AssertionError('unexpected transform %s' % (key,))
    return {'odom': odom, 'map': maps, 'static': static, 'receive': receive,
            'connections': connections}


def _kabsch(src, dst):
    """Rigid T (no scale) minimising sum |T src_i - dst_i|^2 (Umeyama without scale)."""
    src, dst = np.asarray(src, float), np.asarray(dst, float)
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    U, _, Vt = np.linalg.svd((src - cs).T @ (dst - cd))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = cd - R @ cs
    return T


def _apply(T, p):
    T = np.asarray(T, float)
    return T[:3, :3] @ np.asarray(p, float) + T[:3, 3]


# --------------------------------------------------------------------------- files

def _close(a, b, path='truth'):
    """JSON values equal, floats to 1e-9 relative: the last digits of a float depend on
    the BLAS numpy runs on (reference BLAS vs OpenBLAS differ), nothing else may."""
    if isinstance(a, float) or isinstance(b, float):
        assert a == pytest.approx(b, rel=1e-9, abs=1e-9), path
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            _close(a[k], b[k], '%s.%s' % (path, k))
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, '%s[%d]' % (path, i))
    else:
        assert a == b, path


@pytest.mark.parametrize('filename', TEXT_FILES)
def test_generation_reproduces_committed_files(generated, filename):
    with open(os.path.join(generated, filename), 'rb') as f:
        made = f.read()
    with open(os.path.join(ARTIFACTS, filename), 'rb') as f:
        committed = f.read()
    if filename.endswith('.json'):
        _close(json.loads(made), json.loads(committed))
    else:
        assert made == committed, '%s differs from a fresh make_sample_run' % filename


def test_bag_only_writes_only_the_same_bag(generated, tmp_path):
    subprocess.run([sys.executable, SCRIPT, '--out-dir', str(tmp_path), '--bag-only'],
                   check=True, capture_output=True)
    assert sorted(os.listdir(str(tmp_path))) == [NAME + '.bag']
    with open(os.path.join(generated, NAME + '.bag'), 'rb') as a, \
            open(str(tmp_path / (NAME + '.bag')), 'rb') as b:
        assert a.read() == b.read()
    assert os.path.getsize(str(tmp_path / (NAME + '.bag'))) < 5e6


def test_script_is_not_executable_in_git():
    try:
        out = subprocess.run(['git', 'ls-files', '-s', 'scripts/make_sample_run'], cwd=REPO,
                             capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip('not a git checkout')
    if not out:
        pytest.skip('scripts/make_sample_run is not committed yet')
    assert out.split()[0] == '100644'
    with open(SCRIPT) as f:
        assert f.readline() == '#!/usr/bin/env python3\n'


def test_other_seed_changes_only_the_noise(tmp_path):
    run = sim.SampleRun(seed=2)
    base = sim.SampleRun(seed=1)
    assert [e['k'] for e in run.reports] == [e['k'] for e in base.reports]
    assert not np.allclose(run.odom[-1], base.odom[-1])


def test_embedded_survey_matches_ground_truth_files():
    gt = formats.read_ground_truth(os.path.join(GT, 'gt_sr_B.txt'))
    assert [(p.label, p.position) for p in gt] == [(l, tuple(p)) for l, p in sim.GT_SR_B]
    fid = formats.read_fiducials(os.path.join(GT, 'fiducials_sr.txt'))
    assert {p.label: p.position for p in fid} == \
        {'fiducial_%d' % i: tuple(p) for i, p in sim.FIDUCIALS_SR.items()}


# --------------------------------------------------------------------------- coded lines

def _read(generated, filename):
    return formats.read_coded_artifacts(os.path.join(generated, filename))


@pytest.mark.parametrize('filename', (MAIN, FAULTS))
def test_truth_describes_every_line(generated, truth, filename):
    lines = _read(generated, filename)
    entries = truth['reports'][filename]
    assert len(lines) == len(entries)
    with open(os.path.join(generated, filename)) as f:
        times = [line.split()[1] for line in f if line.strip() and not line.startswith('#')]
    for r, e, text in zip(lines, entries, times):
        assert e['label'] == r.label
        assert e['time'] == text
        assert e['stamp_ns'] == r.stamp_ns == formats.parse_stamp_ns(text)
        assert e['point_report'] == list(r.point_report)
        assert e['point_image'] == list(r.point_image)
        assert (e['u'], e['v']) == (r.u, r.v)
        assert r.report_frame == 'chinook/base'
        assert r.image_frame == 'chinook/multisense/left_camera_optical_frame'


@pytest.mark.parametrize('filename', (MAIN, FAULTS))
def test_fiducials_first_then_reports_in_time_order(generated, filename):
    lines = _read(generated, filename)
    kinds = [r.is_fiducial for r in lines]
    assert kinds == sorted(kinds, reverse=True)
    fids = [r for r in lines if r.is_fiducial]
    arts = [r for r in lines if not r.is_fiducial]
    assert [r.label for r in fids] == ['fiducial_4', 'fiducial_5', 'fiducial_6', 'fiducial_7']
    by_time = [r.label for r in sorted(fids, key=lambda r: r.stamp_ns)]
    assert by_time[:3] != ['fiducial_4', 'fiducial_5', 'fiducial_6']   # not in id order
    assert len(set(r.stamp_ns for r in fids)) == 4
    assert by_time[3] == 'fiducial_7'
    assert [r.stamp_ns for r in arts] == sorted(r.stamp_ns for r in arts)
    # fiducial pixels keep 6 decimals, artifact pixels are whole
    assert all(float(r.u).is_integer() and float(r.v).is_integer() for r in arts)


@pytest.mark.parametrize('filename', (MAIN, FAULTS))
def test_points_are_true_positions_in_true_base(truth, filename):
    T_base_cam = np.asarray(truth['camera']['T_base_camera'])
    cam = truth['camera']
    for e in truth['reports'][filename]:
        T = np.asarray(e['T_darpa_base'])
        expected = np.linalg.inv(T) @ np.append(e['true_position_darpa'], 1.0)
        assert np.allclose(e['point_report'], expected[:3], atol=1e-6, rtol=0), e['line']
        pc = np.linalg.inv(T_base_cam) @ np.append(e['point_report'], 1.0)
        assert np.allclose(e['point_image'], pc[:3], atol=2e-6, rtol=0)
        # in front of the camera and inside the image
        x, y, z = e['point_image']
        assert z > 0
        u, v = cam['cx'] + cam['fx'] * x / z, cam['cy'] + cam['fy'] * y / z
        assert 0 <= e['u'] < cam['width'] and 0 <= e['v'] < cam['height']
        tol = 0.5 + 1e-6 if e['kind'] == 'artifact' else 1e-4
        assert abs(u - e['u']) <= tol and abs(v - e['v']) <= tol
        rng = float(np.linalg.norm(e['point_image']))
        if e['kind'] == 'fiducial':
            assert (3.0 <= rng <= 5.6) if e['fiducial_id'] != 7 else (3.0 <= rng <= 5.0)
        elif e['fault'] is None:
            assert 2.0 <= rng <= 8.0


def test_truth_positions_are_the_survey(truth):
    gt = formats.read_ground_truth(os.path.join(GT, 'gt_sr_B.txt'))
    fid = {p.label: p.position for p in formats.read_fiducials(os.path.join(GT, 'fiducials_sr.txt'))}
    for e in truth['reports'][FAULTS]:
        if e['kind'] == 'fiducial':
            assert tuple(e['true_position_darpa']) == fid[e['label']]
        elif e['gt_index'] is not None:
            assert gt[e['gt_index']].label == e['label']
            assert tuple(e['true_position_darpa']) == gt[e['gt_index']].position
        else:
            assert e['fault'] == 'unknown_label'
    # the tag 7 sighting is about 30 m inside, the gate ones outside the gate
    fids = {e['label']: np.asarray(e['T_darpa_base'])[:3, 3] for e in truth['reports'][MAIN]
            if e['kind'] == 'fiducial'}
    assert all(-6 < fids['fiducial_%d' % i][0] < 0 for i in (4, 5, 6))
    assert 22 < fids['fiducial_7'][0] < 29


def test_fault_lines(truth):
    main = truth['reports'][MAIN]
    faults = [e for e in truth['reports'][FAULTS] if e['fault']]
    assert [e['fault'] for e in faults] == ['unaligned', 'unknown_label', 'no_transform']
    plain = [e for e in truth['reports'][FAULTS] if not e['fault']]
    assert [(e['label'], e['stamp_ns']) for e in plain] == \
        [(e['label'], e['stamp_ns']) for e in main]
    fid_times = sorted(e['stamp_ns'] for e in main if e['kind'] == 'fiducial')
    unaligned, dog, late = faults
    assert fid_times[1] < unaligned['stamp_ns'] < fid_times[2]
    assert unaligned['label'] in formats.LABELS
    assert dog['label'] == 'robot_dog' and dog['label'] not in formats.LABELS
    assert late['stamp_ns'] == truth['bag']['last_stamp_ns'] + 30 * 1000000000
    assert late['in_bag'] is False and late['T_odom_base'] is None
    assert all(e['in_bag'] for e in truth['reports'][FAULTS] if e is not late)


# --------------------------------------------------------------------------- the bag

def test_stamps_are_exact_50hz_samples(truth, bag_tf):
    bag = truth['bag']
    assert bag['first_stamp_ns'] == T0_NS
    stamps = sorted(bag_tf['odom'])
    assert stamps[0] == T0_NS and stamps[-1] == bag['last_stamp_ns']
    assert stamps == list(range(T0_NS, bag['last_stamp_ns'] + 1, STEP_NS))
    assert 180 <= (bag['last_stamp_ns'] - T0_NS) * 1e-9 <= 250
    # bag receive times equal the header stamps and are in order
    receive = [t for _, t in bag_tf['receive']]
    assert receive == sorted(receive) and receive[0] == T0_NS
    assert max(receive) == bag['last_stamp_ns']
    for e in truth['reports'][FAULTS]:
        if e['in_bag']:
            assert (e['stamp_ns'] - T0_NS) % STEP_NS == 0
            assert e['stamp_ns'] in bag_tf['odom']


@pytest.mark.parametrize('filename', (MAIN, FAULTS))
def test_bag_odometry_at_report_stamps_is_the_truth(truth, bag_tf, filename):
    for e in truth['reports'][filename]:
        if not e['in_bag']:
            assert e['stamp_ns'] > max(bag_tf['odom'])
            continue
        tq = bag_tf['odom'][e['stamp_ns']]
        assert tq == e['odom_base_tq']
        assert np.allclose(_matrix(tq), e['T_odom_base'], atol=1e-12, rtol=0)


def test_recording_team_map_odom_is_present(truth, bag_tf):
    maps = bag_tf['map']
    n = truth['bag']['samples']
    assert len(maps) == (n - 1) // 5 + 1          # 10 Hz over the whole bag
    assert maps[0][0] == T0_NS and maps[-1][0] == truth['bag']['last_stamp_ns']
    T = _matrix(maps[0][1])
    assert np.allclose(T, truth['T_map_odom_recording'], atol=1e-12)
    assert not np.allclose(T, np.eye(4), atol=1e-3)
    assert math.degrees(math.atan2(T[1, 0], T[0, 0])) == pytest.approx(30.0)


def test_tf_static_camera_is_latched(truth, bag_tf):
    assert len(bag_tf['static']) == 1
    (parent, child), stamp, tq = bag_tf['static'][0]
    assert (parent, child) == ('chinook/base', 'chinook/multisense/left_camera_optical_frame')
    assert stamp == T0_NS
    assert np.allclose(_matrix(tq), truth['camera']['T_base_camera'], atol=1e-12)
    header = bag_tf['connections']['/tf_static']
    assert header.get('latching') in (b'1', '1')
    # optical convention: z forward, x right, y down (in the base frame: x fwd, y left, z up)
    R = _matrix(tq)[:3, :3]
    assert np.allclose(R[:, 2], [1, 0, 0]) and np.allclose(R[:, 0], [0, -1, 0])
    assert np.allclose(R[:, 1], [0, 0, -1])


def test_path_lengths(truth, bag_tf):
    stamps = sorted(bag_tf['odom'])
    p = np.array([bag_tf['odom'][s][:3] for s in stamps])
    odom_len = float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
    assert odom_len == pytest.approx(truth['odom_path_length_m'], rel=1e-12)
    assert 180 < truth['true_path_length_m'] < 260
    assert truth['odom_path_length_m'] > truth['true_path_length_m']   # positive scale error


def test_odometry_frame_is_a_real_3d_offset(truth):
    T = np.asarray(truth['T_darpa_odom'])
    yaw = math.degrees(math.atan2(T[1, 0], T[0, 0]))
    assert 10 <= yaw <= 20
    assert np.linalg.norm(T[:2, 3] - [-8.0, 0.5]) < 1e-9
    tilt = math.degrees(math.acos(min(1.0, T[2, 2])))
    assert 0.2 < tilt < 5
    zs = [np.asarray(e['T_darpa_base'])[2, 3] for e in truth['reports'][MAIN]]
    assert max(zs) - min(zs) > 1.0                # the floor rises into the course


# --------------------------------------------------------------------------- the drift

def odom_only_errors(truth, filename=MAIN):
    """Odometry row: identity map -> odom, darpa <- map by Kabsch on the four fiducials,
    every in-bag artifact report placed with T_odom_base at its stamp and compared with
    the closest surveyed artifact of its label. Returns [(entry, error, gt_index)]."""
    gt = formats.read_ground_truth(os.path.join(GT, 'gt_sr_B.txt'))
    entries = truth['reports'][filename]
    fids = [e for e in entries if e['kind'] == 'fiducial']
    src = [_apply(e['T_odom_base'], e['point_report']) for e in fids]
    dst = [e['true_position_darpa'] for e in fids]
    T_darpa_map = _kabsch(src, dst)
    out = []
    for e in entries:
        if e['kind'] != 'artifact' or not e['in_bag'] or e['label'] not in formats.LABELS:
            continue
        p = _apply(T_darpa_map @ np.asarray(e['T_odom_base']), e['point_report'])
        same = [(float(np.linalg.norm(p - np.asarray(g.position))), i)
                for i, g in enumerate(gt) if g.label == e['label']]
        err, index = min(same)
        out.append((e, err, index))
    return out, T_darpa_map


def test_with_true_odometry_reports_land_exactly():
    """Sanity check of the test's own chain: with perfect odometry every error is ~0."""
    run = sim.SampleRun(model=sim.OdometryModel(0.0, 0.0, 0.0, 0.0, 0.0))
    for e, r in run.lines():
        p = sim.apply(run.T_darpa_odom @ run.odom[e['k']], r.point_report)
        assert np.linalg.norm(p - np.asarray(e['true_position'])) < 1e-5


def test_odometry_drifts_scores_then_misses(truth):
    errors, T_darpa_map = odom_only_errors(truth)
    assert len(errors) == 7
    labels = [e['label'] for e, _, _ in errors]
    assert labels == ['cell_phone', 'fire_extinguisher', 'fire_extinguisher', 'drill',
                      'cell_phone', 'fire_extinguisher', 'cell_phone']
    errs = [err for _, err, _ in errors]
    # the alignment recovers the odometry frame roughly (it absorbs the early drift)
    assert np.linalg.norm(T_darpa_map[:3, 3] - np.asarray(truth['T_darpa_odom'])[:3, 3]) < 2.0
    # the first artifacts land within 3 m, the error grows, the last report misses
    assert errs[0] < 3.0 and errs[1] < 3.0
    assert errs[-1] > THRESHOLD
    scored = [err <= THRESHOLD for err in errs]
    assert sum(scored) >= 4 and not all(scored)
    assert scored == [True, True, True, True, True, False, False]
    # no score hangs on a knife edge
    assert min(abs(err - THRESHOLD) for err in errs) > 0.3
    # each report is matched with the artifact it was coded from
    for e, _, index in errors:
        assert index == e['gt_index']
    # the same fire extinguisher, seen twice: scored the first time, missed the second
    assert errors[1][0]['gt_index'] == errors[5][0]['gt_index'] == 0


def test_faults_file_keeps_the_same_drift(truth):
    main, _ = odom_only_errors(truth, MAIN)
    faults, _ = odom_only_errors(truth, FAULTS)
    plain = [(e['stamp_ns'], err) for e, err, _ in faults if not e['fault']]
    assert plain == [(e['stamp_ns'], err) for e, err, _ in main]
