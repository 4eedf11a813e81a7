"""The two-robot run sr_team (make_team_run) and its offline team scoring.

The committed text files must be what the generator makes; the run must be what it
claims (two robots with their own frames and independently drifting odometry, both
seeing the four fiducials near the start, one artifact reported by both); and
`subt_score score --robot NAME:ARTIFACTS ...` must give per-robot and team rows equal
to the ones computed here from the generator's truth with the tests' own Kabsch
(test/reference.py), never from the package's output.
"""

import progress  # (test/progress.py: no deadline, a stall)
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from reference import expected_reports, odom_point, read_points, stats, team_expected

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ARTIFACTS = os.path.join(REPO, 'artifacts')
GT = os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt')
FIDUCIALS = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')
SCRIPT = os.path.join(REPO, 'scripts', 'make_team_run')
CLI = os.path.join(REPO, 'scripts', 'subt_score')
ROBOTS = ('chinook', 'husky')
FILES = ('sr_team.chinook.artifacts', 'sr_team.husky.artifacts', 'sr_team.truth.json')


@pytest.fixture(scope='module')
def generated(tmp_path_factory):
    out = tmp_path_factory.mktemp('team_run')
    progress.run([sys.executable, SCRIPT, '--out-dir', str(out)], check=True,
                   capture_output=True)
    return str(out)


@pytest.fixture(scope='module')
def truth(generated):
    return json.load(open(os.path.join(generated, 'sr_team.truth.json')))


def _close(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b))
    if isinstance(a, float):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)
    return a == b


@pytest.mark.parametrize('name', FILES)
def test_generation_reproduces_committed_files(generated, name):
    new = open(os.path.join(generated, name), 'rb').read()
    old = open(os.path.join(ARTIFACTS, name), 'rb').read()
    if name.endswith('.json') and new != old:
        # the same numbers up to the last bits (numpy's SIMD paths differ between CPUs)
        assert _close(json.loads(new), json.loads(old)), name
    else:
        assert new == old, name


def lines(truth, robot):
    return truth['reports']['sr_team.%s.artifacts' % robot]


def test_each_robot_has_its_own_frames_in_the_bag(generated, truth):
    import rosbag
    children, statics = {}, set()
    with rosbag.Bag(os.path.join(generated, 'sr_team.bag')) as bag:
        for topic, msg, _ in bag.read_messages(topics=['/tf', '/tf_static']):
            for t in msg.transforms:
                if topic == '/tf':
                    children.setdefault((t.header.frame_id, t.child_frame_id), 0)
                    children[(t.header.frame_id, t.child_frame_id)] += 1
                else:
                    statics.add((t.header.frame_id, t.child_frame_id))
    n = truth['bag']['samples']
    for robot in ROBOTS:
        assert children[(robot + '/odom', robot + '/base')] == n
        assert children[(robot + '/map', robot + '/odom')] == (n + 4) // 5
        assert (robot + '/base', robot + '/multisense/left_camera_optical_frame') in statics
    assert len(children) == 4
    for robot in ROBOTS:
        for e in lines(truth, robot):
            assert e['point_report'] and e['in_bag']
    rows = [l.split() for l in open(os.path.join(generated, 'sr_team.husky.artifacts'))
            if not l.startswith('#')]
    assert {r[8] for r in rows} == {'husky/base'}


def test_both_robots_see_the_four_fiducials_near_the_start(truth):
    surveyed = dict(read_points(FIDUCIALS))
    for robot in ROBOTS:
        fid = [e for e in lines(truth, robot) if e['kind'] == 'fiducial']
        arts = [e for e in lines(truth, robot) if e['kind'] == 'artifact']
        assert sorted(e['label'] for e in fid) == ['fiducial_4', 'fiducial_5', 'fiducial_6',
                                                  'fiducial_7']
        assert max(e['stamp_ns'] for e in fid) < min(e['stamp_ns'] for e in arts)
        for e in fid:
            T = np.array(e['T_darpa_base'])
            seen_from = np.linalg.norm(T[:3, 3] - surveyed[e['label']])
            assert 2.0 < seen_from < 7.0, (robot, e['label'], seen_from)
            assert T[0, 3] < 30.0  # within the first 30 m of the course


def test_one_artifact_is_reported_by_both_robots(truth):
    found = {robot: {e['gt_index'] for e in lines(truth, robot) if e['kind'] == 'artifact'}
             for robot in ROBOTS}
    assert found['chinook'] & found['husky'] == {0}
    assert truth['shared_artifacts'] == {'0': ['chinook', 'husky']}


def test_odometry_drifts_independently(truth):
    """Each robot's odometry error (true base in its odom frame vs the bag's) grows on
    its own: different at the same stamps, both non-zero."""
    err = {}
    for robot in ROBOTS:
        T_darpa_odom = np.array(truth['robot'][robot]['T_darpa_odom'])
        last = lines(truth, robot)[-1]
        true_in_odom = np.linalg.inv(T_darpa_odom) @ np.array(last['T_darpa_base'])
        err[robot] = np.linalg.norm(true_in_odom[:3, 3] - np.array(last['T_odom_base'])[:3, 3])
    assert err['chinook'] > 0.1 and err['husky'] > 2.0 * err['chinook'], err
    assert truth['robot']['chinook']['odometry_seed'] != truth['robot']['husky']['odometry_seed']
    assert not np.allclose(truth['robot']['chinook']['T_darpa_odom'],
                           truth['robot']['husky']['T_darpa_odom'])


# ---------------------------------------------------------------- offline scoring

def team_expectations(truth, report_limit=0):
    """Per robot the reference's expected reports (map = odom), and the team's verdicts."""
    gt = read_points(GT)
    surveyed = dict(read_points(FIDUCIALS))
    per_robot = {r: expected_reports(lines(truth, r), gt, surveyed, odom_point) for r in ROBOTS}
    return per_robot, team_expected([(r, per_robot[r]) for r in ROBOTS], gt, report_limit)


@pytest.fixture(scope='module')
def offline(generated, tmp_path_factory):
    out = str(tmp_path_factory.mktemp('team_offline') / 'sr_team.json')
    cmd = [sys.executable, CLI, 'score', '--bag', os.path.join(generated, 'sr_team.bag'),
           '--odom-only', '--ground-truth', GT, '--fiducials', FIDUCIALS, '--json', out,
           '--algorithm', 'Odometry']
    for robot in ROBOTS:
        cmd += ['--robot', '%s:%s' % (robot, os.path.join(generated,
                                                          'sr_team.%s.artifacts' % robot))]
    r = progress.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return json.load(open(out)), r.stdout, out


def test_offline_robot_rows_match_the_reference(truth, offline):
    res, _, _ = offline
    per_robot, _ = team_expectations(truth)
    assert list(res['robots']) == list(ROBOTS)
    for robot in ROBOTS:
        block, expected = res['robots'][robot], per_robot[robot]
        assert block['robot'] == robot and block['mode'] == 'paper'
        assert len(block['reports_detail']) == len(expected)
        for d, (stamp, label, status, p, err, err2) in zip(block['reports_detail'], expected):
            assert (d['label'], d['status'], d['robot']) == (label, status, robot)
            assert np.linalg.norm(np.array(d['position']) - p) < 1e-6
            assert d['error'] == pytest.approx(err, abs=1e-6)
        assert block['score'] == sum(1 for e in expected if e[2] == 'scored')
        assert block['rmse'] == pytest.approx(stats([e[4] for e in expected])[0], abs=1e-6)
        assert block['length_m'] == pytest.approx(truth['robot'][robot]['odom_path_length_m'],
                                                  rel=0.02)


def test_offline_team_row_counts_the_shared_artifact_once(truth, offline):
    res, stdout, _ = offline
    _, team = team_expectations(truth)
    detail = res['reports_detail']
    assert [(d['robot'], d['label'], d['scored']) for d in detail] == \
        [(robot, label, scored) for robot, _, label, scored, _, _ in team]
    assert res['score'] == sum(1 for e in team if e[3]) == 3
    assert res['reports'] == 5 and res['duplicates'] == 1 and res['mode'] == 'unique'
    dup = [d for d in detail if d['robot'] == 'husky' and d['label'] == 'fire_extinguisher']
    assert dup[0]['status'] == 'missed' and 'already found' in dup[0]['reason']
    assert res['rmse'] == pytest.approx(stats([e[5] for e in team])[0], abs=1e-6)
    assert res['length_m'] == pytest.approx(sum(res['robots'][r]['length_m'] for r in ROBOTS))
    assert res['team']['contributed'] == {'chinook': 3, 'husky': 0}
    # Table I: two rows per robot and two for the team
    table = [l for l in stdout.splitlines() if l.startswith('| sr_team')]
    assert [l.split('|')[2].strip() for l in table] == ['chinook'] * 2 + ['husky'] * 2 + ['team'] * 2


def test_offline_team_budget(generated, truth, tmp_path):
    out = str(tmp_path / 'budget.json')
    cmd = [sys.executable, CLI, 'score', '--bag', os.path.join(generated, 'sr_team.bag'),
           '--odom-only', '--ground-truth', GT, '--fiducials', FIDUCIALS, '--json', out,
           '--report-limit', '2', '--team-mode', 'unique']
    for robot in ROBOTS:
        cmd += ['--robot', '%s:%s' % (robot, os.path.join(generated,
                                                          'sr_team.%s.artifacts' % robot))]
    progress.run(cmd, check=True, capture_output=True)
    res = json.load(open(out))
    _, team = team_expectations(truth, report_limit=2)
    assert [d['scored'] for d in res['reports_detail']] == [e[3] for e in team]
    assert res['score'] == 1 and res['report_limit'] == 2
    # the robots' own rows have no budget
    assert res['robots']['chinook']['score'] == 3


def test_team_table_from_the_results_file(offline):
    _, _, path = offline
    out = subprocess.run([sys.executable, CLI, 'table', path + '=Odometry', '--format', 'csv'],
                         check=True, capture_output=True, text=True).stdout.splitlines()
    assert out[0] == 'Run,Robot,Length,Algorithm,Score,RMSE,Min err,Max err'
    assert [l.split(',')[1] for l in out[1:]] == ['chinook'] * 2 + ['husky'] * 2 + ['team'] * 2


def test_team_options_that_contradict(generated, tmp_path):
    base = [sys.executable, CLI, 'score', '--bag', os.path.join(generated, 'sr_team.bag'),
            '--odom-only', '--ground-truth', GT, '--fiducials', FIDUCIALS]
    a = os.path.join(generated, 'sr_team.chinook.artifacts')
    for extra, says in ((['--robot', 'chinook:' + a, '--robot', 'husky:/nope.artifacts'],
                         '/nope.artifacts: no such file (the coded artifacts of robot husky)'),
                        (['--robot', 'chinook:' + a, '--robot', 'husky:' + a, '--artifacts', a],
                         '--robot NAME:ARTIFACTS'),
                        (['--robot', 'chinook:' + a, '--robot', 'husky:' + a,
                          '--map-frame', 'odom'], "each robot's NAME/map")):
        r = subprocess.run(base + extra, capture_output=True, text=True)
        assert r.returncode == 1 and says in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1


def test_one_robot_given_as_name_and_file_is_a_single_robots_run(generated, offline, tmp_path):
    """--robot chinook:FILE alone scores chinook as a single robot (map frame `map`, the
    single-robot JSON), with the same reports as chinook's row of the team."""
    team, _, _ = offline
    out = str(tmp_path / 'chinook.json')
    a = os.path.join(generated, 'sr_team.chinook.artifacts')
    progress.run([sys.executable, CLI, 'score', '--bag', os.path.join(generated, 'sr_team.bag'),
                    '--odom-only', '--ground-truth', GT, '--fiducials', FIDUCIALS, '--json', out,
                    '--robot', 'chinook:' + a], check=True, capture_output=True)
    single = json.load(open(out))
    assert 'robots' not in single and 'team' not in single
    assert 'robot' not in single['reports_detail'][0]
    block = team['robots']['chinook']
    for key in ('score', 'reports', 'rmse', 'max_error', 'length_m'):
        assert single[key] == pytest.approx(block[key], abs=1e-9), key
    for x, y in zip(single['reports_detail'], block['reports_detail']):
        assert np.linalg.norm(np.array(x['position']) - y['position']) < 1e-9
