"""Offline scoring of the sample run against the generator's truth, without a master.

The expectations are computed here from artifacts/sample_sr.truth.json (the odometry
pose the generator wrote into the bag at each coded line, and the line's point) with
this file's own Kabsch fit and nearest-artifact search; nothing of the package's
alignment or scoring code is used for them.
"""

import copy
import json
import math
import os

import numpy as np
import pytest

from reference import expected_reports, kabsch, odom_point, read_points as points
from subt_scoring.offline import offline
from subt_scoring.core.config import ScoringConfig
from subt_scoring.formats import CodedReport
from subt_scoring.offline.offline import AlignerOptions, TfOptions, aligner_steps

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ARTIFACTS = os.path.join(REPO, 'artifacts')
BAG = os.path.join(ARTIFACTS, 'sample_sr.bag')
MAIN = os.path.join(ARTIFACTS, 'sample_sr.bag.artifacts')
FAULTS = os.path.join(ARTIFACTS, 'sample_sr_faults.bag.artifacts')
GT = os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt')
FIDUCIALS = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')
THRESHOLD = 5.0
TOL = 1e-6  # m: the truth holds the bag's own odometry samples

pytestmark = pytest.mark.skipif(not os.path.exists(BAG), reason='the sample bag is made by make bags')


@pytest.fixture(scope='module')
def truth():
    with open(os.path.join(ARTIFACTS, 'sample_sr.truth.json')) as f:
        return json.load(f)


def expected(truth_lines, map_is_odom=True):
    """[(stamp_ns, label, status, position, error, error_2d)] in stamp order."""
    return expected_reports(truth_lines, points(GT), dict(points(FIDUCIALS)),
                            odom_point if map_is_odom else (lambda e: None), THRESHOLD)


def config(tmp_path, artifacts=MAIN, name='run', **kw):
    return ScoringConfig(ground_truth=GT, fiducials=FIDUCIALS, artifacts=artifacts,
                         results=str(tmp_path / (name + '.json')), **kw)


def rms(values):
    return math.sqrt(np.mean(np.square(values)))


@pytest.fixture(scope='module')
def odom_run(tmp_path_factory):
    out = tmp_path_factory.mktemp('odom')
    run = offline.score(config(out, algorithm='Odometry'), TfOptions(bags=[BAG], odom_only=True))
    offline.write_outputs(run, str(out / 'run.csv'))
    return run


def test_odometry_only_gives_the_truth_values(odom_run, truth):
    exp = expected(truth['reports']['sample_sr.bag.artifacts'])
    detail = odom_run.results['reports_detail']
    assert [d['label'] for d in detail] == [e[1] for e in exp]
    for d, (stamp, label, status, p, err, err2) in zip(detail, exp):
        assert d['time'] == pytest.approx(stamp / 1e9, abs=1e-6)
        assert d['status'] == status, d['reason']
        assert np.linalg.norm(np.array(d['position']) - p) < TOL
        assert d['error'] == pytest.approx(err, abs=TOL)
        assert d['error_2d'] == pytest.approx(err2, abs=TOL)
    res = odom_run.results
    errors = [e[4] for e in exp]
    errors_2d = [e[5] for e in exp]
    assert res['reports'] == len(exp)
    assert res['score'] == sum(e[2] == 'scored' for e in exp)
    assert res['score_2d'] == sum(e <= THRESHOLD for e in errors_2d)
    assert res['rmse'] == pytest.approx(rms(errors), abs=TOL)
    assert res['min_error'] == pytest.approx(min(errors), abs=TOL)
    assert res['max_error'] == pytest.approx(max(errors), abs=TOL)
    assert res['rmse_2d'] == pytest.approx(rms(errors_2d), abs=TOL)
    assert res['max_error_2d'] == pytest.approx(max(errors_2d), abs=TOL)
    assert res['run'] == 'sample_sr' and res['mode'] == 'paper' and res['threshold'] == 5.0


def test_final_alignment_is_the_kabsch_of_every_fiducial(odom_run, truth):
    lines = [e for e in truth['reports']['sample_sr.bag.artifacts']
             if e['label'].startswith('fiducial_')]
    surveyed = dict(points(FIDUCIALS))
    src = [np.array(e['T_odom_base'])[:3, :3] @ e['point_report'] + np.array(e['T_odom_base'])[:3, 3]
           for e in lines]
    R, t = kabsch(src, [surveyed[e['label']] for e in lines])
    a = odom_run.results['alignment']
    assert sorted(a['fiducials']) == sorted(e['label'] for e in lines)
    T = np.array(a['T_darpa_map'])
    assert np.allclose(T[:3, :3], R, atol=1e-9) and np.allclose(T[:3, 3], t, atol=1e-8)
    assert [s.step for s in odom_run.steps] == [1, 2, 3, 4]
    assert [s.alignment is not None for s in odom_run.steps] == [False, False, True, True]


def test_duration_and_length(odom_run, truth):
    assert odom_run.results['duration_s'] == pytest.approx(truth['bag']['duration_s'], abs=1e-9)
    assert odom_run.results['length_m'] == pytest.approx(truth['odom_path_length_m'],
                                                        rel=0.01)


def test_time_series_has_the_running_statistics(odom_run, truth, tmp_path):
    exp = [e for e in expected(truth['reports']['sample_sr.bag.artifacts']) if e[4] is not None]
    rows = [l.split() for l in open(odom_run.cfg.derived_rmse_file())
            if l.strip() and not l.startswith('#')]
    assert len(rows) == len(exp)
    for i, (row, e) in enumerate(zip(rows, exp)):
        assert float(row[1]) == pytest.approx(e[4], abs=1e-5)
        assert int(row[2]) == i + 1
        assert float(row[3]) == pytest.approx(rms([x[4] for x in exp[:i + 1]]), abs=1e-5)
        assert float(row[5]) == pytest.approx(max(x[4] for x in exp[:i + 1]), abs=1e-5)


def test_csv_has_one_row_per_report(odom_run, tmp_path):
    import csv
    path = os.path.join(os.path.dirname(odom_run.cfg.results), 'run.csv')
    with open(path) as f:
        rows = list(csv.DictReader(f))
    detail = odom_run.results['reports_detail']
    assert [r['label'] for r in rows] == [d['label'] for d in detail]
    for r, d in zip(rows, detail):
        assert r['status'] == d['status']
        assert float(r['time']) == pytest.approx(d['time'], abs=1e-6)
        assert float(r['x']) == d['position'][0] and float(r['error']) == d['error']


def test_faults_get_their_statuses(tmp_path, truth):
    run = offline.score(config(tmp_path, FAULTS), TfOptions(bags=[BAG], odom_only=True))
    exp = expected(truth['reports']['sample_sr_faults.bag.artifacts'])
    got = [(d['label'], d['status']) for d in run.results['reports_detail']]
    assert got == [(e[1], e[2]) for e in exp]
    statuses = [s for _, s in got]
    assert statuses[0] == 'unaligned'
    assert statuses.count('unknown_label') == 1 and statuses[-1] == 'no_transform'
    for d in run.results['reports_detail']:
        assert (d['reason'] is None) == (d['status'] == 'scored')
    assert 'holding 2 of the 3 fiducials' in run.results['reports_detail'][0]['reason']
    assert 'extrapolation' in run.results['reports_detail'][-1]['reason']


def test_without_odometry_only_nothing_is_placed(tmp_path):
    run = offline.score(config(tmp_path), TfOptions(bags=[BAG]))
    detail = run.results['reports_detail']
    assert detail and all(d['status'] == 'no_transform' for d in detail)
    assert all('map' in d['reason'] for d in detail)
    assert run.results['alignment']['T_darpa_map'] is None
    assert all(not s.observation_used and s.alignment is None for s in run.steps)
    assert run.results['score'] == 0 and run.results['rmse'] is None


def test_same_bag_twice_gives_byte_identical_results(tmp_path):
    outputs = []
    for name in ('a', 'b'):
        cfg = config(tmp_path, FAULTS, name=name, run='same')
        offline.write_outputs(offline.score(cfg, TfOptions(bags=[BAG], odom_only=True)),
                              str(tmp_path / (name + '.csv')))
        outputs.append([open(p, 'rb').read() for p in
                        (cfg.results, cfg.derived_rmse_file(), str(tmp_path / (name + '.csv')))])
    assert outputs[0] == outputs[1]


def test_trajectory_of_the_odometry_scores_like_the_bag(tmp_path, odom_run):
    """A TUM file of chinook/base in map (= odom) at every odometry sample."""
    import rosbag
    lines = []
    with rosbag.Bag(BAG) as bag:
        for _, msg, _ in bag.read_messages(topics=['/tf']):
            for t in msg.transforms:
                if (t.header.frame_id, t.child_frame_id) == ('chinook/odom', 'chinook/base'):
                    tr, q = t.transform.translation, t.transform.rotation
                    lines.append('%d.%09d %.12f %.12f %.12f %.12f %.12f %.12f %.12f' % (
                        t.header.stamp.secs, t.header.stamp.nsecs, tr.x, tr.y, tr.z,
                        q.x, q.y, q.z, q.w))
    path = tmp_path / 'odom.tum'
    path.write_text('# t x y z qx qy qz qw\n' + '\n'.join(lines) + '\n')
    run = offline.score(config(tmp_path), TfOptions(trajectory=str(path)))
    for a, b in zip(run.results['reports_detail'], odom_run.results['reports_detail']):
        assert a['status'] == b['status']
        assert np.linalg.norm(np.subtract(a['position'], b['position'])) < 1e-6
    assert run.results['duration_s'] == pytest.approx(odom_run.results['duration_s'], abs=0.03)
    assert run.results['length_m'] == pytest.approx(odom_run.results['length_m'], rel=1e-3)


def fiducial_kabsch_and_odometry(truth):
    """(R, t): the test's own Kabsch of every coded fiducial (odometry frame) onto the
    survey, and {stamp ns: chinook/base position in chinook/odom} as the bag holds it."""
    import rosbag
    fid = [e for e in truth['reports']['sample_sr.bag.artifacts'] if e['label'].startswith('fiducial_')]
    surveyed = dict(points(FIDUCIALS))
    src = [np.array(e['T_odom_base'])[:3, :3] @ e['point_report'] + np.array(e['T_odom_base'])[:3, 3]
           for e in fid]
    R, t = kabsch(src, [surveyed[e['label']] for e in fid])
    odom = {}
    with rosbag.Bag(BAG) as bag:
        for _, msg, _ in bag.read_messages(topics=['/tf']):
            for tf in msg.transforms:
                if tf.child_frame_id == 'chinook/base':
                    s = tf.header.stamp
                    odom[s.secs * 10 ** 9 + s.nsecs] = np.array(
                        [tf.transform.translation.x, tf.transform.translation.y,
                         tf.transform.translation.z])
    return R, t, odom


def test_export_tum_is_the_final_alignment_of_the_odometry(tmp_path, truth):
    out = tmp_path / 'darpa.tum'
    export = offline.export_tum(TfOptions(bags=[BAG], odom_only=True), FIDUCIALS, MAIN, str(out))
    lines = [l.split() for l in out.read_text().splitlines() if not l.startswith('#')]
    assert export.poses == len(lines) and export.skipped == 0
    R, t, odom = fiducial_kabsch_and_odometry(truth)
    assert lines[0][0] == '%d.%09d' % divmod(truth['bag']['first_stamp_ns'], 10 ** 9)
    for row in lines[::50]:
        p = np.array([float(v) for v in row[1:4]])
        secs, _, nsecs = row[0].partition('.')
        assert np.linalg.norm(p - (R @ odom[int(secs) * 10 ** 9 + int(nsecs)] + t)) < 1e-6, row
        assert np.linalg.norm([float(v) for v in row[4:8]]) == pytest.approx(1.0, abs=1e-8)


def test_results_carry_the_path_every_second_in_darpa(odom_run, truth):
    """path_darpa (what subt_score plot draws): the base every second of the bag, carried
    by the test's own Kabsch of every fiducial, as export-tum's poses."""
    R, t, odom = fiducial_kabsch_and_odometry(truth)
    path = odom_run.results['path_darpa']
    first, last = truth['bag']['first_stamp_ns'], truth['bag']['last_stamp_ns']
    assert len(path) == (last - first) // 10 ** 9 + 1
    for k, (stamp, x, y, z) in enumerate(path):
        ns = first + k * 10 ** 9
        assert stamp == pytest.approx(ns / 1e9, abs=1e-9)
        assert np.linalg.norm(np.array([x, y, z]) - (R @ odom[ns] + t)) < 1e-6, k


# ------------------------------------------------------------------ aligner steps


SURVEYED = {'fiducial_1': (1.0, 0.0, 0.0), 'fiducial_2': (0.0, 1.0, 0.0),
            'fiducial_3': (0.0, 0.0, 1.0), 'fiducial_4': (2.0, 2.0, 0.0)}


def line(label, t, frame='base', line_number=0, off=0.0):
    """A coded line whose point lands on the surveyed position (+ off in x) in map."""
    target = np.array(SURVEYED.get(label, (0.0, 0.0, 0.0))) + [off, 0.0, 0.0]
    point = tuple(target - [t - 1.0, 0.0, 0.0])
    return CodedReport(label, int(t * 1e9), 0, 0, 'cam', (0, 0, 0), frame, point,
                       line_number=line_number)


def shifted_lookup(until_s=100.0):
    """base sits at x = stamp seconds - 1 in map; no TF after `until_s`, none for 'cam'."""
    def lookup(frame, stamp_ns):
        if frame != 'base' or stamp_ns > until_s * 1e9:
            return None, 'no data for %s' % frame
        T = np.eye(4)
        T[0, 3] = stamp_ns / 1e9 - 1.0
        return T, ''
    return lookup


def test_steps_follow_the_aligner():
    reports = [line('fiducial_2', 2, line_number=1), line('fiducial_1', 1, line_number=2),
               line('fiducial_9', 3, line_number=3), line('fiducial_3', 4, 'cam', line_number=4),
               line('fiducial_3', 5, line_number=5), line('backpack', 4.5, line_number=6)]
    steps = aligner_steps(reports, SURVEYED, shifted_lookup(), fiducials_path='fid.txt')
    assert [s.observation for s in steps] == ['fiducial_1', 'fiducial_2', 'fiducial_9',
                                              'fiducial_3', 'fiducial_3']
    assert [s.stamp_ns for s in steps] == [1e9, 2e9, 3e9, 4e9, 5e9]
    assert [s.observation_used for s in steps] == [True, True, False, False, True]
    assert 'not in the fiducials file fid.txt' in steps[2].observation_reason
    assert 'no transform from cam to map' in steps[3].observation_reason
    assert steps[3].reason == ('holding 2 of the 3 fiducials needed (~min_fiducials): '
                               'fiducial_1, fiducial_2')
    assert steps[4].alignment is not None and steps[4].reason == ''
    assert steps[4].alignment.fiducials == ['fiducial_1', 'fiducial_2', 'fiducial_3']
    assert np.allclose(steps[4].alignment.T_darpa_map, np.eye(4), atol=1e-9)


def test_steps_keep_the_latest_sighting_of_each_fiducial():
    reports = [line('fiducial_1', 1), line('fiducial_2', 2), line('fiducial_3', 3),
               line('fiducial_4', 4), line('fiducial_1', 6, off=0.5)]
    steps = aligner_steps(reports, SURVEYED, shifted_lookup())
    assert len(steps) == 5 and all(s.alignment is not None for s in steps[2:])
    assert len(steps[-1].alignment.fiducials) == 4
    assert steps[-2].alignment.rms_residual == pytest.approx(0.0, abs=1e-9)
    assert steps[-1].alignment.rms_residual > 0.05  # the moved sighting replaced the first


def test_steps_stop_where_the_node_would_wait():
    reports = [line('fiducial_1', 1), line('fiducial_2', 2), line('fiducial_3', 8),
               line('fiducial_4', 20)]
    # the run ends at 10 s: fiducial_4 is never reached, and fiducial_3 without TF
    # within tf_timeout of the end keeps the aligner waiting
    steps = aligner_steps(reports, SURVEYED, shifted_lookup(until_s=5.0), horizon_ns=int(10e9),
                          tf_timeout_ns=int(5e9))
    assert [s.observation for s in steps] == ['fiducial_1', 'fiducial_2']
    steps = aligner_steps(reports, SURVEYED, shifted_lookup(until_s=5.0), horizon_ns=int(30e9),
                          tf_timeout_ns=int(5e9))
    assert [s.observation_used for s in steps] == [True, True, False, False]
    steps = aligner_steps(reports, SURVEYED, shifted_lookup(until_s=5.0))  # no horizon: all
    assert len(steps) == 4


def test_flat_and_yaw_only_exclude_each_other(tmp_path):
    with pytest.raises(offline.ConfigError, match='exclude each other'):
        offline.score(config(tmp_path), TfOptions(bags=[BAG], odom_only=True),
                      AlignerOptions(initialize_flat=True, yaw_only=True))


@pytest.mark.parametrize('tf, message', [
    (TfOptions(), 'no TF source'),
    (TfOptions(bags=[BAG], trajectory='x.tum'), 'replaces'),
    (TfOptions(bags=[BAG], slam_bags=[BAG], odom_only=True), 'contradicts --slam-bag'),
])
def test_contradictory_tf_options(tmp_path, tf, message):
    with pytest.raises(offline.ConfigError, match=message):
        offline.score(config(tmp_path), tf)


def test_progress_only_on_a_terminal():
    import io

    class Tty(io.StringIO):
        def isatty(self):
            return True
    assert offline.terminal_progress(io.StringIO()) is None
    stream = Tty()
    bar = offline.terminal_progress(stream)
    bar(50, 100, '/x/run.bag')
    bar(100, 100, '')
    text = stream.getvalue()
    assert text.startswith('\rreading TF run.bag [') and ' 50%' in text
    assert text.endswith('100%\n')


LOOP_BAG = os.path.join(ARTIFACTS, 'sr_B_loop.bag')


@pytest.mark.skipif(not os.path.exists(LOOP_BAG), reason='sr_B_loop.bag is built with the tests')
def test_final_timeline_with_the_posterior_path(tmp_path):
    """The final timeline rescored with the SLAM's final path (/sim_slam/path): fiducials and
    reports placed with the path (interpolated here with scipy's Slerp, independently of
    tf_source), aligned on all fiducials; the causal timeline stays odometry's."""
    from scipy.spatial.transform import Rotation, Slerp
    with open(os.path.join(ARTIFACTS, 'sr_B_loop.truth.json')) as f:
        truth = json.load(f)
    path = truth['posterior_path']
    stamps = np.array([p['stamp_ns'] for p in path['poses']], dtype=np.int64)
    tq = np.array([p['tq'] for p in path['poses']])
    slerp = Slerp((stamps - stamps[0]) / 1e9, Rotation.from_quat(tq[:, 3:7]))

    def pose(stamp_ns):
        s = (stamp_ns - stamps[0]) / 1e9
        return slerp([s]).as_matrix()[0], np.array([np.interp(s, (stamps - stamps[0]) / 1e9, tq[:, i])
                                                    for i in range(3)])
    lines = sorted(truth['reports']['sr_B_loop.bag.artifacts'], key=lambda e: e['stamp_ns'])
    placed = {}
    for e in lines:
        R, t = pose(e['stamp_ns'])
        placed[e['line']] = R @ np.array(e['point_report']) + t
    surveyed = dict(points(FIDUCIALS))
    fid = {e['label']: placed[e['line']] for e in lines if e['label'].startswith('fiducial_')}
    names = sorted(fid)
    R, t = kabsch([fid[n] for n in names], [surveyed[n] for n in names])
    gt = points(GT)
    want = []
    for e in lines:
        if not e['label'].startswith('fiducial_'):
            p = R @ placed[e['line']] + t
            want.append((e['label'], p, min(np.linalg.norm(q - p) for l, q in gt if l == e['label'])))

    cfg = ScoringConfig(ground_truth=GT, fiducials=FIDUCIALS,
                        artifacts=os.path.join(ARTIFACTS, 'sr_B_loop.bag.artifacts'),
                        results=str(tmp_path / 'loop.json'))
    run = offline.score(cfg, TfOptions(bags=[LOOP_BAG], odom_only=True,
                                       posterior_topic='/sim_slam/path'))
    final = run.results['final']
    assert [d['label'] for d in final['reports_detail']] == [w[0] for w in want]
    for d, (label, p, err) in zip(final['reports_detail'], want):
        assert np.linalg.norm(np.array(d['position']) - p) < 1e-6, label
        assert d['error'] == pytest.approx(err, abs=1e-6)
    assert final['score'] == sum(1 for w in want if w[2] <= THRESHOLD)
    assert run.results['score'] < final['score']  # odometry's causal row is worse
    assert sorted(final['alignment']['fiducials']) == names


def test_posterior_options_contradicting(tmp_path):
    from subt_scoring.errors import ConfigError
    with pytest.raises(ConfigError, match='choose one'):
        offline.score(config(tmp_path), TfOptions(bags=[BAG], odom_only=True, posterior='x.tum',
                                                   posterior_topic='/p'))


FAULT_DIR = os.path.join(ARTIFACTS, 'faults')


@pytest.mark.skipif(not os.path.exists(os.path.join(FAULT_DIR, 'sample_sr_tf.bag')),
                    reason='the fault bags are made by make bags')
def test_a_report_in_a_tf_gap_is_not_interpolated_unless_asked(tmp_path):
    """The fault bag's 6 s odometry hole around the drill report: no_transform by default
    (max_tf_gap 2 s), and with max_tf_gap 0 the pose tf2 interpolates, as the generator's
    truth computes it (linear position, slerp rotation between the samples either side)."""
    with open(os.path.join(FAULT_DIR, 'faults_tf.truth.json')) as f:
        truth = json.load(f)
    bag = os.path.join(FAULT_DIR, 'sample_sr_tf.bag')
    art = os.path.join(FAULT_DIR, 'sample_sr_tf.bag.artifacts')
    gap_ns = truth['faults']['gap_report_ns']
    before, after = truth['bag']['gap']
    tf = TfOptions(bags=[bag], odom_only=True)

    default = offline.score(config(tmp_path, art, 'default'), tf)
    d = next(d for d in default.results['reports_detail'] if round(d['time'] * 1e9) == gap_ns)
    assert d['status'] == 'no_transform' and d['position'] is None
    assert 'TF gap: chinook/base in chinook/odom' in d['reason']
    assert '%.2f s apart' % ((after - before) / 1e9) in d['reason']

    lines = truth['reports']['sample_sr_tf.bag.artifacts']
    interpolated = [dict(e, T_odom_base=e.get('T_odom_base_interpolated', e['T_odom_base']))
                    for e in lines]
    exp = next(e for e in expected(interpolated) if e[0] == gap_ns)
    off = offline.score(config(tmp_path, art, 'off', max_tf_gap=0.0), tf)
    d = next(d for d in off.results['reports_detail'] if round(d['time'] * 1e9) == gap_ns)
    assert d['status'] == exp[2], d['reason']
    assert np.linalg.norm(np.array(d['position']) - exp[3]) < 1e-4
    # every other report is decided the same either way
    rest = [(x['time'], x['status']) for x in default.results['reports_detail']
            if round(x['time'] * 1e9) != gap_ns]
    assert rest == [(x['time'], x['status']) for x in off.results['reports_detail']
                    if round(x['time'] * 1e9) != gap_ns]


def test_max_tf_gap_must_not_be_negative(tmp_path):
    with pytest.raises(offline.ConfigError, match='max_tf_gap: must be >= 0 s'):
        config(tmp_path, max_tf_gap=-1.0).validate()


def test_invalid_quaternions_score_as_if_absent(tmp_path, truth, odom_run):
    """Odometry samples whose quaternion tf2 refuses (at every report's stamp and every
    97th sample: never normalized, "0 0 0 0", NaN) and a static "0 0 0 0" are counted,
    and the run scores as the same bag without them does (both bags written here)."""
    import rosbag
    report_ns = [e['stamp_ns'] for e in truth['reports']['sample_sr.bag.artifacts']]
    bad_values = [lambda q: (2 * q.x, 2 * q.y, 2 * q.z, 2 * q.w), lambda q: (0.0, 0.0, 0.0, 0.0),
                  lambda q: (q.x, float('nan'), q.z, q.w)]
    corrupted, removed = str(tmp_path / 'corrupted.bag'), str(tmp_path / 'removed.bag')
    written = 0
    with rosbag.Bag(BAG) as bag, rosbag.Bag(corrupted, 'w') as bad, rosbag.Bag(removed, 'w') as gone:
        messages = list(bag.read_messages(topics=['/tf', '/tf_static']))
        for i, (topic, msg, t) in enumerate(messages):
            if topic == '/tf_static' and i == 0:
                static = copy.deepcopy(msg.transforms[0])
                static.child_frame_id = 'chinook/bogus'
                r = static.transform.rotation
                r.x = r.y = r.z = r.w = 0.0
                bad.write(topic, type(msg)([static]), t)
            kept = []
            for tr in msg.transforms:
                ns = tr.header.stamp.to_nsec()
                if (topic == '/tf' and tr.child_frame_id == 'chinook/base' and 0 < i < len(messages) - 1
                        and (any(abs(ns - r) < 1000 for r in report_ns) or i % 97 == 0)):
                    r = tr.transform.rotation
                    r.x, r.y, r.z, r.w = bad_values[written % len(bad_values)](r)
                    written += 1
                else:
                    kept.append(tr)
            bad.write(topic, msg, t)
            if kept:
                gone.write(topic, type(msg)(kept), t)
    assert written > len(report_ns)
    runs = [offline.score(config(tmp_path, name=name, algorithm='Odometry'),
                          TfOptions(bags=[path], odom_only=True))
            for name, path in (('corrupted', corrupted), ('removed', removed))]
    with_bad, without = (run.results for run in runs)
    assert with_bad['tf_invalid'] == {'chinook/odom -> chinook/base': written,
                                      'chinook/base -> chinook/bogus': 1}
    assert without['tf_invalid'] == {} and odom_run.results['tf_invalid'] == {}
    for a, b in zip(with_bad['reports_detail'], without['reports_detail']):
        assert (a['label'], a['status'], a['position'], a['error']) == \
            (b['label'], b['status'], b['position'], b['error'])
    for key in ('score', 'reports', 'rmse', 'score_2d', 'rmse_2d', 'length_m', 'alignment'):
        assert with_bad[key] == without[key], key
    # the samples mattered: without them the reports are placed elsewhere
    assert any(a['position'] != b['position'] for a, b in zip(
        without['reports_detail'], odom_run.results['reports_detail']) if a['position'])
