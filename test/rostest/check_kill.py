#!/usr/bin/env python3
"""rostest checker: kill -9 the scoring node in the middle of a run; nothing is lost.

The results JSON on disk must be valid and hold every report decided before the
kill, each with the position and status computed independently from the generator's
truth (check_sample_run.expected_reports); the time series likewise.
"""

import json
import os
import signal
import sys
import time
import unittest
import xmlrpc.client

import numpy as np
import rosgraph
import rospy
import rostest

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from check_sample_run import expected_reports, read_points  # noqa: E402
from checking import ScoringDone  # noqa: E402


class KillCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_kill', anonymous=True)
        cls.results_path = rospy.get_param('~results')
        kill_after = int(rospy.get_param('~kill_after_reports', 3))
        cls.before = None

        def decided():
            try:
                with open(cls.results_path) as f:
                    data = json.load(f)  # every read must succeed: the file is never torn
            except FileNotFoundError:
                return False
            return len(data['reports_detail']) >= kill_after
        # while the run advances (checking.ScoringDone: its ~status), however slowly
        cls.reached = ScoringDone().wait_for(decided, period=0.02)
        uri = rosgraph.Master('/check_kill').lookupNode('/scoring_node')
        cls.pid = xmlrpc.client.ServerProxy(uri).getPid('/check_kill')[2]
        os.kill(cls.pid, signal.SIGKILL)
        time.sleep(0.5)
        truth = json.load(open(rospy.get_param('~truth')))
        lines = truth['reports'][os.path.basename(rospy.get_param('~artifacts'))]
        cls.expected = expected_reports(lines, read_points(rospy.get_param('~ground_truth')),
                                        dict(read_points(rospy.get_param('~fiducials'))), True)

    def test_node_is_dead(self):
        with self.assertRaises(OSError):
            os.kill(self.pid, 0)

    def test_results_on_disk_hold_every_report_decided_before_the_kill(self):
        with open(self.results_path) as f:
            data = json.load(f)
        detail = data['reports_detail']
        self.assertGreaterEqual(len(detail), 3)
        self.assertLess(len(detail), len(self.expected), 'the kill came after the end')
        self.assertEqual(data['reports'], len(detail))
        for d, (stamp, label, status, p, err, _) in zip(detail, self.expected):
            self.assertEqual((d['label'], d['status']), (label, status))
            self.assertAlmostEqual(d['time'], stamp / 1e9, places=6)
            if p is not None:
                self.assertLess(np.linalg.norm(np.array(d['position']) - p), 0.01)
        self.assertEqual(data['score'], sum(1 for d in detail if d['scored']))
        leftovers = [n for n in os.listdir(os.path.dirname(self.results_path)) if '.tmp.' in n]
        self.assertEqual(leftovers, [], 'a temporary file was left behind')

    def test_time_series_holds_the_same_reports(self):
        with open(self.results_path) as f:
            data = json.load(f)
        rows = [l.split() for l in open(self.results_path[:-5] + '.rmse.txt')
                if l.strip() and not l.startswith('#')]
        matched = [d for d in data['reports_detail'] if d['error'] is not None]
        self.assertEqual(len(rows), len(matched))
        for row, d in zip(rows, matched):
            self.assertAlmostEqual(float(row[1]), d['error'], places=5)


if __name__ == '__main__':
    rostest.rosrun('subt_scoring', 'kill_check', KillCheck, sys.argv)
