#!/usr/bin/env python3
"""rostest checker of slow_slam.test: a user's SLAM slower than the playback is held to.

From the bag itself (rosbag's API, the span `rosbag play -u` plays) and the stand-in's own
measurements (slow_slam.py's report), not from the scoring code:
- every scan of the played span reached the SLAM, in order;
- the player's clock was never more than the lead (plus one message's step) ahead of the
  scan the SLAM was working on;
- the results say the same: slam_input counts the played span's scans, all processed;
  the lockstep saw the same largest lead, never gave up on the SLAM, and held playback
  below the rate asked; no TF sample of the played span is counted as dropped.
"""

import json
import os
import sys
import unittest

import rosbag
import rospy
import rostest

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from checking import ScoringDone, not_done  # noqa: E402

PKG = 'subt_scoring'
#: the player checks its lead before each message: its clock may pass the bound by the
#: step to the next one (TF at 100 Hz, scans at 10 Hz) and the progress a tick late
STEP_S = 0.1


class SlowSlamCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_slow_slam', anonymous=True)
        cls.done = ScoringDone().wait()
        p = lambda name: rospy.get_param('~' + name)
        cls.lead = float(p('lead'))
        with rosbag.Bag(p('bag')) as bag:
            start = bag.get_start_time()
            end = rospy.Time.from_sec(start + float(p('duration')))
            cls.scans = [msg.header.stamp.to_nsec() for _, msg, _ in bag.read_messages(
                topics=[p('topic')], start_time=rospy.Time.from_sec(start), end_time=end)]
        with open(p('results')) as f:
            cls.res = json.load(f)
        with open(p('report')) as f:
            cls.report = json.load(f)

    def test_every_played_scan_reached_the_slam(self):
        self.assertTrue(self.done, not_done())
        self.assertGreater(len(self.scans), 10 * float(rospy.get_param('~duration')) - 5)
        self.assertEqual(self.report['stamps_ns'], self.scans)

    def test_the_player_never_ran_more_than_the_lead_ahead_of_the_slam(self):
        self.assertTrue(self.done, not_done())
        rospy.loginfo('largest lead over the scan in work: %.3f s (bound %.1f s)',
                      self.report['max_lead_s'], self.lead)
        self.assertLessEqual(self.report['max_lead_s'], self.lead + STEP_S)
        lockstep = self.res['tf_delivery']['lockstep']
        self.assertEqual(lockstep['slam_silent'], 0)
        self.assertEqual(lockstep['released'], 0)
        self.assertLessEqual(lockstep['max_slam_lead_s'], self.lead + STEP_S)
        # held: the SLAM takes 0.077 s a scan on average, 1.3x the bag's 10 Hz, against 5x
        self.assertLess(lockstep['played_rate'], 4.0)

    def test_the_results_count_the_played_span(self):
        self.assertTrue(self.done, not_done())
        n = len(self.scans)
        self.assertEqual(self.res['slam_input'], {'topic': '/chinook/ouster/points',
                                                  'scans': n, 'processed': n, 'dropped': 0})
        self.assertIs(self.res['tf_dropped'], False, self.res['tf_delivery'])


if __name__ == '__main__':
    rostest.rosrun(PKG, 'slow_slam', SlowSlamCheck)
