#!/usr/bin/env python3
"""rostest checker: the results of a sample-run playback against independent expectations.

The expectations come from the generator's truth file (the odometry poses it wrote
into the bag, the points it wrote into the coded-artifacts file) and the ground
truth, through this file's own Kabsch alignment and nearest-artifact search. No
scoring code of the package is imported.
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
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from reference import (brute_force_relative_rmse, expected_reports as _expected,  # noqa: E402,F401
                       kabsch, odom_point, read_points, stats)
from checking import not_done, wait_for_scoring_done  # noqa: E402


def expected_reports(truth_lines, gt, surveyed, map_is_odom):
    """The reference expectations with map = odom, or with no map frame at all."""
    return _expected(truth_lines, gt, surveyed, odom_point if map_is_odom else (lambda e: None))


def placed_map_points(truth_lines, gt, map_is_odom):
    """(label, p_map) of every artifact report TF can place, in stamp order."""
    labels = {label for label, _ in gt}
    out = []
    for e in sorted(truth_lines, key=lambda e: (e['stamp_ns'], e['line'])):
        if e['label'].startswith('fiducial_') or e['label'] not in labels:
            continue
        if map_is_odom and e['T_odom_base'] is not None:
            T = np.array(e['T_odom_base'])
            out.append((e['label'], T[:3, :3].dot(e['point_report']) + T[:3, 3]))
    return out


class SampleRunCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_sample_run', anonymous=True)
        cls.done = wait_for_scoring_done()
        cls.truth = json.load(open(rospy.get_param('~truth')))
        artifacts = rospy.get_param('~artifacts')
        cls.lines = cls.truth['reports'][os.path.basename(artifacts)]
        cls.gt = read_points(rospy.get_param('~ground_truth'))
        cls.surveyed = dict(read_points(rospy.get_param('~fiducials')))
        cls.map_is_odom = rospy.get_param('~map_is_odom')
        cls.tol = float(rospy.get_param('~position_tolerance', 0.01))
        cls.results_path = rospy.get_param('~results')
        cls.expected = expected_reports(cls.lines, cls.gt, cls.surveyed, cls.map_is_odom)

    def results(self):
        self.assertTrue(self.done, not_done())
        with open(self.results_path) as f:
            return json.load(f)

    def test_every_report_has_the_expected_status_and_position(self):
        res = self.results()
        detail = res['reports_detail']
        self.assertEqual(len(detail), len(self.expected))
        for d, (stamp, label, status, p, err, err2) in zip(detail, self.expected):
            what = '%s at %.6f' % (label, stamp / 1e9)
            self.assertEqual(d['label'], label, what)
            self.assertAlmostEqual(d['time'], stamp / 1e9, places=6, msg=what)
            self.assertEqual(d['status'], status, '%s: %s' % (what, d['reason']))
            self.assertEqual(d['scored'], status == 'scored', what)
            if p is None:
                self.assertIsNone(d['position'], what)
                self.assertTrue(d['reason'], what + ' has no reason')
            else:
                self.assertLess(np.linalg.norm(np.array(d['position']) - p), self.tol, what)
                self.assertAlmostEqual(d['error'], err, delta=self.tol, msg=what)
                self.assertAlmostEqual(d['error_2d'], err2, delta=self.tol, msg=what)

    def test_summary(self):
        res = self.results()
        matched = [e for e in self.expected if e[4] is not None]
        self.assertEqual(res['reports'], len(self.expected))
        self.assertEqual(res['score'], sum(1 for e in self.expected if e[2] == 'scored'))
        self.assertEqual(res['score_2d'], sum(1 for e in matched if e[5] <= 5.0))
        for key, value in zip(('rmse', 'min_error', 'max_error'), stats([e[4] for e in matched])):
            if value is None:
                self.assertIsNone(res[key])
            else:
                self.assertAlmostEqual(res[key], value, delta=1e-3, msg=key)
        for key, value in zip(('rmse_2d', 'min_error_2d', 'max_error_2d'),
                              stats([e[5] for e in matched])):
            if value is not None:
                self.assertAlmostEqual(res[key], value, delta=1e-3, msg=key)
        self.assertEqual(res['mode'], 'paper')
        self.assertEqual(res['threshold'], 5.0)
        self.assertEqual(res['run'], os.path.basename(rospy.get_param('~artifacts'))
                         .replace('.bag.artifacts', ''))

    def test_run_length_and_duration(self):
        res = self.results()
        self.assertAlmostEqual(res['duration_s'], self.truth['bag']['duration_s'], delta=1.0)
        self.assertAlmostEqual(res['length_m'], self.truth['odom_path_length_m'],
                               delta=0.02 * self.truth['odom_path_length_m'])

    def test_alignment_block(self):
        res = self.results()
        a = res['alignment']
        if not self.map_is_odom:
            self.assertEqual(a, {'fiducials': [], 'T_darpa_map': None, 'rms_residual': None})
            return
        fid = [e for e in self.lines if e['label'].startswith('fiducial_')]
        labels = sorted(e['label'] for e in fid)
        self.assertEqual(sorted(a['fiducials']), labels)
        src, dst = [], []
        for e in sorted(fid, key=lambda e: e['label']):
            T = np.array(e['T_odom_base'])
            src.append(T[:3, :3].dot(e['point_report']) + T[:3, 3])
            dst.append(self.surveyed[e['label']])
        R, t = kabsch(src, dst)
        T = np.array(a['T_darpa_map'])
        self.assertTrue(np.allclose(T[:3, :3], R, atol=1e-6), T)
        self.assertTrue(np.allclose(T[:3, 3], t, atol=1e-5), T)
        resid = np.linalg.norm(np.array(src).dot(R.T) + t - np.array(dst), axis=1)
        self.assertAlmostEqual(a['rms_residual'], math.sqrt(np.mean(resid ** 2)), delta=1e-6)

    def test_time_series_file(self):
        self.results()
        path = self.results_path[:-5] + '.rmse.txt'
        rows = [l.split() for l in open(path) if l.strip() and not l.startswith('#')]
        matched = [e for e in self.expected if e[4] is not None]
        self.assertEqual(len(rows), len(matched))
        for i, (row, e) in enumerate(zip(rows, matched)):
            self.assertEqual(len(row), 12)
            self.assertAlmostEqual(float(row[1]), e[4], delta=self.tol)
            self.assertEqual(int(row[2]), i + 1)
            self.assertAlmostEqual(float(row[3]), stats([m[4] for m in matched[:i + 1]])[0],
                                   delta=1e-3)

    def test_relative_metric(self):
        res = self.results()
        placed = placed_map_points(self.lines, self.gt, self.map_is_odom)
        if not placed:
            self.assertIsNone(res['relative_rmse'])
            return
        self.assertAlmostEqual(res['relative_rmse'], brute_force_relative_rmse(placed, self.gt),
                               delta=1e-6)

    def test_every_tf_sample_reached_the_node(self):
        # (playback in lockstep: however fast the rate and busy the machine, nothing is
        # dropped on the way; the bag's sample count is the checker's own reading)
        res = self.results()
        if not rospy.has_param('~bag'):
            self.skipTest('~bag (the played bag) not given')
        expected = self.bag_tf_samples()
        delivery = res['tf_delivery']
        self.assertFalse(res['tf_dropped'], delivery)
        self.assertEqual(delivery['bag_samples'], expected)
        self.assertEqual(delivery['received'], expected, delivery)

    def bag_tf_samples(self):
        """The dynamic TF samples of the played bag after the strip rule (map frames),
        read with rosbag itself."""
        import rosbag
        stamps = set()
        with rosbag.Bag(rospy.get_param('~bag')) as bag:
            for _, msg, _ in bag.read_messages(topics=['/tf']):
                for t in msg.transforms:
                    frames = (t.header.frame_id.lstrip('/'), t.child_frame_id.lstrip('/'))
                    if not any(f == 'map' or f.endswith('/map') for f in frames):
                        stamps.add((frames[1], t.header.stamp.to_nsec()))
        return len(stamps)

    def test_nodes_stay_up(self):
        self.results()
        master = rosgraph.Master('/check_sample_run')
        for node in ('/frame_aligner', '/scoring_node', '/tf_filter'):
            master.lookupNode(node)  # raises if the node died


if __name__ == '__main__':
    rostest.rosrun(PKG, 'sample_run_check', SampleRunCheck, sys.argv)
