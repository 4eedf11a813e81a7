#!/usr/bin/env python3
"""rostest checker of the fault runs (test/rostest/faults_*.test, inputs by test/make_fault_bags.py).

`~scenario` picks the checks; the expectations come from the fault truth file
(artifacts/faults/faults.truth.json: the generator's truth with each variant's lines,
the TF-gap report not placed (wider than max_tf_gap), the renamed frame
with no pose) through check_sample_run's own Kabsch and nearest-artifact search:

- `tf`: TF gap + late TF bag, renamed report frame + duplicate fiducial sighting;
- `outlier`: tag 7 moved 10 m, reject_outliers 1.0: expected as if tag 7 were absent;
- `collinear`: the surveyed gate tags on one line with tag 7: every report unaligned;
- `loop`: the bag played with `rosbag play -l`: the first pass scored as a normal run,
  the scoring node ends on the jump back with a message, the aligner starts over.
"""

import json
import os
import sys
import time
import unittest

import numpy as np
import rosgraph
import rospy
import rostest
from rosgraph_msgs.msg import Log

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from check_sample_run import SampleRunCheck, kabsch, read_points  # noqa: E402
from checking import ScoringDone, not_done, wait_for_scoring_done  # noqa: E402

PKG = 'subt_scoring'


def latest_sightings(lines):
    """label -> the line of its latest sighting (stamp, then file order)."""
    out = {}
    for e in sorted(lines, key=lambda e: (e['stamp_ns'], e['line'])):
        if e['label'].startswith('fiducial_') and e['T_odom_base'] is not None:
            out[e['label']] = e
    return out


def map_point(e):
    T = np.array(e['T_odom_base'])
    return T[:3, :3].dot(e['point_report']) + T[:3, 3]


class FaultRunCheck(SampleRunCheck):
    """Every check of a sample run, the alignment block on the latest sighting of each tag."""

    def test_alignment_block(self):
        a = self.results()['alignment']
        latest = latest_sightings(self.lines)
        labels = sorted(latest)
        self.assertEqual(sorted(a['fiducials']), labels)
        R, t = kabsch([map_point(latest[l]) for l in labels], [self.surveyed[l] for l in labels])
        T = np.array(a['T_darpa_map'])
        self.assertTrue(np.allclose(T[:3, :3], R, atol=1e-6), T)
        self.assertTrue(np.allclose(T[:3, 3], t, atol=1e-5), T)


class TfFaultsCheck(FaultRunCheck):
    def test_gap_report_is_not_interpolated_across_the_gap(self):
        faults = self.truth['faults']
        d = next(d for d in self.results()['reports_detail']
                 if round(d['time'] * 1e9) == faults['gap_report_ns'])
        self.assertEqual(d['status'], 'no_transform')
        self.assertIsNone(d['position'])
        before, after = self.truth['bag']['gap']
        self.assertIn('TF gap: chinook/base in chinook/odom', d['reason'])
        self.assertIn('%.2f s apart' % ((after - before) / 1e9), d['reason'])

    def test_renamed_frame_is_no_transform_with_its_reason(self):
        faults = self.truth['faults']
        d = next(d for d in self.results()['reports_detail']
                 if round(d['time'] * 1e9) == faults['renamed_ns'])
        self.assertEqual(d['status'], 'no_transform')
        self.assertIn(faults['renamed_frame'], d['reason'])

    def test_the_latest_sighting_of_the_duplicate_is_used(self):
        label, stamp = self.truth['faults']['duplicate']
        a = self.results()['alignment']
        latest = latest_sightings(self.lines)
        self.assertEqual(latest[label]['stamp_ns'], stamp)
        first = [e for e in self.lines if e['label'] == label and e['stamp_ns'] != stamp][0]
        labels = sorted(latest)
        points = {l: map_point(latest[l]) for l in labels}
        R1, t1 = kabsch([points[l] for l in labels], [self.surveyed[l] for l in labels])
        points[label] = map_point(first)
        R0, t0 = kabsch([points[l] for l in labels], [self.surveyed[l] for l in labels])
        T = np.array(a['T_darpa_map'])
        self.assertLess(np.abs(T[:3, 3] - t1).max(), 1e-5)
        self.assertGreater(np.abs(T[:3, 3] - t0).max(), 1e-3, 'the fits do not tell them apart')


class OutlierCheck(FaultRunCheck):
    """Expected as if the outlier were absent (the truth lines of this variant hold it,
    so the expectations drop it); the package's fit without rejection, offline, must
    single it out by its leave-one-out residual."""

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.outlier = cls.truth['faults']['outlier']
        cls.lines = [e for e in cls.lines if e['label'] != cls.outlier]
        from check_sample_run import expected_reports
        cls.expected = expected_reports(cls.lines, cls.gt, cls.surveyed, cls.map_is_odom)

    def test_outlier_is_rejected(self):
        a = self.results()['alignment']
        self.assertEqual(list(a['rejected']), [self.outlier])
        self.assertGreater(a['rejected'][self.outlier], 9.0)

    def test_without_rejection_its_leave_one_out_stands_out(self):
        from subt_scoring.offline import offline
        from subt_scoring.core.config import ScoringConfig
        cfg = ScoringConfig(ground_truth=rospy.get_param('~ground_truth'),
                            fiducials=rospy.get_param('~fiducials'),
                            artifacts=rospy.get_param('~artifacts'), results='/dev/null')
        run = offline.score(cfg, offline.TfOptions(bags=[rospy.get_param('~bag')], odom_only=True))
        loo = run.results['alignment']['leave_one_out']
        self.assertEqual(run.results['alignment']['rejected'], {})
        others = [v for k, v in loo.items() if k != self.outlier]
        self.assertGreater(loo[self.outlier], 9.0, loo)
        self.assertGreater(loo[self.outlier], 2.0 * max(others), loo)


class CollinearCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_sample_run', anonymous=True)
        cls.done = wait_for_scoring_done()
        with open(rospy.get_param('~results')) as f:
            cls.res = json.load(f)

    def test_every_report_unaligned_with_the_collinearity_reason(self):
        self.assertTrue(self.done, not_done())
        detail = self.res['reports_detail']
        self.assertEqual(len(detail), 7)
        for d in detail:
            self.assertEqual(d['status'], 'unaligned', d)
            self.assertIn('collinear', d['reason'])
        self.assertEqual(self.res['score'], 0)
        self.assertIsNone(self.res['alignment']['T_darpa_map'])

    def test_nodes_stay_up(self):
        master = rosgraph.Master('/check_faults')
        for node in ('/frame_aligner', '/scoring_node', '/tf_filter'):
            master.lookupNode(node)


class LoopCheck(SampleRunCheck):
    """The first pass is the normal run (every SampleRunCheck test); then the jump."""

    @classmethod
    def setUpClass(cls):
        cls.logs = []
        cls.history_sizes = []
        # subscribe before the run ends; init_node happens in the parent's setUpClass
        rospy.init_node('check_sample_run', anonymous=True)
        rospy.Subscriber('/rosout', Log, lambda m: cls.logs.append((m.name, m.msg)))
        from subt_scoring.msg import AlignmentHistory
        rospy.Subscriber('/frame_aligner/alignment_history', AlignmentHistory,
                         lambda m: cls.history_sizes.append(len(m.steps)))
        super().setUpClass()
        # the aligner's second pass: its history starts over, while the bag plays on (the
        # node's ~status keeps its clock)
        ScoringDone().wait_for(cls.restarted,
                               progress=lambda: {'histories': len(cls.history_sizes)})

    @classmethod
    def restarted(cls):
        full = [i for i, n in enumerate(cls.history_sizes) if n >= 4]
        return bool(full) and any(n < 4 for n in cls.history_sizes[full[0]:])

    def test_scoring_node_says_why_it_ended(self):
        self.results()
        said = [m for n, m in self.logs if n == '/scoring_node' and 'jumped back' in m]
        self.assertTrue(said, 'no jump-back message from /scoring_node')

    def test_aligner_starts_over(self):
        self.assertTrue(self.restarted(), self.history_sizes[-20:])


SCENARIOS = {'tf': TfFaultsCheck, 'outlier': OutlierCheck, 'collinear': CollinearCheck,
             'loop': LoopCheck}

if __name__ == '__main__':
    rospy.init_node('check_sample_run', anonymous=True)
    scenario = rospy.get_param('~scenario')
    rostest.rosrun(PKG, 'faults_' + scenario, SCENARIOS[scenario], sys.argv)
