#!/usr/bin/env python3
"""rostest checker: the LiDAR run sr_lidar played with a LiDAR odometry as the SLAM under
test (slam:=kiss_icp or slam:=genz_icp: KISS-ICP, GenZ-ICP, real third-party systems;
~node names the adapter node, ~system the row).

The estimate cannot be predicted exactly, so this checks what a user relies on:
every coded report gets a status and is placed (scored or missed: TF had the
correction at its stamp, the map was aligned), and the system's row scores at least as
many reports as the Odometry row, with a smaller RMSE; and the run's recording
(record:=) rescores offline exactly (agreement.RecordingChecks). The Odometry row is computed here
from the generator's truth file only (the odometry T_odom_base written into the bag at
each coded stamp, the coded base-frame points, this file's own Kabsch on the fiducials
stamped at or before each report, the closest surveyed artifact of the label); the run
is built so that wheel odometry misses some reports. No scoring code of the package is
imported.

With `--loop` (sample_run_kiss_slam.test: KISS-SLAM on the loop run sr_lidar_loop), also:
the loop is closed, i.e. the SLAM's final Path (its pose graph after the run) is nearer
the generator's true path (after the best rigid fit of each, as evo's APE with -a) than
its causal estimate (the corrections it put on TF, as recorded), and the final timeline
(`--posterior-topic`) places the loop's reports elsewhere than the causal one does.
"""

import json
import math
import os
import sys
import time
import unittest

import numpy as np
import rosgraph
import rospy
import rostest
from nav_msgs.msg import Path

PKG = 'subt_scoring'

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
from reference import kabsch, read_points  # noqa: E402  (the tests' own computations)
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from agreement import RecordingChecks  # noqa: E402
from checking import ScoringDone, not_done  # noqa: E402
THRESHOLD = 5.0
#: --loop: the final Path's RMS error against the true path (rigidly fitted) is at most
#: this share of the causal estimate's
LOOP_GAIN = 0.9
#: --loop: at least one report moves this far (m) between the causal and final timelines
MOVED = 0.05


def odometry_row(truth_lines, gt, surveyed):
    """(score, reports, RMSE) of the Odometry row (map = odom)."""
    lines = sorted(truth_lines, key=lambda e: (e['stamp_ns'], e['line']))
    observed, errors = [], []
    for e in lines:
        T = np.array(e['T_odom_base'])
        p_map = T[:3, :3].dot(e['point_report']) + T[:3, 3]
        if e['label'].startswith('fiducial_'):
            observed.append((e['stamp_ns'], e['label'], p_map))
            continue
        latest = {l: p for s, l, p in observed if s <= e['stamp_ns']}
        labels = sorted(latest)
        R, t = kabsch([latest[l] for l in labels], [surveyed[l] for l in labels])
        p = R.dot(p_map) + t
        errors.append(min(np.linalg.norm(q - p) for label, q in gt if label == e['label']))
    errors = np.array(errors)
    return int(np.sum(errors <= THRESHOLD)), len(errors), math.sqrt(np.mean(errors ** 2))


class LidarOdometryRunCheck(RecordingChecks, unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_lidar_odometry', anonymous=True)
        cls.path = None
        cls.node = rospy.get_param('~node', '/kiss_icp_node')
        cls.system = rospy.get_param('~system', 'KISS-ICP')

        def on_path(msg):
            cls.path = msg
        rospy.Subscriber(cls.node + '/path', Path, on_path)
        cls.scoring = ScoringDone()
        cls.done = cls.scoring.wait()
        cls.truth = json.load(open(rospy.get_param('~truth')))
        cls.lines = cls.truth['reports'][os.path.basename(rospy.get_param('~artifacts'))]
        cls.odometry = odometry_row(cls.lines, read_points(rospy.get_param('~ground_truth')),
                                    dict(read_points(rospy.get_param('~fiducials'))))
        cls.results_path = rospy.get_param('~results')
        rospy.loginfo('Odometry row (from the truth): %d/%d, RMSE %.3f', *cls.odometry)
        cls.rescore_recording(os.path.dirname(cls.results_path))

    def results(self):
        self.assertTrue(self.done, not_done())
        with open(self.results_path) as f:
            return json.load(f)

    def test_every_report_is_placed(self):
        res = self.results()
        n = sum(1 for e in self.lines if not e['label'].startswith('fiducial_'))
        self.assertEqual(res['reports'], n)
        self.assertEqual(len(res['reports_detail']), n)
        for d in res['reports_detail']:
            self.assertIn(d['status'], ('scored', 'missed'), '%s at %.3f: %s (%s)'
                          % (d['label'], d['time'], d['status'], d.get('reason')))
            self.assertIsNotNone(d['position'])
        self.assertEqual(len(res['alignment']['fiducials']), 4)

    def test_at_least_as_good_as_odometry(self):
        res = self.results()
        odo_score, odo_reports, odo_rmse = self.odometry
        # (a run that placed no report has no RMSE: a failure that says so, not a TypeError)
        self.assertIsNotNone(res['rmse'], '%s row: %s/%s with no RMSE: no report was placed (%s)'
                             % (self.system, res['score'], res['reports'], ', '.join(
                                 '%s %s' % (d['label'], d['status'])
                                 for d in res['reports_detail'])))
        rospy.loginfo('%s row: %d/%d, RMSE %.3f', self.system, res['score'], res['reports'],
                      res['rmse'])
        self.assertLess(odo_score, odo_reports, 'the run is built so that odometry misses')
        self.assertGreaterEqual(res['score'], odo_score)
        self.assertLess(res['rmse'], odo_rmse)

    def test_path_has_every_cloud(self):
        self.results()
        clouds = self.truth['bag']['clouds']
        # the node flushes its path a second after the last cloud: wait while it grows
        self.scoring.wait_for(lambda: self.path is not None and len(self.path.poses) >= clouds,
                              progress=lambda: {'path_poses': len(self.path.poses)
                                                if self.path is not None else 0},
                              period=0.2)
        self.assertIsNotNone(self.path, 'no path from %s' % self.node)
        self.assertEqual(self.path.header.frame_id, 'map')
        self.assertGreaterEqual(len(self.path.poses), 0.98 * clouds)
        stamps = [p.header.stamp.to_nsec() for p in self.path.poses]
        self.assertEqual(stamps, sorted(set(stamps)))
        self.assertEqual(stamps[0], self.truth['bag']['first_stamp_ns'])

    def test_slam_input_has_every_scan(self):
        """The results' slam_input: every scan of the bag's input topic (counted here from
        the bag's index, rosbag's own API) was processed, none dropped."""
        import rosbag
        res = self.results()
        topic = '/chinook/ouster/points'
        with rosbag.Bag(rospy.get_param('~bag')) as bag:
            scans = bag.get_message_count(topic_filters=[topic])
        self.assertEqual(scans, self.truth['bag']['clouds'])
        self.assertEqual(res.get('slam_input'), {'topic': topic, 'scans': scans,
                                                 'processed': scans, 'dropped': 0})

    def test_the_map_has_every_scan(self):
        """map_scoring (map_topic:= the scans): every scan of the bag (counted here from its
        index) placed by the system's TF, none given up on, however far the SLAM lagged."""
        import rosbag
        topic = rospy.get_param('~map_topic', '')
        if not topic:
            self.skipTest('no map_topic')
        block = self.results().get('map')
        self.assertIsNotNone(block, 'the results have no "map" block')
        with rosbag.Bag(rospy.get_param('~bag')) as bag:
            scans = bag.get_message_count(topic_filters=[topic])
        self.assertEqual((block['messages'], block['messages_used'], block['messages_skipped']),
                         (scans, scans, []))
        self.assertGreater(block['coverage'], 0.0)
        self.assertLess(block['deviation'], 50.0)

    def test_nodes_stay_up(self):
        self.results()
        master = rosgraph.Master(rospy.get_name())
        for node in ('/frame_aligner', '/scoring_node', '/tf_filter', self.node):
            master.lookupNode(node)  # raises if the node died


def read_recording(path, slam_path, parent='map', child='chinook/odom'):
    """({stamp_ns: T_map_odom} of the SLAM's corrections on /tf, {stamp_ns: T_map_base}
    of the last message on the SLAM's Path) from a run's recording."""
    import rosbag

    def matrix(translation, rotation):
        x, y, z, w = rotation.x, rotation.y, rotation.z, rotation.w
        T = np.eye(4)
        T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
        T[:3, 3] = translation.x, translation.y, translation.z
        return T
    corrections, last_path = {}, None
    with rosbag.Bag(path) as bag:
        for topic, msg, _ in bag.read_messages(['/tf', slam_path]):
            if topic == slam_path:
                last_path = msg
                continue
            for t in msg.transforms:
                if t.header.frame_id.lstrip('/') == parent and t.child_frame_id.lstrip('/') == child:
                    corrections[t.header.stamp.to_nsec()] = matrix(t.transform.translation,
                                                                   t.transform.rotation)
    final = {p.header.stamp.to_nsec(): matrix(p.pose.position, p.pose.orientation)
             for p in (last_path.poses if last_path else [])}
    return corrections, final


class LoopRunCheck(LidarOdometryRunCheck):
    """The checks of a SLAM with loop closure on the loop run (--loop)."""

    def trajectories(self):
        """(causal, final, true) positions (m) of the base in map at every true-path
        stamp: map is the odometry frame at the SLAM's first cloud, so the truth in map
        is T_odom_base(first) inv(T_darpa_base(first)) T_darpa_base(t)."""
        self.results()
        corrections, final = read_recording(self.record, self.slam_path)
        truth = self.truth['true_path']['poses']
        first = truth[0]
        self.assertEqual(min(final), first['stamp_ns'], 'the Path starts at the first cloud')
        T_map_darpa = np.array(first['T_odom_base']).dot(np.linalg.inv(np.array(first['T_darpa_base'])))
        causal, posterior, true = [], [], []
        for e in truth:
            if e['stamp_ns'] in corrections and e['stamp_ns'] in final:
                true.append(T_map_darpa.dot(np.array(e['T_darpa_base']))[:3, 3])
                causal.append(corrections[e['stamp_ns']].dot(np.array(e['T_odom_base']))[:3, 3])
                posterior.append(final[e['stamp_ns']][:3, 3])
        self.assertGreaterEqual(len(true), 0.95 * len(truth))
        return np.array(causal), np.array(posterior), np.array(true)

    def test_the_loop_is_closed(self):
        causal, final, true = self.trajectories()

        def errors(P, fitted):
            if fitted:
                R, t = kabsch(P, true)
                P = P.dot(R.T) + t
            e = np.linalg.norm(P - true, axis=1)
            return math.sqrt(np.mean(e ** 2)), e.max()
        for fitted in (False, True):
            rospy.loginfo('%s against the true path%s: causal RMS %.3f m (max %.3f), final '
                          'RMS %.3f m (max %.3f)', self.system, ' (rigidly fitted)' if fitted
                          else '', *(errors(causal, fitted) + errors(final, fitted)))
        self.assertLess(errors(final, True)[0], LOOP_GAIN * errors(causal, True)[0])
        self.assertLess(errors(final, False)[0], errors(causal, False)[0])

    def test_the_final_timeline_moves_the_loop_reports(self):
        online = self.results()
        offline, _ = self.rescored_results('with_bag')
        final = offline['final']['reports_detail']
        self.assertEqual(len(final), len(online['reports_detail']))
        moved = [math.dist(a['position'], b['position'])
                 for a, b in zip(online['reports_detail'], final)
                 if a['position'] is not None and b['position'] is not None]
        self.assertEqual(len(moved), len(final), 'every report placed in both timelines')
        rospy.loginfo('the final timeline moved the reports by %s m',
                      ', '.join('%.2f' % m for m in moved))
        self.assertGreater(max(moved), MOVED)


if __name__ == '__main__':
    rostest.rosrun(PKG, 'lidar_odometry_check',
                   LoopRunCheck if '--loop' in sys.argv else LidarOdometryRunCheck, sys.argv)
