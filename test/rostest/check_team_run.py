#!/usr/bin/env python3
"""rostest checker: the two-robot run sr_team through score.launch robots:="chinook husky".

Every expectation comes from the generator's truth file (each robot's odometry poses
as written into the bag, the points written into its coded-artifacts file) and the
ground truth, through test/reference.py's own Kabsch alignment and nearest-artifact
search: each robot aligned on its own fiducial sightings, the team's row by DARPA's
rule (an artifact found by two robots counts once). No scoring code of the package is
imported; the offline comparison runs `subt_score` as a separate process.
"""

import json
import math
import os
import subprocess
import sys
import time
import unittest

import numpy as np
import rosgraph
import rospkg
import rospy
import rostest
from visualization_msgs.msg import MarkerArray

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
from reference import (expected_reports, kabsch, odom_point, read_points, stats,  # noqa: E402
                       team_expected)
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from agreement import subt_score  # noqa: E402
from checking import ScoringDone, not_done  # noqa: E402

PKG = 'subt_scoring'


class TeamRunCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_team_run', anonymous=True)
        cls.markers = None
        rospy.Subscriber('/scoring_node/markers', MarkerArray,
                         lambda m: setattr(cls, 'markers', m))
        cls.done = ScoringDone().wait()
        p = lambda name: rospy.get_param('~' + name)
        cls.robots = p('robots').split()
        cls.truth = json.load(open(p('truth')))
        cls.gt = read_points(p('ground_truth'))
        cls.surveyed = dict(read_points(p('fiducials')))
        cls.tol = float(rospy.get_param('~position_tolerance', 0.01))
        cls.results_path = p('results')
        cls.lines = {r: cls.truth['reports']['sr_team.%s.artifacts' % r] for r in cls.robots}
        cls.expected = {r: expected_reports(cls.lines[r], cls.gt, cls.surveyed, odom_point)
                        for r in cls.robots}
        cls.team = team_expected([(r, cls.expected[r]) for r in cls.robots], cls.gt)
        for r in cls.robots:
            e = [x for x in cls.expected[r] if x[4] is not None]
            rospy.loginfo('expected %s row: %d/%d, RMSE %.3f', r,
                          sum(1 for x in e if x[2] == 'scored'), len(cls.expected[r]),
                          stats([x[4] for x in e])[0])
        rospy.loginfo('expected team row: %d/%d, RMSE %.3f', sum(1 for t in cls.team if t[3]),
                      len(cls.team), stats([t[5] for t in cls.team if t[5] is not None])[0])
        time.sleep(1.0)  # the latched markers after the last report

    def results(self):
        self.assertTrue(self.done, not_done())
        with open(self.results_path) as f:
            return json.load(f)

    def test_each_robot_row(self):
        res = self.results()
        self.assertEqual(list(res['robots']), self.robots)
        for robot in self.robots:
            block, expected = res['robots'][robot], self.expected[robot]
            self.assertEqual(len(block['reports_detail']), len(expected), robot)
            for d, (stamp, label, status, p, err, err2) in zip(block['reports_detail'], expected):
                what = '%s: %s at %.6f' % (robot, label, stamp / 1e9)
                self.assertEqual((d['robot'], d['label'], d['status']), (robot, label, status),
                                 what + ': ' + str(d['reason']))
                self.assertAlmostEqual(d['time'], stamp / 1e9, places=6, msg=what)
                self.assertLess(np.linalg.norm(np.array(d['position']) - p), self.tol, what)
                self.assertAlmostEqual(d['error'], err, delta=self.tol, msg=what)
                self.assertAlmostEqual(d['error_2d'], err2, delta=self.tol, msg=what)
            self.assertEqual(block['score'], sum(1 for e in expected if e[2] == 'scored'), robot)
            self.assertEqual(block['reports'], len(expected))
            for key, value in zip(('rmse', 'min_error', 'max_error'),
                                  stats([e[4] for e in expected])):
                self.assertAlmostEqual(block[key], value, delta=1e-3, msg=robot + ' ' + key)
            self.assertEqual(block['mode'], 'paper')
            self.assertAlmostEqual(block['length_m'],
                                   self.truth['robot'][robot]['odom_path_length_m'],
                                   delta=0.02 * self.truth['robot'][robot]['odom_path_length_m'])

    def test_each_robot_aligned_on_its_own_fiducials(self):
        res = self.results()
        for robot in self.robots:
            fid = sorted((e for e in self.lines[robot] if e['kind'] == 'fiducial'),
                         key=lambda e: e['label'])
            R, t = kabsch([odom_point(e) for e in fid], [self.surveyed[e['label']] for e in fid])
            for a in (res['robots'][robot]['alignment'], res['alignment'][robot]):
                T = np.array(a['T_darpa_map'])
                self.assertEqual(sorted(a['fiducials']), [e['label'] for e in fid])
                self.assertTrue(np.allclose(T[:3, :3], R, atol=1e-6), (robot, T))
                self.assertTrue(np.allclose(T[:3, 3], t, atol=1e-5), (robot, T))
        # two different maps: the alignments differ
        a = [np.array(res['alignment'][r]['T_darpa_map']) for r in self.robots]
        self.assertGreater(np.abs(a[0] - a[1]).max(), 1.0)

    def test_team_row_counts_the_shared_artifact_once(self):
        res = self.results()
        detail = res['reports_detail']
        self.assertEqual([(d['robot'], d['label'], d['scored']) for d in detail],
                         [(robot, label, scored) for robot, _, label, scored, _, _ in self.team])
        for d, (_, stamp, _, _, p, err) in zip(detail, self.team):
            self.assertAlmostEqual(d['time'], stamp / 1e9, places=6)
            self.assertLess(np.linalg.norm(np.array(d['position']) - p), self.tol)
        self.assertEqual(res['score'], sum(1 for t in self.team if t[3]))
        self.assertEqual(res['reports'], len(self.team))
        self.assertEqual(res['mode'], 'unique')
        errors = [t[5] for t in self.team]
        for key, value in zip(('rmse', 'min_error', 'max_error'), stats(errors)):
            self.assertAlmostEqual(res[key], value, delta=1e-3, msg=key)
        shared = [int(k) for k in self.truth['shared_artifacts']]
        seconds = [d for d in detail if d['gt_index'] in shared and not d['scored']]
        self.assertTrue(seconds, 'no second report of the shared artifact')
        for d in seconds:
            self.assertEqual(d['status'], 'missed')
            self.assertIn('already found', d['reason'])
        self.assertEqual(res['duplicates'], len(seconds))
        self.assertAlmostEqual(res['length_m'],
                               sum(res['robots'][r]['length_m'] for r in self.robots), delta=1e-9)
        self.assertIsNone(res['relative_rmse'])
        self.assertEqual(res['team']['robots'], self.robots)

    def test_time_series_per_robot_and_for_the_team(self):
        self.results()
        base = self.results_path[:-5]
        for name, expected_errors in [(r, [e[4] for e in self.expected[r]]) for r in self.robots] \
                + [(None, [t[5] for t in self.team])]:
            path = base + ('.%s.rmse.txt' % name if name else '.rmse.txt')
            rows = [l.split() for l in open(path) if l.strip() and not l.startswith('#')]
            self.assertEqual(len(rows), len(expected_errors), path)
            for i, (row, err) in enumerate(zip(rows, expected_errors)):
                self.assertAlmostEqual(float(row[1]), err, delta=self.tol, msg=path)
                self.assertEqual(int(row[2]), i + 1)
                self.assertAlmostEqual(float(row[3]), stats(expected_errors[:i + 1])[0],
                                       delta=1e-3, msg=path)

    def test_markers_per_robot(self):
        self.results()
        self.assertIsNotNone(self.markers, 'no markers')
        ns = {}
        for m in self.markers.markers:
            ns.setdefault(m.ns, []).append(m)
        for robot in self.robots:
            spheres = ns.get(robot + '/reports', [])
            self.assertEqual(len(spheres), len(self.expected[robot]), (robot, sorted(ns)))
            texts = [m.text for m in ns.get(robot + '/report_errors', [])]
            self.assertTrue(texts and all(t.startswith(robot + ': ') for t in texts), texts)
            self.assertEqual(len(ns.get(robot + '/observed_fiducials', [])), 4)
        self.assertEqual(len(ns.get('surveyed_artifacts', [])), len(self.gt))

    def test_table_has_a_row_per_robot_and_a_team_row(self):
        self.results()
        out, _ = subt_score(['table', self.results_path + '=Odometry'])
        self.assertEqual(out.returncode, 0, out.stderr)
        rows = [l for l in out.stdout.splitlines() if l.startswith('| sr_team')]
        self.assertEqual([l.split('|')[2].strip() for l in rows],
                         [r for r in self.robots for _ in range(2)] + ['team', 'team'])
        team_row = rows[-2].split('|')
        self.assertEqual(team_row[5].strip(), '%d/%d' % (sum(1 for t in self.team if t[3]),
                                                        len(self.team)))
        rospy.loginfo('Table I of the team run:\n%s', out.stdout)

    def test_online_and_offline_agree(self):
        res = self.results()
        offline_path = self.results_path[:-5] + '.offline.json'
        cmd = ['score', '--bag', rospy.get_param('~bag'), '--odom-only',
               '--ground-truth', rospy.get_param('~ground_truth'),
               '--fiducials', rospy.get_param('~fiducials'), '--json', offline_path]
        for robot in self.robots:
            cmd += ['--robot', '%s:%s' % (robot, rospy.get_param('~artifacts_' + robot))]
        run, _ = subt_score(cmd)
        self.assertEqual(run.returncode, 0, run.stderr)
        off = json.load(open(offline_path))
        for on_block, off_block in [(res, off)] + [(res['robots'][r], off['robots'][r])
                                                     for r in self.robots]:
            for key in ('score', 'reports', 'score_2d', 'duplicates'):
                self.assertEqual(on_block[key], off_block[key], key)
            for key in ('rmse', 'min_error', 'max_error', 'rmse_2d'):
                self.assertAlmostEqual(on_block[key], off_block[key], delta=1e-9, msg=key)
            for a, b in zip(on_block['reports_detail'], off_block['reports_detail']):
                self.assertEqual((a['robot'], a['label'], a['status'], a['time']),
                                 (b['robot'], b['label'], b['status'], b['time']))
                self.assertLess(np.linalg.norm(np.array(a['position']) - b['position']), 1e-6)

    def test_nodes_stay_up(self):
        self.results()
        master = rosgraph.Master('/check_team_run')
        for node in ['/scoring_node', '/tf_filter'] + ['/%s/frame_aligner' % r for r in self.robots]:
            master.lookupNode(node)  # raises if the node died


if __name__ == '__main__':
    rostest.rosrun(PKG, 'team_run_check', TeamRunCheck, sys.argv)
