#!/usr/bin/env python3
"""rostest checker: a course-realistic run played with slam:=replay against independent
expectations.

The expectations come from the generator's truth file only: per coded line the SLAM-like
estimate T_map_odom_slam and the odometry T_odom_base it wrote into the bag at that
stamp (every coded stamp is a sample of both topics, so no interpolation), and the
point it wrote into the coded-artifacts file. Map-frame points are
T_map_odom_slam T_odom_base p; darpa <- map is this file's own Kabsch on the fiducials
stamped at or before each report (the Kabsch helper is copied from check_sample_run.py);
each report is matched with the closest surveyed artifact of its label. The Odometry row
(map = odom) is computed the same way from the same truth, and the SLAM row must score
at least as well with a smaller RMSE. No scoring code of the package is imported.
"""

import json
import math
import os
import sys
import unittest

import numpy as np
import rosgraph
import rospy
import rostest

PKG = 'subt_scoring'

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
from reference import (THRESHOLD, expected_reports as _expected, kabsch, odom_point,  # noqa: E402
                       read_points, slam_point)
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from agreement import RecordingChecks  # noqa: E402
from checking import not_done, wait_for_scoring_done  # noqa: E402


def map_point(e, slam):
    return slam_point(e) if slam else odom_point(e)


def expected_reports(truth_lines, gt, surveyed, slam):
    return _expected(truth_lines, gt, surveyed, slam_point if slam else odom_point)


def row(expected):
    errors = np.array([e[4] for e in expected])
    return (sum(1 for e in expected if e[2] == 'scored'), len(expected),
            math.sqrt(np.mean(errors ** 2)), errors.min(), errors.max())


class SlamRunCheck(RecordingChecks, unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_sample_run_slam', anonymous=True)
        cls.done = wait_for_scoring_done()
        cls.truth = json.load(open(rospy.get_param('~truth')))
        cls.artifacts = rospy.get_param('~artifacts')
        cls.lines = cls.truth['reports'][os.path.basename(cls.artifacts)]
        cls.gt = read_points(rospy.get_param('~ground_truth'))
        cls.surveyed = dict(read_points(rospy.get_param('~fiducials')))
        cls.tol = float(rospy.get_param('~position_tolerance', 0.01))
        cls.results_path = rospy.get_param('~results')
        cls.expected = expected_reports(cls.lines, cls.gt, cls.surveyed, slam=True)
        cls.expected_odom = expected_reports(cls.lines, cls.gt, cls.surveyed, slam=False)
        cls.rescore_recording(os.path.dirname(cls.results_path))
        s, odo = row(cls.expected), row(cls.expected_odom)
        rospy.loginfo('expected SLAM row %d/%d RMSE %.3f (min %.3f, max %.3f); '
                      'Odometry row %d/%d RMSE %.3f (min %.3f, max %.3f)', *(s + odo))

    def results(self):
        self.assertTrue(self.done, not_done())
        with open(self.results_path) as f:
            return json.load(f)

    def test_every_report_has_the_expected_status_and_position(self):
        detail = self.results()['reports_detail']
        self.assertEqual(len(detail), len(self.expected))
        for d, (stamp, label, status, p, err, err2) in zip(detail, self.expected):
            what = '%s at %.6f' % (label, stamp / 1e9)
            self.assertEqual(d['label'], label, what)
            self.assertAlmostEqual(d['time'], stamp / 1e9, places=6, msg=what)
            self.assertEqual(d['status'], status, '%s: %s' % (what, d['reason']))
            self.assertLess(np.linalg.norm(np.array(d['position']) - p), self.tol, what)
            self.assertAlmostEqual(d['error'], err, delta=self.tol, msg=what)
            self.assertAlmostEqual(d['error_2d'], err2, delta=self.tol, msg=what)

    def test_summary(self):
        res = self.results()
        score, reports, rmse, lo, hi = row(self.expected)
        self.assertEqual(res['reports'], reports)
        self.assertEqual(res['score'], score)
        self.assertEqual(res['score_2d'], sum(1 for e in self.expected if e[5] <= THRESHOLD))
        self.assertAlmostEqual(res['rmse'], rmse, delta=1e-3)
        self.assertAlmostEqual(res['min_error'], lo, delta=1e-3)
        self.assertAlmostEqual(res['max_error'], hi, delta=1e-3)
        self.assertEqual(res['run'], os.path.basename(self.artifacts).replace('.bag.artifacts', ''))

    def test_slam_row_at_least_as_good_as_odometry(self):
        res = self.results()
        odo_score, _, odo_rmse, _, _ = row(self.expected_odom)
        self.assertGreaterEqual(res['score'], odo_score)
        self.assertLess(res['rmse'], odo_rmse)
        self.assertLess(odo_score, len(self.expected_odom), 'odometry alone should miss some')

    def test_run_length_and_duration(self):
        res = self.results()
        self.assertAlmostEqual(res['duration_s'], self.truth['bag']['duration_s'], delta=1.0)
        self.assertAlmostEqual(res['length_m'], self.truth['odom_path_length_m'],
                               delta=0.02 * self.truth['odom_path_length_m'])

    def test_alignment_on_the_slam_map(self):
        a = self.results()['alignment']
        fid = sorted((e for e in self.lines if e['label'].startswith('fiducial_')),
                     key=lambda e: e['label'])
        self.assertEqual(sorted(a['fiducials']), [e['label'] for e in fid])
        R, t = kabsch([map_point(e, True) for e in fid], [self.surveyed[e['label']] for e in fid])
        T = np.array(a['T_darpa_map'])
        self.assertTrue(np.allclose(T[:3, :3], R, atol=1e-6), T)
        self.assertTrue(np.allclose(T[:3, 3], t, atol=1e-5), T)

    def test_nodes_stay_up(self):
        self.results()
        master = rosgraph.Master('/check_sample_run_slam')
        for node in ('/frame_aligner', '/scoring_node', '/tf_filter', '/slam_replay'):
            master.lookupNode(node)  # raises if the node died


if __name__ == '__main__':
    rostest.rosrun(PKG, 'sample_run_slam_check', SlamRunCheck, sys.argv)
