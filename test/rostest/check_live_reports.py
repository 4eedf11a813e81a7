#!/usr/bin/env python3
"""rostest checker: scoring_node's live report API while (and after) the sample run plays.

Calls ~report_artifact with points computed from the generator's truth file in three
frames (chinook/base at the report's stamp, map, darpa), one report on the ~reports
topic, an unknown type and a report stamped before the third fiducial, with a budget of
4 (the test sets live_report_limit). The expected answers come from this file's own
Kabsch alignment of the fiducials sighted before each stamp and nearest-artifact search;
no scoring code of the package is imported.
"""

import json
import math
import os
import sys
import time
import unittest

import numpy as np
import rospy
import rostest
from geometry_msgs.msg import PointStamped
from visualization_msgs.msg import MarkerArray

from subt_scoring.msg import ArtifactReport
from subt_scoring.srv import ReportArtifact

PKG = 'subt_scoring'

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from reference import kabsch, read_points  # noqa: E402  (the tests' own computations)
from checking import ScoringDone, not_done, service_up  # noqa: E402
LIMIT = 4
TOL = 0.01


def point(frame, stamp_ns, xyz):
    p = PointStamped()
    p.header.frame_id = frame
    p.header.stamp = rospy.Time(stamp_ns // 1000000000, stamp_ns % 1000000000)
    p.point.x, p.point.y, p.point.z = (float(v) for v in xyz)
    return p


class LiveReportsCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_live_reports', anonymous=True)
        truth = json.load(open(rospy.get_param('~truth')))
        cls.lines = sorted(truth['reports']['sample_sr.bag.artifacts'], key=lambda e: e['stamp_ns'])
        cls.gt = read_points(rospy.get_param('~ground_truth'))
        cls.surveyed = dict(read_points(rospy.get_param('~fiducials')))
        cls.results_path = rospy.get_param('~results')
        cls.fids = [(e['stamp_ns'], e['label'], cls.p_map(e)) for e in cls.lines
                    if e['label'].startswith('fiducial_')]
        cls.arts = [e for e in cls.lines if not e['label'].startswith('fiducial_')]
        scoring = ScoringDone()
        cls.markers = None
        rospy.Subscriber('/scoring_node/markers', MarkerArray,
                         lambda m: setattr(cls, 'markers', m))
        scoring.wait_for(lambda: service_up('/scoring_node/report_artifact'))
        call = rospy.ServiceProxy('/scoring_node/report_artifact', ReportArtifact)
        pub = rospy.Publisher('/scoring_node/reports', ArtifactReport, queue_size=10)
        cls.sent, cls.answers = [], []
        first = cls.arts[0]

        # A, while the bag plays: the first artifact line's point in chinook/base, once
        # ROS time has passed its stamp
        scoring.wait_for(lambda: rospy.Time.now().to_nsec() >= first['stamp_ns'] + 200000000,
                         period=0.02)
        cls.during_playback = not scoring.done
        cls.ask(call, 'A', first['label'], point('chinook/base', first['stamp_ns'],
                                                  first['point_report']), 'chinook',
                cls.p_map(first), first['stamp_ns'])
        cls.done = scoring.wait()
        # B: stamped between the second and the third fiducial sighting: unaligned
        third = sorted(s for s, _, _ in cls.fids)[2]
        cls.ask(call, 'B', first['label'], point('chinook/base', third - 300000000,
                                                  first['point_report']), 'chinook', None, None)
        # C: a type with no surveyed artifact
        cls.ask(call, 'C', 'robot_dog', point('darpa', first['stamp_ns'], (1, 2, 3)), '', None, None)
        # D: A again, given in the map frame: the same artifact, already found
        cls.ask(call, 'D', first['label'], point('map', first['stamp_ns'], cls.p_map(first)),
                'chinook', cls.p_map(first), first['stamp_ns'])
        # E: in darpa, 1 m from surveyed survivor #3 (no survivor is coded in the run)
        surv = cls.gt[3][1] + np.array([0.6, 0.0, -0.8])
        cls.ask(call, 'E', 'survivor', point('darpa', first['stamp_ns'], surv), 'operator',
                None, None, darpa=surv)
        # F, on the topic: the second artifact line in chinook/base
        second = cls.arts[1]
        cls.sent.append(('F', second['label'], 'topic_bot', cls.p_map(second), second['stamp_ns'], None))
        t0 = time.time()
        while pub.get_num_connections() == 0 and time.time() < t0 + 10:
            time.sleep(0.05)
        pub.publish(ArtifactReport(type=second['label'], robot='topic_bot',
                                   position=point('chinook/base', second['stamp_ns'],
                                                  second['point_report'])))
        cls.answers.append(None)
        t0 = time.time()
        while len(cls.results().get('live_reports', [])) < 6 and time.time() < t0 + 20:
            time.sleep(0.1)
        # G: the third artifact line: past the budget of 4
        third_art = cls.arts[2]
        cls.ask(call, 'G', third_art['label'], point('chinook/base', third_art['stamp_ns'],
                                                      third_art['point_report']), 'chinook',
                cls.p_map(third_art), third_art['stamp_ns'])
        time.sleep(1.0)  # the latched markers after G

    @classmethod
    def ask(cls, call, name, label, position, robot, p_map, stamp_ns, darpa=None):
        cls.sent.append((name, label, robot, p_map, stamp_ns, darpa))
        cls.answers.append(call(label, position, robot))

    @staticmethod
    def p_map(e):
        T = np.array(e['T_odom_base'])  # odom_only: map = chinook/odom
        return T[:3, :3].dot(e['point_report']) + T[:3, 3]

    @classmethod
    def results(cls):
        with open(cls.results_path) as f:
            return json.load(f)

    def darpa(self, p_map, stamp_ns):
        seen = {}
        for s, label, p in self.fids:
            if s <= stamp_ns:
                seen[label] = p
        labels = sorted(seen)
        R, t = kabsch([seen[l] for l in labels], [self.surveyed[l] for l in labels])
        return R.dot(p_map) + t

    def nearest(self, label, p):
        cands = [(float(np.linalg.norm(q - p)), i) for i, (l, q) in enumerate(self.gt) if l == label]
        return min(cands)[::-1]

    def expected(self):
        """[(name, status, gt_index, error, position, spent)] by this file's own rules."""
        out, found, spent = [], set(), 0
        labels = {l for l, _ in self.gt}
        for name, label, robot, p_map, stamp_ns, darpa in self.sent:
            if label not in labels:
                out.append((name, 'unknown_label', -1, None, None, False))
                continue
            if p_map is None and darpa is None:
                out.append((name, 'unaligned', -1, None, None, False))
                continue
            p = darpa if darpa is not None else self.darpa(p_map, stamp_ns)
            gi, err = self.nearest(label, p)
            scored = err <= 5.0 and gi not in found and spent < LIMIT
            if scored:
                found.add(gi)
            spent += 1
            out.append((name, 'scored' if scored else 'missed', gi, err, p, True))
        return out

    def test_answers(self):
        self.assertTrue(self.done, not_done())
        exp = self.expected()
        score = 0
        for answer, (name, status, gi, err, p, spent), sent in zip(self.answers, exp, self.sent):
            score += status == 'scored'
            if answer is None:  # the topic report: checked in the results file
                continue
            what = '%s (%s)' % (name, answer.reason)
            self.assertEqual(answer.status, status, what)
            self.assertEqual(answer.scored, status == 'scored', what)
            self.assertEqual(answer.gt_index, gi, what)
            self.assertEqual(answer.score, score, what)
            spent_so_far = sum(1 for e in exp[:exp.index((name, status, gi, err, p, spent)) + 1] if e[5])
            self.assertEqual(answer.reports_left, max(0, LIMIT - spent_so_far), what)
            if p is None:
                self.assertTrue(math.isnan(answer.error), what)
                self.assertIn('no report spent', answer.reason, what)
            else:
                q = np.array([answer.position_darpa.x, answer.position_darpa.y,
                              answer.position_darpa.z])
                self.assertLess(np.linalg.norm(q - p), TOL, what)
                self.assertAlmostEqual(answer.error, err, delta=TOL, msg=what)
        names = [e[0] for e in exp]
        ans = dict(zip(names, self.answers))
        self.assertIn('holding 2 of the 3 fiducials', ans['B'].reason)
        self.assertIn('already found', ans['D'].reason)
        self.assertAlmostEqual(ans['E'].error, 1.0, delta=1e-9)
        self.assertIn('over the report budget of 4', ans['G'].reason)
        self.assertEqual(ans['G'].reports_left, 0)

    def test_the_scenario_is_what_it_claims(self):
        exp = dict((e[0], e) for e in self.expected())
        self.assertEqual(exp['A'][1], 'scored')      # so that D is a duplicate
        self.assertEqual(exp['D'][2], exp['A'][2])
        self.assertTrue(self.during_playback, 'A was not asked while the bag played')

    def test_results_file(self):
        res = self.results()
        exp = self.expected()
        live = res['live_reports']
        self.assertEqual(list(res)[-2:], ['live_reports', 'live_summary'])
        self.assertEqual(len(live), len(exp))
        for entry, (name, status, gi, err, p, spent), sent in zip(live, exp, self.sent):
            self.assertEqual(entry['status'], status, name)
            self.assertEqual(entry['robot'], sent[2], name)
            self.assertEqual(entry['spent'], spent, name)
            self.assertEqual(entry['gt_index'], None if gi == -1 else gi, name)
            if p is not None:
                self.assertLess(np.linalg.norm(np.array(entry['position']) - p), TOL, name)
        self.assertEqual(live[5]['frame'], 'chinook/base')
        s = res['live_summary']
        self.assertEqual((s['mode'], s['report_limit'], s['reports_left']), ('unique', LIMIT, 0))
        self.assertEqual(s['score'], sum(1 for e in exp if e[1] == 'scored'))
        self.assertEqual(s['reports'], sum(1 for e in exp if e[5]))
        # the coded reports are untouched by the live ones
        self.assertEqual(len(res['reports_detail']), len(self.arts))
        self.assertEqual(res['mode'], 'paper')

    def test_markers(self):
        self.assertIsNotNone(self.markers)
        cubes = [m for m in self.markers.markers if m.ns == 'live_reports']
        placed = [e for e in self.expected() if e[4] is not None]
        self.assertEqual(len(cubes), len(placed))
        for m, e in zip(sorted(cubes, key=lambda m: m.id), placed):
            self.assertLess(np.linalg.norm(np.array([m.pose.position.x, m.pose.position.y,
                                                     m.pose.position.z]) - e[4]), TOL, e[0])


if __name__ == '__main__':
    rostest.rosrun(PKG, 'live_reports_check', LiveReportsCheck, sys.argv)
