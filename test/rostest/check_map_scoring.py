#!/usr/bin/env python3
"""rostest checker: map_scoring's numbers and clouds against expectations computed from
the map bag's truth.

The expected coverage and deviation are computed here from scratch (test/reference.py):
the bag's /slam/map messages read with rosbag, moved into darpa by the TRUE
T_darpa_map the generator used (not the fiducial alignment the node uses), voxel-filtered
by the tests' own filter and compared with the surveyed cloud through another k-d tree.
No map code of the package is imported. The node's alignment differs from the truth by
the fiducial fit's residual (centimetres), so the percentages agree within
~tolerance_percent.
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
from sensor_msgs.msg import PointCloud2

PKG = 'subt_scoring'
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from reference import map_expectations, nearest_distances, voxel_centroids  # noqa: E402
from checking import ScoringDone, not_done  # noqa: E402


def cloud_xyz(msg):
    """x, y, z of a float32 PointCloud2 (x, y, z at offsets 0, 4, 8), by hand."""
    a = np.frombuffer(msg.data, dtype='<f4').reshape(-1, msg.point_step // 4)
    return a[:, :3].astype(float)


def read_cloud_xyz(path):
    """The surveyed cloud's x y z read by another tool than the package: open3d (Debian's
    python3-open3d), or PCL's pcl_convert_pcd_ascii_binary to ascii and numpy."""
    try:
        import open3d as o3d
        return np.asarray(o3d.io.read_point_cloud(path).points, dtype=float)
    except ImportError:
        import subprocess
        import tempfile
        with tempfile.TemporaryDirectory() as d:
            ascii_path = os.path.join(d, 'gt.pcd')
            subprocess.run(['pcl_convert_pcd_ascii_binary', path, ascii_path, '0'], check=True,
                           stdout=subprocess.DEVNULL)
            with open(ascii_path) as f:
                lines = f.read().split('DATA ascii\n', 1)
            fields = next(l for l in lines[0].splitlines() if l.startswith('FIELDS')).split()[1:]
            rows = np.loadtxt(lines[1].splitlines(), ndmin=2)
            return rows[:, [fields.index(a) for a in 'xyz']]


class MapScoringCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_map_scoring', anonymous=True)
        cls.metrics = []
        cls.clouds = {}
        from subt_scoring.msg import MapMetrics
        rospy.Subscriber('/map_scoring/metrics', MapMetrics, cls.metrics.append)
        for name in ('ground_truth', 'inliers', 'outliers'):
            rospy.Subscriber('/map_scoring/' + name, PointCloud2,
                             lambda msg, n=name: cls.clouds.__setitem__(n, msg))
        done = ScoringDone().wait()
        time.sleep(1.0)  # the last latched clouds
        cls.done = done
        with open(rospy.get_param('~truth')) as f:
            cls.truth = json.load(f)
        cls.tolerance_percent = float(rospy.get_param('~tolerance_percent', 0.5))
        results = rospy.get_param('~results')
        cls.results = json.load(open(results)) if os.path.exists(results) else {}
        T = np.array(cls.truth['T_darpa_map'])
        topic = rospy.get_param('~topic', cls.truth['topic'])
        last = bool(rospy.get_param('~last', False))
        chunks = []
        with rosbag.Bag(rospy.get_param('~bag')) as bag:
            for _, msg, _ in bag.read_messages(topics=[topic]):
                chunks = [cloud_xyz(msg)] if last else chunks + [cloud_xyz(msg)]
        m = np.vstack(chunks)
        cls.map_darpa = m @ T[:3, :3].T + T[:3, 3]
        cls.gt = read_cloud_xyz(rospy.get_param('~ground_truth_cloud'))
        cls.expected = map_expectations(cls.map_darpa, cls.gt, 1.0, 0.05)

    def test_1_done_with_a_map_block(self):
        self.assertTrue(self.done, not_done())
        self.assertIn('map', self.results, 'the results have no "map" block')

    def test_2_numbers_match_the_reference(self):
        block = self.results['map']
        coverage, deviation, points, gt_points = self.expected
        self.assertAlmostEqual(block['coverage'], coverage, delta=self.tolerance_percent)
        self.assertAlmostEqual(block['deviation'], deviation, delta=self.tolerance_percent)
        self.assertLess(abs(block['points'] - points), 0.01 * points + 10)
        self.assertEqual(block['ground_truth_points'], gt_points)
        self.assertEqual(block['tolerance_m'], 1.0)
        self.assertEqual(block['voxel_m'], 0.05)
        self.assertEqual(block['messages_skipped'], [])
        # the ghosts are the deviation: every one of them, and nothing else
        ghosts = self.truth['ghosts_per_message'] * self.truth['messages']
        if not rospy.get_param('~last', False):
            self.assertAlmostEqual(block['deviation'], 100.0 * ghosts / points, delta=0.05)

    def test_3_metrics_topic(self):
        self.assertTrue(self.metrics, 'no message on /map_scoring/metrics')
        final = self.metrics[-1]
        self.assertAlmostEqual(final.coverage, self.results['map']['coverage'], places=4)
        self.assertAlmostEqual(final.deviation, self.results['map']['deviation'], places=4)
        self.assertEqual(list(final.curve_tolerances), [0.1, 0.25, 0.5, 1.0, 2.0])
        self.assertEqual(final.header.frame_id, 'darpa')
        # coverage grows with the tolerance, deviation falls
        self.assertEqual(list(final.curve_coverage), sorted(final.curve_coverage))
        self.assertEqual(list(final.curve_deviation), sorted(final.curve_deviation, reverse=True))
        self.assertGreaterEqual(final.updates, 1)

    def test_4_clouds_in_darpa(self):
        for name in ('ground_truth', 'inliers', 'outliers'):
            self.assertIn(name, self.clouds, 'no /map_scoring/%s cloud' % name)
            self.assertEqual(self.clouds[name].header.frame_id, 'darpa')
        gt = voxel_centroids(self.gt, 0.05)
        shown = cloud_xyz(self.clouds['ground_truth'])
        self.assertGreater(len(shown), 1000)
        # the display is thinned (0.2 m voxels): every shown point is at a surveyed one
        self.assertLess(float(np.max(nearest_distances(shown, gt))), 0.2 * 3 ** 0.5)
        outliers = cloud_xyz(self.clouds['outliers'])
        inliers = cloud_xyz(self.clouds['inliers'])
        self.assertGreater(len(outliers), 0)
        self.assertGreater(len(inliers), len(outliers))
        # outliers are the ghosts, 7 m above the path; inliers lie on the survey
        self.assertGreater(float(np.min(nearest_distances(outliers, gt))), 1.0 - 0.2 * 3 ** 0.5)
        self.assertLess(float(np.max(nearest_distances(inliers, gt))), 1.0 + 0.2 * 3 ** 0.5)


if __name__ == '__main__':
    rostest.rosrun(PKG, 'check_map_scoring', MapScoringCheck)
