"""The rostest checkers fail with a reason, never crash, on results they cannot judge."""

import os
import sys
import unittest

import pytest

pytest.importorskip('rospy')
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'rostest'))
sys.path.insert(0, os.path.join(HERE, '..'))
import check_lidar_odometry  # noqa: E402


def test_a_lidar_run_without_an_rmse_fails_saying_which_reports_were_not_placed():
    results = {'score': 0, 'reports': 2, 'rmse': None, 'reports_detail': [
        {'label': 'fire_extinguisher', 'status': 'no_transform'},
        {'label': 'cell_phone', 'status': 'no_transform'}]}

    class Check(check_lidar_odometry.LidarOdometryRunCheck):
        system = 'KISS-ICP'
        odometry = (0, 2, 6.59)

        @classmethod
        def setUpClass(cls):
            pass

        def results(self):
            return results

        def rescore_recording(self, *args):
            pass

    outcome = unittest.TestResult()
    Check('test_at_least_as_good_as_odometry').run(outcome)
    assert not outcome.errors, outcome.errors          # a TypeError was an error
    assert len(outcome.failures) == 1
    message = outcome.failures[0][1]
    assert 'KISS-ICP row: 0/2 with no RMSE' in message
    assert 'fire_extinguisher no_transform, cell_phone no_transform' in message
