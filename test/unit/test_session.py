"""Report scheduling: exact alignment step per report, waiting, and giving up."""

import numpy as np
import pytest

from subt_scoring.core.alignment import Alignment, AlignmentStep
from subt_scoring.formats import CodedReport, SurveyedPoint
from subt_scoring.core.scoring import GroundTruth, Scorer
from subt_scoring.core.session import RunMeter, ScoringSession

S = 1000000000
GT = GroundTruth([SurveyedPoint('backpack', (10.0, 0.0, 0.0)),
                  SurveyedPoint('drill', (0.0, 10.0, 0.0))])


def rep(label, t, p=(1.0, 0.0, 0.0), line=0):
    return CodedReport(label, int(t * S), 0, 0, 'cam', (0, 0, 0), 'base', p, line_number=line)


def shift(dx):
    T = np.eye(4)
    T[0, 3] = dx
    return T


def step(k, t, dx):
    return AlignmentStep(k, int(t * S), 'fiducial_%d' % k, True, '',
                         Alignment(['a', 'b', 'c'], shift(dx), [0, 0, 0], 0.0) if dx is not None else None,
                         '' if dx is not None else 'need 3 fiducials, have %d' % k)


class Tf:
    """TF that covers stamps up to `until` (ns) with base at x = stamp seconds in map."""
    def __init__(self):
        self.until = 0

    def __call__(self, frame, stamp_ns):
        if stamp_ns > self.until:
            return None, 'extrapolation into the future'
        return shift(stamp_ns / S), ''


def session(reports, **kw):
    return ScoringSession(Scorer(GT), reports, **kw)


def test_each_report_uses_the_alignment_of_exactly_the_fiducials_before_it():
    reports = [rep('fiducial_1', 1), rep('fiducial_2', 2), rep('fiducial_3', 3),
               rep('backpack', 3.5), rep('fiducial_4', 4), rep('backpack', 5), rep('backpack', 4)]
    s = session(reports)
    tf = Tf()
    tf.until = 100 * S
    # the aligner has published only 3 steps: reports after fiducial_4 must wait for step 4
    s.set_alignment_steps([step(1, 1, None), step(2, 2, None), step(3, 3, 2.0)])
    out = s.advance(10 * S, 0.0, tf)
    results = [d.result for d in out if d.result]
    assert [r.stamp_ns for r in results] == [int(3.5 * S)]
    # p_map = 1 + 3.5 (the TF), darpa = +2 (step 3)
    assert results[0].position == pytest.approx((6.5, 0, 0))
    s.set_alignment_steps(s.steps + [step(4, 4, 4.0)])
    out = s.advance(10 * S, 0.1, tf)
    results = [d.result for d in out if d.result]
    # the report at exactly t=4 counts fiducial_4 (<=); both use step 4
    assert [(r.stamp_ns, r.position[0]) for r in results] == [(4 * S, 9.0), (5 * S, 10.0)]
    assert s.done


def test_report_waits_for_its_stamp_and_for_tf():
    s = session([rep('backpack', 5)], tf_timeout=5.0, wall_timeout=2.0)
    tf = Tf()
    assert s.advance(4 * S, 0.0, tf) == []           # ROS time not there yet
    assert s.advance(6 * S, 1.0, tf) == []           # due, TF not covering: wait
    assert s.advance(11 * S, 2.0, tf) == []          # ROS timeout passed (10.0 < 11) but wall only 1 s
    assert s.advance(10 * S, 3.0, tf) == []          # wall passed, ROS not past 5 + 5
    out = s.advance(10 * S + 1, 3.0, tf)             # both passed: given up
    assert out[0].result.status == 'no_transform'
    assert 'extrapolation into the future' in out[0].result.reason
    assert 'map <- base at t=5.000000' in out[0].result.reason


def test_tf_arriving_late_is_still_used():
    s = session([rep('backpack', 5)])
    s.set_alignment_steps([])
    tf = Tf()
    assert s.advance(6 * S, 0.0, tf) == []
    tf.until = 6 * S
    out = s.advance(6 * S, 0.5, tf)
    assert out[0].result.status == 'unaligned' and 'no fiducial observed before' in out[0].result.reason


def test_unaligned_reason_comes_from_the_step():
    s = session([rep('fiducial_1', 1), rep('drill', 2)])
    s.set_alignment_steps([step(1, 1, None)])
    tf = Tf()
    tf.until = 10 * S
    out = s.advance(3 * S, 0.0, tf)
    assert out[0].position_map is not None and s.fiducials_map['fiducial_1'][0] == pytest.approx(2.0)
    assert out[1].result.status == 'unaligned' and 'need 3 fiducials, have 1' in out[1].result.reason


def test_unknown_label_needs_neither_time_nor_tf_and_keeps_order():
    s = session([rep('robot_dog', 50), rep('backpack', 60)])
    out = s.advance(0, 0.0, Tf())
    assert [d.result.status for d in out] == ['unknown_label']
    assert not s.done


def test_final_decides_everything_left():
    s = session([rep('fiducial_1', 1), rep('backpack', 2), rep('drill', 500)])
    tf = Tf()
    tf.until = 3 * S
    out = s.advance(3 * S, 0.0, tf, final=True)
    statuses = [d.result.status for d in out if d.result]
    # fiducial step never published -> unaligned; the late report has no TF -> no_transform
    assert statuses == ['unaligned', 'no_transform']
    assert 'never published its step' in out[1].result.reason
    assert s.done


def test_optical_frame_point_option():
    r = CodedReport('backpack', 2 * S, 0, 0, 'cam', (0.0, 0.0, 3.0), 'base', (1.0, 0, 0))
    seen = []

    def lookup(frame, stamp):
        seen.append(frame)
        return np.eye(4), ''
    s = ScoringSession(Scorer(GT), [rep('fiducial_1', 1), r], use_optical_frame_report=True)
    s.set_alignment_steps([step(1, 1, 0.0)])
    out = s.advance(5 * S, 0.0, lookup)
    assert seen == ['cam', 'cam'] and out[1].result.position == (0.0, 0.0, 3.0)


def test_run_meter_samples_a_fixed_grid():
    m = RunMeter(period_ns=S // 10, tf_timeout_ns=5 * S)

    def lookup(stamp_ns):  # moving at 2 m/s along x from t=0
        return shift(2.0 * stamp_ns / S), ''
    for now in (1 * S, 1 * S + 5, 2 * S, 3 * S + 50000000):
        m.advance(now, lookup)
    assert m.duration_s == pytest.approx(2.05)
    assert m.length_m == pytest.approx(2.0 * 2.0)   # samples 1.0 .. 3.0 s, 2 m/s
    assert len(m.positions) == 21


def test_final_timeline_rescores_every_report_with_the_last_alignment():
    reports = [rep('fiducial_1', 1), rep('fiducial_2', 2), rep('fiducial_3', 3), rep('backpack', 4),
               rep('fiducial_4', 5), rep('backpack', 6), rep('robot_dog', 7), rep('drill', 500)]
    s = session(reports)
    tf = Tf()
    tf.until = 100 * S
    s.set_alignment_steps([step(1, 1, None), step(2, 2, None), step(3, 3, 1.0), step(4, 5, 3.0)])
    s.advance(600 * S, 0.0, tf, final=True)
    causal = [(r.status, r.position and r.position[0]) for r in s.scorer.results]
    assert causal == [('scored', 6.0), ('scored', 10.0), ('unknown_label', None), ('no_transform', None)]
    final = s.rescore(Scorer(GT), s.latest_alignment())
    # p_map = 1 + t; both backpacks now with +3
    assert [(r.status, r.position and r.position[0]) for r in final.results] == [
        ('scored', 8.0), ('scored', 10.0), ('unknown_label', None), ('no_transform', None)]
    # a posterior estimate: the base 0.5 m further along x than the causal TF said
    posterior = lambda frame, stamp: (shift(stamp / S + 0.5), '')
    moved = s.rescore(Scorer(GT), s.latest_alignment(), posterior)
    assert [r.position[0] for r in moved.results if r.position] == [8.5, 10.5, 504.5]
    assert [p[0] for _, p in s.positions_map()] == [5.0, 7.0]


def test_relative_metric_over_the_placed_reports_in_decision_order():
    gt = GroundTruth([SurveyedPoint('backpack', (0.0, 0.0, 0.0)), SurveyedPoint('drill', (10.0, 0.0, 0.0)),
                      SurveyedPoint('survivor', (0.0, 10.0, 0.0))])
    # three reports whose map-frame points are the surveyed ones moved by +5 m in x:
    # a rigid motion, so the relative RMSE is 0 whatever the fiducials say
    reports = [CodedReport('backpack', 2 * S, 0, 0, 'cam', (0, 0, 0), 'base', (5.0, 0, 0)),
               CodedReport('drill', 3 * S, 0, 0, 'cam', (0, 0, 0), 'base', (15.0, 0, 0)),
               CodedReport('survivor', 4 * S, 0, 0, 'cam', (0, 0, 0), 'base', (5.0, 10.0, 0))]
    s = ScoringSession(Scorer(gt), reports)
    s.advance(10 * S, 0.0, lambda frame, stamp: (np.eye(4), ''))
    assert all(r.status == 'unaligned' for r in s.scorer.results)
    rel = s.relative()
    assert rel.rmse == pytest.approx(0.0, abs=1e-9) and rel.assignment == [0, 1, 2]
    assert [label for label, _ in s.positions_map(upto=reports[1])] == ['backpack', 'drill']
    assert s.relative(upto=reports[0]).rmse == pytest.approx(0.0, abs=1e-12)


def test_tf_that_lags_the_clock_or_still_comes_for_the_chain_is_waited_for():
    """TF's own time (the newest stamp received) rules the give-up, and a chain that still
    gets newer TF (a SLAM lagging the bag) restarts the wall-time wait; the edge rule is
    the last resort of a report given up."""
    s = session([rep('backpack', 10)])
    s.set_alignment_steps([])
    tf = Tf()
    tf.until = 9 * S
    chain = {'ns': 9 * S}
    go = lambda wall, tf_now, **kw: s.advance(30 * S, wall, tf, tf_now_ns=tf_now,
                                              chain_time=lambda frame: chain['ns'], **kw)
    # the clock is 20 s past, but TF has only come to 9 s: wait, whatever the wall time
    assert go(0.0, 9 * S) == [] and go(100.0, 9 * S) == []
    # TF passes it by 6 s, but its chain is still coming (9.5, then 9.9 s): keep waiting
    chain['ns'] = int(9.5 * S)
    assert go(100.0, 16 * S) == [] and go(101.9, 16 * S) == []
    chain['ns'] = int(9.9 * S)
    assert go(101.9, 16 * S) == [] and go(103.8, 16 * S) == []
    # it has stopped: 2 wall s after its last progress the report is given up, with the
    # edge rule tried first
    out = go(103.95, 16 * S, edge_lookup=lambda frame, stamp_ns: (shift(9.9), ''))
    assert [d.result.status for d in out] == ['unaligned']   # placed (by the edge), no fit
    assert out[0].position_map == pytest.approx((10.9, 0, 0))


def test_a_report_waits_for_a_slam_in_the_lockstep_however_slow_it_is():
    """`tf_coming` (a SLAM in the lockstep that has not processed the scan after the
    report): no wall-time give-up while it holds, however long; given up as usual after."""
    s = session([rep('backpack', 10)])
    s.set_alignment_steps([])
    tf = Tf()
    tf.until = 9 * S
    coming = {'yes': True}
    go = lambda wall: s.advance(30 * S, wall, tf, tf_now_ns=20 * S,
                                chain_time=lambda frame: 9 * S,
                                tf_coming=lambda stamp_ns: coming['yes'])
    for wall in (0.0, 10.0, 1000.0):         # the SLAM took a quarter of an hour for a scan
        assert go(wall) == []
    tf.until = 11 * S                        # then its TF came
    out = go(1000.1)
    assert [d.result.status for d in out] == ['unaligned']
    s2 = session([rep('backpack', 10)])
    s2.set_alignment_steps([])
    coming['yes'] = False                    # a SLAM past it (or let past): the usual rule
    go2 = lambda wall: s2.advance(30 * S, wall, Tf(), tf_now_ns=20 * S,
                                  tf_coming=lambda stamp_ns: coming['yes'])
    assert go2(0.0) == []
    assert [d.result.status for d in go2(2.1)] == ['no_transform']
