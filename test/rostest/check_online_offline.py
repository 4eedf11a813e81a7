#!/usr/bin/env python3
"""rostest checker: playback scoring (score.launch) and offline scoring agree.

Waits for the scoring node's results of the played bag, then scores the same bag and
coded artifacts offline with the `subt_score score` command (a subprocess, as a user
runs it) and compares the two results files: per report the status and the darpa
position, and the Table I figures. The online clock is coarser than the bag's, so the
duration and length get their own tolerances.
"""

import os
import sys
import unittest

import rospy
import rostest

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from agreement import (assert_reports_agree, assert_table_agrees, load,  # noqa: E402
                       subt_score)
from checking import not_done, wait_for_scoring_done  # noqa: E402

PKG = 'subt_scoring'


class OnlineOfflineCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_online_offline', anonymous=True)
        cls.done = wait_for_scoring_done()
        p = lambda name: rospy.get_param('~' + name)
        cls.pos_tol = float(rospy.get_param('~position_tolerance', 1e-6))
        cls.tol = float(rospy.get_param('~summary_tolerance', 1e-9))
        cls.duration_tol = float(rospy.get_param('~duration_tolerance', 0.5))
        cls.length_tol = float(rospy.get_param('~length_tolerance', 0.01))
        cls.offline_path = p('offline_results')
        cmd = ['score', '--bag', p('bag'), '--ground-truth', p('ground_truth'), '--fiducials',
               p('fiducials'), '--artifacts', p('artifacts'), '--json', cls.offline_path]
        if rospy.get_param('~odom_only', False):
            cmd.append('--odom-only')
        cls.offline_run, cls.offline_seconds = subt_score(cmd)
        cls.online_path = p('results')

    def results(self):
        self.assertTrue(self.done, not_done())
        self.assertEqual(self.offline_run.returncode, 0, self.offline_run.stderr)
        return load(self.online_path), load(self.offline_path)

    def test_every_report_agrees(self):
        assert_reports_agree(self, *self.results(), self.pos_tol)

    def test_table_one_figures_agree(self):
        assert_table_agrees(self, *self.results(), self.tol)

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
