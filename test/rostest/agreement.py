"""What the rostest checkers that compare two scorings of one run share: running
`subt_score score` as a user does (a subprocess) and asserting that two results files
agree (same reports and statuses, darpa positions within a tolerance, Table I figures).

Online vs offline from the run's bag (`online_offline_agree`), online vs a rescoring of
the run's recording (`record:=`, the replay, KISS-ICP and GenZ-ICP rostests), a sweep's
cells vs score.launch run alone (`sweep`).
"""

import json
import math
import os
import sys
import time

import rospkg

# test/progress.py: waiting on progress, not on a deadline
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
import progress  # noqa: E402

COUNTS = ('score', 'reports', 'score_2d')
FIGURES = ('rmse', 'min_error', 'max_error', 'rmse_2d', 'min_error_2d', 'max_error_2d')


def subt_score(args, watch=None, stall_s=progress.STALL_S):
    """(CompletedProcess, wall seconds) of `subt_score ARGS...`, as a user runs it: for as
    long as it makes progress (CPU time, output, files growing under `watch`, e.g. a
    sweep's --out), as test/progress.py's run waits (AssertionError after `stall_s` wall
    seconds with none)."""
    script = os.path.join(rospkg.RosPack().get_path('subt_scoring'), 'scripts', 'subt_score')
    started = time.time()
    run = progress.run([sys.executable, script] + list(args), stall_s=stall_s,
                       watch=watch or (), capture_output=True, text=True)
    return run, time.time() - started


def load(path):
    with open(path) as f:
        return json.load(f)


def assert_reports_agree(test, a, b, position_tolerance, names=('online', 'offline')):
    """Every report of results `a` and `b`: same label, stamp, status, match; positions
    within `position_tolerance` metres."""
    x_all, y_all = a['reports_detail'], b['reports_detail']
    test.assertEqual(len(x_all), len(y_all))
    test.assertTrue(x_all)
    for x, y in zip(x_all, y_all):
        what = '%s at %.6f' % (x['label'], x['time'])
        test.assertEqual((x['label'], x['time']), (y['label'], y['time']))
        test.assertEqual(x['status'], y['status'], '%s: %s %s, %s %s' % (
            what, names[0], x['reason'], names[1], y['reason']))
        test.assertEqual(x['scored'], y['scored'], what)
        test.assertEqual(x['gt_index'], y['gt_index'], what)
        if x['position'] is None:
            test.assertIsNone(y['position'], what)
            continue
        d = math.sqrt(sum((u - v) ** 2 for u, v in zip(x['position'], y['position'])))
        test.assertLess(d, position_tolerance, '%s: %.3g m apart' % (what, d))


def assert_table_agrees(test, a, b, tolerance=1e-9):
    """Table I's counts equal and its figures within `tolerance` metres."""
    for key in COUNTS:
        test.assertEqual(a[key], b[key], key)
    for key in FIGURES:
        if a[key] is None:
            test.assertIsNone(b[key], key)
        else:
            test.assertAlmostEqual(a[key], b[key], delta=tolerance, msg=key)
    for key in ('run', 'mode', 'threshold'):
        test.assertEqual(a[key], b[key], key)


def assert_results_agree(test, a, b, position_tolerance=1e-6, tolerance=1e-9,
                         names=('online', 'offline')):
    assert_reports_agree(test, a, b, position_tolerance, names)
    assert_table_agrees(test, a, b, tolerance)


class RecordingChecks:
    """Tests of a run recorded with `score.launch record:=` (mixed into a checker whose
    `results()` returns the online results): the recording rescored offline, with the
    run's bag and alone, reproduces the online results; other options rescore in
    seconds; the recording holds the aligner's history and no sensor data.

    The checker's setUpClass calls `cls.rescore_recording()` once scoring_node is done
    (it closes the recording before it says so). Parameters: ~record (the recording),
    ~bag, ~ground_truth, ~fiducials, ~artifacts, ~slam_path (the SLAM's Path topic in
    the recording, optional).
    """

    #: topics a recording may hold (besides the SLAM's Path): no sensor data
    RECORDED = {'/tf', '/tf_static', '/frame_aligner/alignment_history',
                '/scoring_node/markers', '/scoring_node/path'}

    @classmethod
    def rescore_recording(cls, out_dir):
        import rospy
        p = lambda name: rospy.get_param('~' + name)
        cls.record = p('record')
        cls.slam_path = rospy.get_param('~slam_path', '')
        inputs = ['--ground-truth', p('ground_truth'), '--fiducials', p('fiducials'),
                  '--artifacts', p('artifacts')]
        cls.rescored = {}
        for name, tf in (('with_bag', ['--bag', p('bag'), '--slam-bag', cls.record]),
                         ('alone', ['--slam-bag', cls.record]),
                         ('threshold', ['--slam-bag', cls.record, '--threshold', '2.5'])):
            out = os.path.join(out_dir, 'rescored_%s.json' % name)
            extra = ['--posterior-topic', cls.slam_path] if cls.slam_path else []
            run, seconds = subt_score(['score'] + tf + inputs + extra + ['--json', out])
            cls.rescored[name] = (run, seconds, out)

    def rescored_results(self, name):
        run, seconds, out = self.rescored[name]
        self.assertEqual(run.returncode, 0, run.stderr)
        return load(out), seconds

    def test_recording_with_the_bag_rescores_exactly(self):
        online = self.results()
        offline, _ = self.rescored_results('with_bag')
        assert_results_agree(self, online, offline, 1e-6, 1e-9, ('online', 'rescored'))
        self.assertAlmostEqual(online['length_m'], offline['length_m'],
                               delta=0.01 * offline['length_m'])

    def test_recording_alone_rescores_exactly(self):
        online = self.results()
        offline, _ = self.rescored_results('alone')
        assert_results_agree(self, online, offline, 1e-6, 1e-9, ('online', 'rescored'))

    def test_another_threshold_in_seconds(self):
        # the statuses at 2.5 m follow from the errors the online run measured
        online = self.results()
        offline, seconds = self.rescored_results('threshold')
        self.assertLess(seconds, 15.0)
        for x, y in zip(online['reports_detail'], offline['reports_detail']):
            if x['error'] is not None:
                self.assertEqual(y['scored'], x['error'] <= 2.5, '%s at %.6f' % (x['label'], x['time']))
        self.assertEqual(offline['score'], sum(1 for x in online['reports_detail']
                                               if x['error'] is not None and x['error'] <= 2.5))

    def test_recording_holds_the_aligner_history_and_no_sensor_data(self):
        import rosbag
        online = self.results()
        bag = rosbag.Bag(self.record)
        try:
            topics = set(bag.get_type_and_topic_info().topics)
            history = [m for _, m, _ in bag.read_messages(['/frame_aligner/alignment_history'])]
        finally:
            bag.close()
        self.assertEqual(topics - self.RECORDED - {self.slam_path}, set())
        self.assertIn('/tf', topics)
        if self.slam_path:
            self.assertIn(self.slam_path, topics)
        self.assertTrue(history)
        last = [s for s in history[-1].steps if s.valid][-1].transform
        T = online['alignment']['T_darpa_map']
        self.assertAlmostEqual(last.translation.x, T[0][3], delta=1e-9)
        self.assertAlmostEqual(last.translation.y, T[1][3], delta=1e-9)
        self.assertAlmostEqual(last.translation.z, T[2][3], delta=1e-9)
        if self.slam_path:  # the SLAM's final trajectory gives the final timeline
            offline, _ = self.rescored_results('with_bag')
            self.assertIn('final', offline)
