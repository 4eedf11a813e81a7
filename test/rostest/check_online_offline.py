#!/usr/bin/env python3
"""rostest checker: playback scoring (score.launch) and offline scoring agree.

Waits for the scoring node's results of the played bag, then scores the same bag and
coded artifacts offline with the `subt_score score` command (a subprocess, as a user
runs it) and compares the two results files: per report the status and the darpa
position, and the Table I figures. The online clock is coarser than the bag's, so the
duration and length get their own tolerances.
"""

import json
import math
import os
import subprocess
import sys
import time
import unittest

import rospkg
import rospy
import rostest

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from checking import wait_for_scoring_done  # noqa: E402

PKG = 'subt_scoring'
COUNTS = ('score', 'reports', 'score_2d')
FIGURES = ('rmse', 'min_error', 'max_error', 'rmse_2d', 'min_error_2d', 'max_error_2d')


class OnlineOfflineCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_online_offline', anonymous=True)
        cls.done = wait_for_scoring_done(rospy.get_param('~timeout', 200.0))
        p = lambda name: rospy.get_param('~' + name)
        cls.pos_tol = float(rospy.get_param('~position_tolerance', 1e-6))
        cls.tol = float(rospy.get_param('~summary_tolerance', 1e-9))
        cls.duration_tol = float(rospy.get_param('~duration_tolerance', 0.5))
        cls.length_tol = float(rospy.get_param('~length_tolerance', 0.01))
        cls.offline_path = p('offline_results')
        script = os.path.join(rospkg.RosPack().get_path(PKG), 'scripts', 'subt_score')
        cmd = [sys.executable, script, 'score', '--bag', p('bag'), '--ground-truth',
               p('ground_truth'), '--fiducials', p('fiducials'), '--artifacts', p('artifacts'),
               '--json', cls.offline_path]
        if rospy.get_param('~odom_only', False):
            cmd.append('--odom-only')
        started = time.time()
        cls.offline_run = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                         text=True, timeout=120)
        cls.offline_seconds = time.time() - started
        cls.online_path = p('results')

    def results(self):
        self.assertTrue(self.done, 'scoring_node never said it was done')
        self.assertEqual(self.offline_run.returncode, 0, self.offline_run.stderr)
        with open(self.online_path) as f:
            online = json.load(f)
        with open(self.offline_path) as f:
            offline = json.load(f)
        return online, offline

    def test_every_report_agrees(self):
        online, offline = self.results()
        a, b = online['reports_detail'], offline['reports_detail']
        self.assertEqual(len(a), len(b))
        self.assertTrue(a)
        for x, y in zip(a, b):
            what = '%s at %.6f' % (x['label'], x['time'])
            self.assertEqual((x['label'], x['time']), (y['label'], y['time']))
            self.assertEqual(x['status'], y['status'],
                             '%s: online %s, offline %s' % (what, x['reason'], y['reason']))
            self.assertEqual(x['scored'], y['scored'], what)
            self.assertEqual(x['gt_index'], y['gt_index'], what)
            if x['position'] is None:
                self.assertIsNone(y['position'], what)
                continue
            d = math.sqrt(sum((u - v) ** 2 for u, v in zip(x['position'], y['position'])))
            self.assertLess(d, self.pos_tol, '%s: %.3g m apart' % (what, d))

    def test_table_one_figures_agree(self):
        online, offline = self.results()
        for key in COUNTS:
            self.assertEqual(online[key], offline[key], key)
        for key in FIGURES:
            if online[key] is None:
                self.assertIsNone(offline[key], key)
            else:
                self.assertAlmostEqual(online[key], offline[key], delta=self.tol, msg=key)
        for key in ('run', 'mode', 'threshold'):
            self.assertEqual(online[key], offline[key], key)

    def test_alignment_agrees(self):
        online, offline = self.results()
        a, b = online['alignment'], offline['alignment']
        self.assertEqual(sorted(a['fiducials']), sorted(b['fiducials']))
        for row_a, row_b in zip(a['T_darpa_map'], b['T_darpa_map']):
            for u, v in zip(row_a, row_b):
                self.assertAlmostEqual(u, v, delta=1e-9)
        self.assertAlmostEqual(a['rms_residual'], b['rms_residual'], delta=1e-9)

    def test_duration_and_length_agree(self):
        online, offline = self.results()
        self.assertAlmostEqual(online['duration_s'], offline['duration_s'],
                               delta=self.duration_tol)
        self.assertAlmostEqual(online['length_m'], offline['length_m'],
                               delta=self.length_tol * offline['length_m'])

    def test_offline_is_fast(self):
        online, _ = self.results()
        # seconds for a run of minutes, process start included
        self.assertLess(self.offline_seconds, max(10.0, online['duration_s'] / 10.0))


if __name__ == '__main__':
    rostest.rosrun(PKG, 'online_offline_check', OnlineOfflineCheck, sys.argv)
