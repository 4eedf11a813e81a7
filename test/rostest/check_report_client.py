#!/usr/bin/env python3
"""rostest checker: report_client sends every coded report of the sample run as a live
report on ~reports; with the same rules (paper mode, no budget) each live report must be
placed and decided exactly as its coded twin."""

import json
import os
import sys
import time
import unittest

import numpy as np
import rospy
import rostest

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from checking import ScoringDone, not_done  # noqa: E402

PKG = 'subt_scoring'


class ReportClientCheck(unittest.TestCase):
    def test_live_twins_of_the_coded_reports(self):
        rospy.init_node('check_report_client', anonymous=True)
        path = rospy.get_param('~results')
        scoring = ScoringDone()
        self.assertTrue(scoring.wait(), not_done())
        res = {}

        def every_twin():
            res.clear()
            with open(path) as f:
                res.update(json.load(f))
            return len(res.get('live_reports', [])) >= len(res['reports_detail'])
        # the client's calls still coming are progress (their count in the results)
        scoring.wait_for(every_twin, progress=lambda: {'live': len(res.get('live_reports', []))},
                         period=0.2)
        coded, live = res['reports_detail'], res['live_reports']
        self.assertEqual(len(coded), 7)
        self.assertEqual(len(live), len(coded))
        for c, l in zip(coded, sorted(live, key=lambda e: e['time'])):
            what = '%s at %.6f' % (c['label'], c['time'])
            self.assertEqual((l['label'], l['status'], l['gt_index'], l['robot'], l['frame']),
                             (c['label'], c['status'], c['gt_index'], 'chinook', 'chinook/base'),
                             what)
            self.assertAlmostEqual(l['time'], c['time'], places=6)
            self.assertLess(np.linalg.norm(np.array(l['position']) - np.array(c['position'])),
                            1e-6, what)
        self.assertEqual(res['live_summary']['score'], res['score'])
        self.assertEqual(res['live_summary']['reports_left'], None)


if __name__ == '__main__':
    rostest.rosrun(PKG, 'report_client_check', ReportClientCheck, sys.argv)
