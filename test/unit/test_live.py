"""Live reports: placement in darpa (frames, causal alignment, waiting) and the budget rules.

Expectations are written out by hand from the fake TF and alignment below."""

import json
import math

import numpy as np
import pytest

from subt_scoring.core.alignment import Alignment, AlignmentStep
from subt_scoring.formats import CodedReport, SurveyedPoint
from subt_scoring.online.live import PLACED, WAIT, LiveReports, place_point
from subt_scoring.core.scoring import GroundTruth, Scorer
from subt_scoring.core.session import ScoringSession

S = 1000000000
GT = GroundTruth([SurveyedPoint('backpack', (10.0, 0.0, 0.0)),
                  SurveyedPoint('backpack', (30.0, 0.0, 0.0)),
                  SurveyedPoint('drill', (0.0, 10.0, 0.0))])


def shift(dx, dy=0.0):
    T = np.eye(4)
    T[0, 3], T[1, 3] = dx, dy
    return T


def fid(k, t):
    return CodedReport('fiducial_%d' % k, int(t * S), 0, 0, 'cam', (0, 0, 0), 'base',
                       (0, 0, 0), line_number=k)


def session_with_steps(n_steps, dx_aligned=100.0):
    """Fiducials at t = 1, 2, 3, 4; steps 3 and 4 aligned with darpa = map + (dx, 0, 0)
    (step 4: dx + 1)."""
    s = ScoringSession(Scorer(GT), [fid(k, k) for k in (1, 2, 3, 4)])
    steps = []
    for k in range(1, n_steps + 1):
        a = None if k < 3 else Alignment(['a', 'b', 'c'], shift(dx_aligned + (k == 4)), [0] * 3, 0.0)
        steps.append(AlignmentStep(k, k * S, 'fiducial_%d' % k, True, '', a,
                                   '' if a else 'need 3 fiducials, have %d' % k))
    s.set_alignment_steps(steps)
    return s


def tf(until_s=1e9):
    """base is at y = 1 in map; covers stamps up to `until_s`."""
    def lookup(frame, stamp_ns):
        if frame != 'chinook/base':
            return None, '"%s" passed to lookupTransform does not exist' % frame
        if stamp_ns > until_s * S:
            return None, 'extrapolation into the future'
        return shift(0.0, 1.0), ''
    return lookup


def test_darpa_points_are_taken_as_they_are():
    s = session_with_steps(0)
    p = place_point('darpa', (1, 2, 3), int(0.5 * S), s, tf())
    assert p.status == PLACED and list(p.position_darpa) == [1, 2, 3]
    assert place_point('/darpa', (1, 2, 3), 0, s, tf()).status == PLACED


def test_map_and_base_points_use_the_alignment_of_the_fiducials_before_their_stamp():
    s = session_with_steps(4)
    p = place_point('map', (-90.0, 0.0, 0.0), int(3.5 * S), s, tf())
    assert p.status == PLACED and p.position_darpa == pytest.approx([10.0, 0.0, 0.0])
    p = place_point('chinook/base', (-90.0, 0.0, 0.0), int(3.5 * S), s, tf())
    assert p.position_darpa == pytest.approx([10.0, 1.0, 0.0])
    assert p.position_map == pytest.approx([-90.0, 1.0, 0.0])
    # after the fourth fiducial: step 4 (dx 101)
    p = place_point('map', (-90.0, 0.0, 0.0), int(4.0 * S), s, tf())
    assert p.position_darpa == pytest.approx([11.0, 0.0, 0.0])


def test_before_the_third_fiducial_is_unaligned():
    s = session_with_steps(4)
    p = place_point('chinook/base', (0, 0, 0), int(2.5 * S), s, tf())
    assert p.status == 'unaligned' and 'need 3 fiducials, have 2' in p.reason
    p = place_point('map', (0, 0, 0), int(0.5 * S), s, tf())
    assert p.status == 'unaligned' and 'no fiducial observed' in p.reason


def test_waits_for_the_aligner_and_for_tf_then_gives_up():
    s = session_with_steps(2)
    assert place_point('map', (0, 0, 0), int(3.5 * S), s, tf()).status == WAIT
    p = place_point('map', (0, 0, 0), int(3.5 * S), s, tf(), expired=True)
    assert p.status == 'unaligned' and 'never published' in p.reason
    s = session_with_steps(4)
    assert place_point('chinook/base', (0, 0, 0), int(3.5 * S), s, tf(until_s=3)).status == WAIT
    p = place_point('chinook/base', (0, 0, 0), int(3.5 * S), s, tf(until_s=3), expired=True)
    assert p.status == 'no_transform' and 'extrapolation' in p.reason
    p = place_point('nowhere', (0, 0, 0), int(3.5 * S), s, tf(), expired=True)
    assert p.status == 'no_transform' and 'nowhere' in p.reason


def placed(x, y=0.0):
    from subt_scoring.online.live import Placement
    return Placement(PLACED, np.array([x, y, 0.0]))


def test_tunnel_rules_by_default_duplicates_spend_and_the_budget_ends_scoring():
    live = LiveReports(GT, report_limit=3)
    assert live.scorer.mode == 'unique' and live.scorer.threshold == 5.0
    e = live.add('backpack', 1, 'r1', 'darpa', placed(11.0))
    a = live.answer(e)
    assert a['scored'] and a['status'] == 'scored' and a['gt_index'] == 0
    assert a['error'] == pytest.approx(1.0) and a['score'] == 1 and a['reports_left'] == 2
    a = live.answer(live.add('backpack', 2, 'r1', 'darpa', placed(9.0)))
    assert not a['scored'] and a['status'] == 'missed' and 'already found' in a['reason']
    assert a['reports_left'] == 1 and a['score'] == 1
    a = live.answer(live.add('backpack', 3, 'r2', 'darpa', placed(31.0)))
    assert a['scored'] and a['gt_index'] == 1 and a['reports_left'] == 0 and a['score'] == 2
    a = live.answer(live.add('drill', 4, 'r2', 'darpa', placed(0.0, 10.0)))
    assert not a['scored'] and 'over the report budget of 3' in a['reason']
    assert a['reports_left'] == 0 and a['score'] == 2
    assert [e.spent for e in live.entries] == [True] * 4


def test_unknown_unaligned_and_no_transform_spend_nothing():
    from subt_scoring.online.live import Placement
    live = LiveReports(GT, report_limit=1)
    a = live.answer(live.add('robot_dog', 1, '', 'darpa', None))
    assert a['status'] == 'unknown_label' and a['reports_left'] == 1 and a['gt_index'] == -1
    assert math.isnan(a['error']) and all(math.isnan(c) for c in a['position_darpa'])
    a = live.answer(live.add('drill', 2, '', 'map', Placement('unaligned', reason='no alignment yet')))
    assert a['status'] == 'unaligned' and 'no report spent' in a['reason'] and a['reports_left'] == 1
    a = live.answer(live.add('drill', 3, '', 'x', Placement('no_transform', reason='no tf')))
    assert a['status'] == 'no_transform' and a['reports_left'] == 1
    a = live.answer(live.add('drill', 4, '', 'darpa', placed(0.0, 12.0)))
    assert a['scored'] and a['reports_left'] == 0
    assert [e.spent for e in live.entries] == [False, False, False, True]


def test_no_budget_answers_minus_one_and_paper_mode_scores_again():
    live = LiveReports(GT, mode='paper', report_limit=0)
    live.add('backpack', 1, 'a', 'darpa', placed(11.0))
    a = live.answer(live.add('backpack', 2, 'a', 'darpa', placed(10.5)))
    assert a['scored'] and a['reports_left'] == -1 and a['score'] == 2


def test_results_block_after_the_existing_keys_and_markers():
    live = LiveReports(GT, report_limit=40)
    live.add('backpack', 1 * S, 'chinook', 'chinook/base', placed(12.0))
    live.add('robot_dog', 2 * S, 'chinook', 'map', None)
    results = {'run': 'x', 'score': 0, 'final': {}}
    live.add_to_results(results)
    assert list(results) == ['run', 'score', 'final', 'live_reports', 'live_summary']
    d = json.loads(json.dumps(results))['live_reports']
    assert d[0] == {'label': 'backpack', 'time': 1.0, 'position': [12.0, 0.0, 0.0],
                    'gt_index': 0, 'error': 2.0, 'error_2d': 2.0, 'scored': True,
                    'status': 'scored', 'reason': None, 'robot': 'chinook',
                    'frame': 'chinook/base', 'spent': True}
    assert d[1]['status'] == 'unknown_label' and d[1]['spent'] is False
    assert results['live_summary']['score'] == 1 and results['live_summary']['reports'] == 1
    assert results['live_summary']['received'] == 2 and results['live_summary']['reports_left'] == 39
    specs = live.markers()
    assert [m.ns for m in specs] == ['live_reports', 'live_report_lines', 'live_report_errors']
    assert specs[1].points == [(12.0, 0.0, 0.0), (10.0, 0.0, 0.0)]
    assert specs[2].text == 'chinook: 2.00 m'
