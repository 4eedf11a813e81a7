#!/usr/bin/env python3
"""rostest checker: SubT Challenge data scored live (subt_challenge.launch), against
expectations computed from the generator's truth, and against subt_score offline.

Every report's verdict is computed here (test/reference.py: the closest published
artifact of its type, 5 m, each artifact once) from the positions the generator wrote;
the reports whose verdict must differ from DARPA's are the truth's `disagreeing`; the
map's coverage and deviation come from the bag's /cloud messages read with rosbag and
compared with the survey by another k-d tree. The offline run is the same package on the
same bag: its numbers must be the live ones exactly.
"""

import json
import os
import sys
import time
import unittest

import numpy as np
import rosbag
import rospy
import rostest

PKG = 'subt_scoring'
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from reference import challenge_expected, map_expectations  # noqa: E402
from checking import ScoringDone, not_done  # noqa: E402
from check_map_scoring import cloud_xyz, read_cloud_xyz  # noqa: E402
from agreement import subt_score  # noqa: E402


class SubtChallengeCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_subt_challenge', anonymous=True)
        cls.done = ScoringDone().wait()   # while the run advances
        time.sleep(0.5)
        results = rospy.get_param('~results')
        cls.results = json.load(open(results)) if os.path.exists(results) else {}
        with open(rospy.get_param('~truth')) as f:
            cls.truth = json.load(f)
        cls.bag = rospy.get_param('~bag')
        cls.gt_csv = rospy.get_param('~ground_truth')
        cls.gt_cloud = rospy.get_param('~ground_truth_cloud')
        cls.expected = challenge_expected(cls.truth, cls.gt_csv)
        with rosbag.Bag(cls.bag) as bag:
            clouds = [cloud_xyz(m) for _, m, _ in bag.read_messages(topics=['/cloud'])]
        cls.map_expected = map_expectations(np.vstack(clouds), read_cloud_xyz(cls.gt_cloud))
        out = os.path.join(rospy.get_param('~out'), 'offline.json')
        cls.offline_run, _ = subt_score(   # (as a user runs it; no deadline, a stall)
            ['score', '--reports-bag', cls.bag, '--ground-truth', cls.gt_csv,
             '--ground-truth-cloud', cls.gt_cloud, '--cloud-bag', cls.bag,
             '--cloud-topic', '/cloud', '--json', out])
        cls.offline = json.load(open(out)) if os.path.exists(out) else {}

    def test_1_done(self):
        self.assertTrue(self.done, not_done())
        self.assertIn('darpa_verdicts', self.results)

    def test_2_every_report_as_the_reference(self):
        detail = self.results['reports_detail']
        self.assertEqual(len(detail), len(self.truth['reports']))
        for r, d, (gi, error, scored) in zip(self.truth['reports'], detail, self.expected):
            self.assertAlmostEqual(d['time'], r['stamp_ns'] / 1e9, places=6)
            self.assertEqual(d['scored'], scored, (r, d))
            if error is None:
                self.assertEqual(d['status'], 'unknown_label', d)
            else:
                self.assertAlmostEqual(d['error'], error, delta=1e-9)
                self.assertEqual(d['gt_index'], gi)
        self.assertEqual(self.results['score'], sum(s for _, _, s in self.expected))
        self.assertEqual(self.results['reports'], len(self.truth['reports']))
        self.assertEqual(self.results['mode'], 'unique')
        self.assertIsNone(self.results['length_m'])
        self.assertTrue(self.results['alignment']['given'])

    def test_3_darpa_verdicts_differ_where_they_must(self):
        block = self.results['darpa_verdicts']
        differ = [i for i, e in enumerate(block['detail']) if not e['agree']]
        self.assertEqual(differ, self.truth['disagreeing'])
        self.assertEqual(block['darpa_score'], self.truth['reports'][-1]['total_score'])
        for e, r in zip(block['detail'], self.truth['reports']):
            self.assertEqual(e['darpa']['points_scored'], r['points_scored'])
            self.assertEqual(e['reported_type'], r['reported_type'])

    def test_4_map_as_the_reference(self):
        block = self.results['map']
        coverage, deviation, points, gt_points = self.map_expected
        self.assertTrue(block['alignment_given'])
        self.assertEqual(block['messages_used'], self.truth['map']['messages'])
        self.assertEqual(block['points'], points)
        self.assertEqual(block['ground_truth_points'], gt_points)
        self.assertAlmostEqual(block['coverage'], coverage, delta=1e-6)
        self.assertAlmostEqual(block['deviation'], deviation, delta=1e-6)

    def test_5_offline_gives_the_same(self):
        self.assertEqual(self.offline_run.returncode, 0, self.offline_run.stderr)
        for key in ('score', 'reports', 'rmse', 'min_error', 'max_error', 'score_2d',
                    'relative_rmse', 'mode', 'duration_s'):
            self.assertEqual(self.offline[key], self.results[key], key)
        self.assertEqual(self.offline['reports_detail'], self.results['reports_detail'])
        self.assertEqual(self.offline['darpa_verdicts'], self.results['darpa_verdicts'])
        for key in ('coverage', 'deviation', 'points', 'ground_truth_points', 'curve'):
            self.assertEqual(self.offline['map'][key], self.results['map'][key], key)


if __name__ == '__main__':
    rostest.rosrun(PKG, 'check_subt_challenge', SubtChallengeCheck)
