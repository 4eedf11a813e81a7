"""The course-realistic sample runs (make_sample_run --run sr_B_loop | ex_B_drifts).

Checks the committed artifacts/ text files are what the generator makes, that the routes
stay inside the approximate drifts of core.course, that every artifact is coded from 2-8 m
and the fiducial lines come first, that the odometry drift grows and the SLAM-like
estimate's error stays small: the rows are computed here with this file's own Kabsch on
the fiducials, independently of the package's alignment and scoring code. The bag is
read with rosbag (no ROS master).
"""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from reference import kabsch, read_points

from subt_scoring import formats
from subt_scoring.core import course
from subt_scoring.sim import runs

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ARTIFACTS = os.path.join(REPO, 'artifacts')
GT = os.path.join(REPO, 'ground_truth')
SCRIPT = os.path.join(REPO, 'scripts', 'make_sample_run')
NAMES = ('sr_B_loop', 'ex_B_drifts')
THRESHOLD = 5.0


@pytest.fixture(scope='module')
def generated(tmp_path_factory):
    """A folder with each run's text files as the generator writes them. The runs are
    the ones the other tests here compute (course_run); their bags are not written again:
    make bags wrote artifacts/sr_B_loop.bag, and test_sample_cli checks that
    `subt_score sample` (the same generator) writes it byte for byte."""
    out = tmp_path_factory.mktemp('sample_runs')
    for name in NAMES:
        for _, filename, text in course_run(name).text_files():
            (out / filename).write_text(text)
    return str(out)


@pytest.fixture(scope='module')
def truths(generated):
    return {n: json.load(open(os.path.join(generated, n + '.truth.json'))) for n in NAMES}


_RUNS = {}


def course_run(name):
    if name not in _RUNS:
        _RUNS[name] = runs.CourseRun(name)
    return _RUNS[name]


def rows(truth, slam):
    """[(stamp_ns, error)] of every artifact report: darpa <- map by Kabsch on the four
    fiducials (all coded before the first report), map = SLAM estimate o odometry (slam)
    or odometry alone."""
    course_name = truth['course']
    gt = read_points(os.path.join(GT, 'gt_%s_B.txt' % course_name))
    fid = dict(read_points(os.path.join(GT, 'fiducials_%s.txt' % course_name)))
    lines = truth['reports'][truth['name'] + '.bag.artifacts']

    def p_map(e):
        T = np.array(e['T_odom_base'])
        if slam:
            T = np.array(e['T_map_odom_slam']) @ T
        return T[:3, :3] @ e['point_report'] + T[:3, 3]
    f = [e for e in lines if e['kind'] == 'fiducial']
    R, t = kabsch([p_map(e) for e in f], [fid[e['label']] for e in f])
    out = []
    for e in lines:
        if e['kind'] != 'artifact':
            continue
        p = R @ p_map(e) + t
        out.append((e['stamp_ns'], min(np.linalg.norm(q - p) for l, q in gt if l == e['label'])))
    return out


@pytest.mark.parametrize('name', NAMES)
@pytest.mark.parametrize('suffix', ('.bag.artifacts', '.truth.json'))
def test_generation_reproduces_committed_files(generated, name, suffix):
    new = open(os.path.join(generated, name + suffix), 'rb').read()
    old = open(os.path.join(ARTIFACTS, name + suffix), 'rb').read()
    if suffix == '.truth.json' and new != old:
        # the same numbers up to the last bits (numpy's SIMD paths differ between CPUs)
        def close(a, b):
            if isinstance(a, dict):
                return a.keys() == b.keys() and all(close(a[k], b[k]) for k in a)
            if isinstance(a, list):
                return len(a) == len(b) and all(close(x, y) for x, y in zip(a, b))
            if isinstance(a, float):
                return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)
            return a == b
        assert close(json.loads(new), json.loads(old)), name + suffix
    else:
        assert new == old, name + suffix


def test_list_and_default_run(tmp_path):
    out = subprocess.run([sys.executable, SCRIPT, '--list'], check=True, capture_output=True,
                         text=True).stdout
    assert [l.split()[0] for l in out.splitlines()] == ['sample_sr', 'sr_B_loop', 'ex_B_drifts',
                                                      'ros_robot']
    r = subprocess.run([sys.executable, SCRIPT, '--run', 'nope', '--out-dir', str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode != 0


def test_embedded_ex_survey_matches_ground_truth_files():
    gt = read_points(os.path.join(GT, 'gt_ex_B.txt'))
    assert [l for l, _ in gt] == [l for l, _ in runs.GT_EX_B]
    for (_, p), (_, q) in zip(gt, runs.GT_EX_B):
        assert np.allclose(p, q, atol=1e-9)
    fid = dict(read_points(os.path.join(GT, 'fiducials_ex.txt')))
    assert sorted(fid) == ['fiducial_%d' % t for t in sorted(runs.FIDUCIALS_EX)]
    for tag, p in runs.FIDUCIALS_EX.items():
        assert np.allclose(fid['fiducial_%d' % tag], p, atol=1e-9)


@pytest.mark.parametrize('name', NAMES)
def test_duration_length_and_reports(truths, name):
    t = truths[name]
    assert 600.0 <= t['bag']['duration_s'] <= 900.0
    assert 500.0 <= t['true_path_length_m'] <= 900.0
    lines = t['reports'][name + '.bag.artifacts']
    assert sum(e['kind'] == 'artifact' for e in lines) >= 10


@pytest.mark.parametrize('name', NAMES)
def test_route_stays_inside_the_drifts(truths, name):
    t = truths[name]
    drifts = course.DRIFTS[t['course']]
    r = course_run(name)
    worst = max(course.nearest_drift((T[0, 3], T[1, 3]), drifts)[0] for T in r.poses)
    assert worst < course.DRIFT_WIDTH / 2.0
    # every waypoint is on a centre-line, and the passed artifacts lie in the drifts
    for w in t['course_geometry']['route_waypoints']:
        assert course.nearest_drift(w, drifts)[0] < 0.1
    for e in t['reports'][name + '.bag.artifacts']:
        if e['kind'] == 'artifact':
            assert course.nearest_drift(e['true_position_darpa'][:2], drifts)[0] < course.DRIFT_WIDTH


@pytest.mark.parametrize('name', NAMES)
def test_gate_and_distal_tag(truths, name):
    lines = truths[name]['reports'][name + '.bag.artifacts']
    fid = {e['fiducial_id']: e for e in lines if e['kind'] == 'fiducial'}
    assert len(fid) == 4
    distal = max(fid)           # tag 7 (sr) or 27 (ex), ~30 m inside
    assert 28.0 < fid[distal]['true_position_darpa'][0] < 31.0
    for tag, e in fid.items():
        assert 2.0 <= np.linalg.norm(e['point_image']) <= 6.0
        base_x = np.array(e['T_darpa_base'])[0, 3]
        assert base_x < (1.0 if tag != distal else 30.0)   # seen on the way in


@pytest.mark.parametrize('name', NAMES)
def test_fiducials_first_then_reports_in_time_order(generated, name):
    reports = formats.read_coded_artifacts(os.path.join(generated, name + '.bag.artifacts'))
    kinds = ['f' if r.label.startswith('fiducial_') else 'a' for r in reports]
    assert kinds == sorted(kinds, key=lambda k: k != 'f') and kinds[:4] == ['f'] * 4
    art = [r.stamp_ns for r in reports if not r.label.startswith('fiducial_')]
    assert art == sorted(art)
    assert max(r.stamp_ns for r in reports[:4]) < art[0]


@pytest.mark.parametrize('name', NAMES)
def test_artifacts_seen_from_2_to_8_m(truths, name):
    t = truths[name]
    cam = np.array(t['camera']['T_base_camera'])
    for e in t['reports'][name + '.bag.artifacts']:
        T = np.array(e['T_darpa_base']) @ cam
        r = np.linalg.norm(T[:3, 3] - e['true_position_darpa'])
        assert 2.0 <= r <= 8.0, (e['label'], r)
        assert np.isclose(np.linalg.norm(e['point_image']), r, atol=1e-5)
        # the point is the true position in the true base frame
        B = np.array(e['T_darpa_base'])
        assert np.allclose(B[:3, :3] @ e['point_report'] + B[:3, 3], e['true_position_darpa'],
                           atol=2e-6)


@pytest.mark.parametrize('name', NAMES)
def test_a_loop_revisits_places(truths, name):
    t = truths[name]
    assert len(t['slam_loop_closures']) >= 1
    arts = [e['gt_index'] for e in t['reports'][name + '.bag.artifacts'] if e['kind'] == 'artifact']
    assert len(arts) > len(set(arts))           # some artifact is seen again


@pytest.mark.parametrize('name', NAMES)
def test_odometry_drift_grows_and_misses_some(truths, name):
    err = [e for _, e in rows(truths[name], slam=False)]
    assert max(err[:3]) < 2.0                    # a few metres only after a few hundred
    assert max(err) > THRESHOLD                  # some reports missed
    assert np.mean(err[len(err) // 2:]) > np.mean(err[:len(err) // 3])
    assert 1.5 < math.sqrt(np.mean(np.square(err))) < 6.0


@pytest.mark.parametrize('name', NAMES)
def test_slam_error_stays_small(truths, name):
    slam = [e for _, e in rows(truths[name], slam=True)]
    odom = [e for _, e in rows(truths[name], slam=False)]
    assert max(slam) < 1.5
    assert sum(e <= THRESHOLD for e in slam) == len(slam)
    assert math.sqrt(np.mean(np.square(slam))) < 0.3 * math.sqrt(np.mean(np.square(odom)))


@pytest.mark.parametrize('name', NAMES)
def test_posterior_path_is_close_to_the_truth(truths, name):
    t = truths[name]
    r = course_run(name)
    T_odom_darpa = np.linalg.inv(np.array(t['T_darpa_odom']))
    poses = t['posterior_path']['poses']
    assert len(poses) >= t['bag']['duration_s'] - 1
    assert poses[-1]['stamp_ns'] == t['bag']['last_stamp_ns']
    for p in poses:
        k = (p['stamp_ns'] - t['bag']['first_stamp_ns']) // 20000000
        true_map = T_odom_darpa @ r.poses[k]
        assert np.linalg.norm(np.array(p['tq'][:3]) - true_map[:3, 3]) < 0.15


def _stamp_ns(s):
    return s.secs * 1000000000 + s.nsecs


@pytest.mark.parametrize('name', NAMES[:1])
def test_bag_carries_the_slam_estimate_at_report_stamps(generated, truths, name):
    import rosbag
    t = truths[name]
    slam, paths, topics = {}, [], {}
    bag_path = os.path.join(ARTIFACTS, name + '.bag')
    if not os.path.exists(bag_path):
        pytest.skip('%s is made by make bags' % bag_path)
    with rosbag.Bag(bag_path) as bag:
        topics = bag.get_type_and_topic_info().topics
        for _, msg, _ in bag.read_messages(topics=[runs.SLAM_TOPIC]):
            assert (msg.header.frame_id, msg.child_frame_id) == ('map', 'chinook/odom')
            tr, q = msg.transform.translation, msg.transform.rotation
            slam[_stamp_ns(msg.header.stamp)] = [tr.x, tr.y, tr.z, q.x, q.y, q.z, q.w]
        for _, msg, _ in bag.read_messages(topics=[runs.PATH_TOPIC]):
            paths.append(msg)
    assert topics[runs.SLAM_TOPIC].msg_type == 'geometry_msgs/TransformStamped'
    rate = topics[runs.SLAM_TOPIC].message_count / t['bag']['duration_s']
    assert 9.9 <= rate <= 20.1
    assert len(paths) == 1 and paths[0].header.frame_id == 'map'
    assert len(paths[0].poses) == len(t['posterior_path']['poses'])
    for e in t['reports'][name + '.bag.artifacts']:
        assert slam[e['stamp_ns']] == e['map_odom_slam_tq']
