"""Scoring semantics with hand-computed expectations."""

import json
import math
import os

import numpy as np
import pytest

from subt_scoring.formats import SurveyedPoint
from subt_scoring.core.results import (build_results, format_table, run_name, table_rows,
                                       write_json_atomic)
from subt_scoring.core.scoring import GroundTruth, Scorer

GT = GroundTruth([
    SurveyedPoint('backpack', (0.0, 0.0, 0.0)),     # 0
    SurveyedPoint('backpack', (10.0, 0.0, 0.0)),    # 1
    SurveyedPoint('drill', (0.0, 20.0, 0.0)),       # 2
    SurveyedPoint('drill', (3.0, 20.0, 10.0)),      # 3: closer in XY than #2 for some points
])


def test_closest_same_label_and_threshold():
    s = Scorer(GT)
    r = s.add_position('backpack', 1, (3.0, 4.0, 0.0))        # 5 m from #0: scores (<=)
    assert (r.gt_index, r.error, r.scored, r.status, r.reason) == (0, 5.0, True, 'scored', None)
    r = s.add_position('backpack', 2, (4.0, 4.0, 0.0))        # sqrt(32)=5.657 from #0, 7.21 from #1
    assert r.gt_index == 0 and r.error == pytest.approx(math.sqrt(32))
    assert not r.scored and r.status == 'missed' and '5.657 m' in r.reason


def test_2d_match_can_differ_from_3d():
    s = Scorer(GT)
    r = s.add_position('drill', 1, (2.5, 20.0, 4.0))
    # 3-D: #2 at sqrt(2.5^2+4^2)=4.717, #3 at sqrt(0.5^2+6^2)=6.02 -> #2
    # 2-D: #2 at 2.5, #3 at 0.5 -> #3
    assert r.gt_index == 2 and r.error == pytest.approx(math.hypot(2.5, 4.0))
    assert r.gt_index_2d == 3 and r.error_2d == pytest.approx(0.5)


def test_paper_mode_counts_every_report_and_equal_residuals_all_count():
    s = Scorer(GT)
    for t in range(3):
        s.add_position('backpack', t, (1.0, 0.0, 0.0))      # the same artifact three times, 1 m
    s.add_position('backpack', 9, (16.0, 0.0, 0.0))         # 6 m from #1: missed
    summary = s.summary()
    assert summary['score'] == 3 and summary['reports'] == 4
    # the original's std::set would have merged the three 1.0 m residuals into one
    assert summary['rmse'] == pytest.approx(math.sqrt((3 * 1.0 + 36.0) / 4))
    assert summary['min_error'] == 1.0 and summary['max_error'] == 6.0


def test_unique_mode_scores_each_artifact_once():
    s = Scorer(GT, mode='unique')
    a = s.add_position('backpack', 1, (1.0, 0.0, 0.0))
    b = s.add_position('backpack', 2, (0.5, 0.0, 0.0))
    c = s.add_position('backpack', 3, (9.0, 0.0, 0.0))
    assert (a.scored, b.scored, c.scored) == (True, False, True)
    assert b.status == 'missed' and 'already found' in b.reason
    assert s.summary()['score'] == 2 and s.summary()['rmse'] == pytest.approx(math.sqrt((1 + .25 + 1) / 3))


def test_unscored_statuses_count_in_reports_not_in_rmse():
    s = Scorer(GT)
    s.add_position('backpack', 1, (0.0, 2.0, 0.0))
    s.add_unscored('drill', 2, 'unaligned', 'no alignment yet')
    s.add_unscored('drill', 3, 'no_transform', 'no map frame')
    u = s.add_position('robot_dog', 4, (0, 0, 0))
    assert u.status == 'unknown_label' and 'robot_dog' in u.reason and u.position is None
    summary = s.summary()
    assert summary['reports'] == 4 and summary['score'] == 1 and summary['rmse'] == 2.0
    with pytest.raises(ValueError):
        s.add_unscored('drill', 5, 'scored', '')


def test_no_matched_reports_gives_null_stats():
    s = Scorer(GT)
    s.add_unscored('drill', 1, 'unaligned', 'x')
    summary = s.summary()
    assert summary['rmse'] is None and summary['min_error'] is None and summary['rmse_2d'] is None


def test_bad_mode_and_threshold():
    with pytest.raises(ValueError):
        Scorer(GT, mode='darpa')
    with pytest.raises(ValueError):
        Scorer(GT, threshold=0)


def test_threshold_applies_to_2d_too():
    s = Scorer(GT, threshold=2.5)
    r = s.add_position('backpack', 1, (0.0, 2.0, 2.0))     # 3-D 2.83 missed, 2-D 2.0 scored
    assert not r.scored and r.scored_2d
    assert s.summary()['score'] == 0 and s.summary()['score_2d'] == 1


def test_results_contract_keys_and_order(tmp_path):
    s = Scorer(GT)
    s.add_position('backpack', 2000000000, (0.0, 3.0, 4.0))
    s.add_unscored('drill', 1000000000, 'unaligned', 'early')
    res = build_results('sample', s, None, 12.5, 100.0)
    assert list(res)[:17] == ['run', 'score', 'reports', 'rmse', 'min_error', 'max_error',
                              'score_2d', 'rmse_2d', 'min_error_2d', 'max_error_2d',
                              'relative_rmse', 'mode', 'threshold', 'duration_s', 'length_m',
                              'alignment', 'reports_detail']
    assert list(res)[17:] == ['thresholds', 'duplicates', 'report_limit',
                              'length_reason']  # extensions after
    assert res['length_reason'] is None
    assert res['alignment'] == {'fiducials': [], 'T_darpa_map': None, 'rms_residual': None}
    detail = res['reports_detail']
    assert [d['time'] for d in detail] == [1.0, 2.0]        # stamp order
    assert list(detail[1]) == ['label', 'time', 'position', 'gt_index', 'error', 'error_2d',
                               'scored', 'status', 'reason']
    assert detail[1]['error'] == 5.0 and detail[1]['error_2d'] == 3.0
    path = tmp_path / 'out' / 'r.json'
    write_json_atomic(str(path), res)
    assert json.loads(path.read_text()) == res
    assert os.listdir(str(tmp_path / 'out')) == ['r.json']   # no temp file left behind


def test_table_rows():
    s = Scorer(GT)
    s.add_position('backpack', 1, (0.0, 3.0, 4.0))
    s.add_position('backpack', 2, (0.0, 7.0, 0.0))
    rows = table_rows(build_results('sr_B_route1', s, None, 1.0, 909.4), 'Odometry')
    assert rows[0] == ['sr_B_route1', '909', 'Odometry', '1/2', '%.2f' % math.sqrt((25 + 49) / 2),
                       '5.00', '7.00']
    assert rows[1][2:5] == ['Odometry.2D', '1/2', '%.2f' % math.sqrt((9 + 49) / 2)]
    text = format_table(rows)
    assert text.splitlines()[0].startswith('| Run ') and 'Odometry.2D' in text
    assert format_table(rows, 'csv').splitlines()[1].startswith('sr_B_route1,909,Odometry,1/2')
    assert r'sr\_B\_route1' in format_table(rows, 'latex')


@pytest.mark.parametrize('path, name', [('/x/sr_B_route1.bag.artifacts', 'sr_B_route1'),
                                        ('a.artifacts', 'a'), ('plain', 'plain')])
def test_run_name(path, name):
    assert run_name(path) == name


def test_report_budget_spends_one_per_report_of_any_status():
    s = Scorer(GT, report_limit=3)
    s.add_position('backpack', 1, (1.0, 0.0, 0.0))
    s.add_unscored('drill', 2, 'unaligned', 'early')
    s.add_position('robot_dog', 3, (0, 0, 0))               # unknown labels spend one too
    late = s.add_position('backpack', 4, (10.5, 0.0, 0.0))  # within 0.5 m, but over budget
    assert not late.scored and late.over_budget and 'report budget of 3' in late.reason
    assert not late.scored_2d
    summary = s.summary()
    assert summary['score'] == 1 and summary['reports'] == 4
    assert summary['rmse'] == pytest.approx(math.sqrt((1 + 0.25) / 2))  # still matched, still in RMSE
    assert s.by_threshold() == {'5': {'score': 1, 'score_2d': 1}}


def test_several_thresholds_in_one_run():
    s = Scorer(GT, thresholds=(2.5, 10))
    for t, x in enumerate((1.0, 2.0, 3.0, 6.0)):
        s.add_position('backpack', t, (0.0, x, 0.0))
    assert s.summary()['score'] == 3
    assert s.by_threshold() == {'2.5': {'score': 2, 'score_2d': 2}, '5': {'score': 3, 'score_2d': 3},
                                '10': {'score': 4, 'score_2d': 4}}
    u = Scorer(GT, mode='unique', thresholds=(2.5,))
    for t, x in enumerate((1.0, 2.0, 3.0)):
        u.add_position('backpack', t, (0.0, x, 0.0))
    assert u.by_threshold()['2.5']['score'] == 1 and u.summary()['duplicates'] == 2
    with pytest.raises(ValueError):
        Scorer(GT, thresholds=(0,))
    with pytest.raises(ValueError):
        Scorer(GT, report_limit=-1)


def test_timeseries_row_has_the_stats_up_to_its_report_only():
    s = Scorer(GT)
    a = s.add_position('backpack', 1, (1.0, 0.0, 0.0))
    s.add_position('backpack', 2, (3.0, 0.0, 0.0))   # decided in the same batch, later
    row = s.timeseries_row(a)
    assert row[2] == 1 and row[3] == 1.0 and row[5] == 1.0
    assert s.summary(upto=a)['reports'] == 1 and s.summary()['reports'] == 2
