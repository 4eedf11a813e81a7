"""Several robots in one run: the team's score with hand-computed expectations.

Every expectation below is worked out by hand from the positions given (3-4-5
triangles), never from the package's own output.
"""

import math

import numpy as np
import pytest

from subt_scoring.core.alignment import Alignment, AlignmentStep
from subt_scoring.core.config import ScoringConfig, robot_names, split_robots
from subt_scoring.errors import ConfigError
from subt_scoring.formats import CodedReport, SurveyedPoint
from subt_scoring.core.results import (TEAM_TABLE_COLUMNS, format_table, is_team, table_rows)
from subt_scoring.core.scoring import GroundTruth, Scorer
from subt_scoring.core.team import (RobotScoring, build_team_results, robot_config, team_score,
                                    team_timeseries_rows)

S = 1000000000
GT = GroundTruth([
    SurveyedPoint('backpack', (0.0, 0.0, 0.0)),     # 0
    SurveyedPoint('drill', (100.0, 0.0, 0.0)),      # 1
    SurveyedPoint('survivor', (0.0, 100.0, 0.0)),   # 2
])


def robot(*reports, mode='paper'):
    """A robot's results: (label, t seconds, darpa position or a status)."""
    s = Scorer(GT, mode=mode)
    for label, t, where in reports:
        if isinstance(where, str):
            s.add_unscored(label, int(t * S), where, 'because')
        else:
            s.add_position(label, int(t * S), where)
    return s.results


def test_two_robots_finding_the_same_artifact_count_once():
    a = robot(('backpack', 10, (3.0, 4.0, 0.0)))        # 5 m: scores
    b = robot(('backpack', 20, (0.0, 3.0, 4.0)))        # 5 m: would score alone
    team = team_score([('chinook', a), ('husky', b)], GT)
    s = team.scorer.summary()
    assert (s['score'], s['reports'], s['duplicates']) == (1, 2, 1)
    first, second = team.scorer.results
    assert (team.robots, first.scored, second.scored) == (['chinook', 'husky'], True, False)
    assert second.status == 'missed' and 'already found' in second.reason
    assert s['rmse'] == pytest.approx(5.0)   # both matched reports count in the RMSE
    # each robot alone scored it
    assert a[0].scored and b[0].scored
    assert team.contributions(['chinook', 'husky']) == {'chinook': 1, 'husky': 0}


def test_the_earlier_report_finds_it_whichever_robot_is_listed_first():
    a = robot(('backpack', 30, (1.0, 0.0, 0.0)))
    b = robot(('backpack', 20, (2.0, 0.0, 0.0)))
    team = team_score([('chinook', a), ('husky', b)], GT)
    assert team.robots == ['husky', 'chinook']
    assert [r.scored for r in team.scorer.results] == [True, False]
    assert [d['robot'] for d in team.detail()] == ['husky', 'chinook']
    assert [d['time'] for d in team.detail()] == [20.0, 30.0]


def test_equal_stamps_go_in_the_robots_order():
    a = robot(('backpack', 5, (1.0, 0.0, 0.0)))
    b = robot(('backpack', 5, (2.0, 0.0, 0.0)))
    assert team_score([('a', a), ('b', b)], GT).robots == ['a', 'b']
    assert team_score([('b', b), ('a', a)], GT).robots == ['b', 'a']


def test_the_report_budget_is_the_teams():
    # stamps 1 (a), 2 (b), 3 (a), 4 (b): a budget of 3 leaves b's second report over it,
    # although each robot made only two
    a = robot(('backpack', 1, (0.0, 0.0, 1.0)), ('drill', 3, (100.0, 0.0, 2.0)))
    b = robot(('survivor', 2, (0.0, 100.0, 3.0)), ('drill', 4, (100.0, 1.0, 0.0)))
    team = team_score([('a', a), ('b', b)], GT, report_limit=3)
    r = team.scorer.results
    assert [x.stamp_ns // S for x in r] == [1, 2, 3, 4]
    assert [x.scored for x in r] == [True, True, True, False]
    assert r[3].over_budget and 'over the report budget of 3' in r[3].reason
    assert team.scorer.summary()['score'] == 3
    # without a budget the drill is still found once: b's drill is a duplicate
    team = team_score([('a', a), ('b', b)], GT)
    assert [x.scored for x in team.scorer.results] == [True, True, True, False]
    assert team.scorer.results[3].duplicate


def test_reports_that_could_not_be_placed_spend_the_budget_and_keep_their_reason():
    a = robot(('backpack', 1, 'unaligned'), ('backpack', 2, (0.0, 0.0, 0.0)))
    b = robot(('drill', 1.5, 'no_transform'))
    unknown = Scorer(GT)
    unknown.add_unknown('robot_dog', int(3 * S))
    team = team_score([('a', a), ('b', b), ('c', unknown.results)], GT, report_limit=2)
    d = team.detail()
    assert [(x['robot'], x['status']) for x in d] == [
        ('a', 'unaligned'), ('b', 'no_transform'), ('a', 'missed'), ('c', 'unknown_label')]
    assert d[0]['reason'] == 'because' and 'over the report budget' in d[2]['reason']
    assert team.scorer.summary()['score'] == 0


def test_paper_mode_team_counts_every_report():
    a = robot(('backpack', 10, (3.0, 4.0, 0.0)))
    b = robot(('backpack', 20, (0.0, 3.0, 4.0)))
    assert team_score([('a', a), ('b', b)], GT, mode='paper').scorer.summary()['score'] == 2


def test_the_2d_score_is_unique_across_the_team_too():
    # XY 4 m from the backpack, 6 m up: missed in 3-D (7.2 m), found in 2-D, by both
    a = robot(('backpack', 1, (4.0, 0.0, 6.0)))
    b = robot(('backpack', 2, (0.0, 4.0, 6.0)))
    s = team_score([('a', a), ('b', b)], GT).scorer.summary()
    assert (s['score'], s['score_2d']) == (0, 1)
    assert s['rmse'] == pytest.approx(math.sqrt(52.0))


def test_team_timeseries_in_stamp_order_with_team_statistics():
    a = robot(('backpack', 2, (3.0, 4.0, 0.0)))
    b = robot(('drill', 1, (100.0, 1.0, 0.0)), ('drill', 3, 'no_transform'))
    rows = team_timeseries_rows(team_score([('a', a), ('b', b)], GT))
    assert [(r[0], r[1], r[2]) for r in rows] == [(1.0, 1.0, 1), (2.0, 5.0, 2)]
    assert rows[1][3] == pytest.approx(math.sqrt((1.0 + 25.0) / 2))
    assert rows[1][-1] is None


# ---------------------------------------------------------------- whole team results

def shift(dx):
    T = np.eye(4)
    T[0, 3] = dx
    return T


def coded(label, t, p, frame):
    return CodedReport(label, int(t * S), 0, 0, 'cam', (0, 0, 0), frame, p, line_number=int(t))


def robot_scoring(name, dx, reports, cfg):
    """A robot whose map is darpa shifted by dx (its one alignment step says so), its
    base at the origin of its map."""
    rcfg = robot_config(cfg, name, '/data/%s.artifacts' % name)
    r = RobotScoring(name, rcfg, GT, [coded(l, t, p, name + '/base') for l, t, p in reports])
    r.session.set_alignment_steps([AlignmentStep(1, 0, 'fiducial_1', True, '', Alignment(
        ['fiducial_1', 'fiducial_2', 'fiducial_3'], shift(dx), [0.0, 0.0, 0.0], 0.0), '')])
    r.session._fiducial_stamps = [0]  # the step is valid from t = 0
    for d in r.session.advance(100 * S, 0.0, lambda frame, stamp: (np.eye(4), ''), final=True):
        r.record(d)
    r.meter.positions = [np.zeros(3)]  # as if measured: 10 (1 + dx) m
    r.meter._length_m, r.meter.first_ns, r.meter.last_ns = 10.0 * (1 + dx), 0, 50 * S
    return r


def test_team_results_have_robot_rows_and_a_team_row():
    cfg = ScoringConfig(results='/tmp/team.json', mode='paper')
    # chinook's map is darpa + 1 in x: its backpack at map (2, 4, 0) is darpa (3, 4, 0),
    # 5 m; husky's is exact: its backpack (0, 0, 1) is 1 m off, its drill 2 m off
    chinook = robot_scoring('chinook', 1.0, [('backpack', 10, (2.0, 4.0, 0.0))], cfg)
    husky = robot_scoring('husky', 0.0, [('backpack', 20, (0.0, 0.0, 1.0)),
                                         ('drill', 30, (98.0, 0.0, 0.0))], cfg)
    res = build_team_results('sr_team', [chinook, husky], report_limit=40)
    assert is_team(res)
    assert (res['score'], res['reports'], res['duplicates'], res['mode']) == (2, 3, 1, 'unique')
    assert res['rmse'] == pytest.approx(math.sqrt((25.0 + 1.0 + 4.0) / 3))
    assert res['length_m'] == pytest.approx(20.0 + 10.0) and res['duration_s'] == 50.0
    assert res['relative_rmse'] is None and res['report_limit'] == 40
    assert [d['robot'] for d in res['reports_detail']] == ['chinook', 'husky', 'husky']
    assert [d['scored'] for d in res['reports_detail']] == [True, False, True]
    assert res['team']['contributed'] == {'chinook': 1, 'husky': 1}
    assert list(res['robots']) == ['chinook', 'husky']
    h = res['robots']['husky']
    # each robot's own row: paper mode, its own reports (husky found its backpack too)
    assert (h['score'], h['reports'], h['robot'], h['mode']) == (2, 2, 'husky', 'paper')
    assert h['artifacts'] == '/data/husky.artifacts'
    assert {d['robot'] for d in h['reports_detail']} == {'husky'}
    assert h['alignment']['T_darpa_map'][0][3] == 0.0
    assert res['alignment']['chinook']['T_darpa_map'][0][3] == 1.0
    assert res['final']['score'] == 2 and res['final']['reports'] == 3
    rows = table_rows(res, 'Odometry')
    assert [r[:4] for r in rows] == [
        ['sr_team', 'chinook', '20', 'Odometry'], ['sr_team', 'chinook', '20', 'Odometry.2D'],
        ['sr_team', 'husky', '10', 'Odometry'], ['sr_team', 'husky', '10', 'Odometry.2D'],
        ['sr_team', 'team', '30', 'Odometry'], ['sr_team', 'team', '30', 'Odometry.2D']]
    assert [r[4] for r in rows[::2]] == ['1/1', '2/2', '2/3']
    text = format_table(rows)
    assert text.splitlines()[0].split('|')[2].strip() == 'Robot'
    assert len(TEAM_TABLE_COLUMNS) == len(rows[0])


def test_a_single_robots_rows_keep_their_shape():
    s = Scorer(GT)
    s.add_position('backpack', S, (3.0, 4.0, 0.0))
    from subt_scoring.core.results import build_results
    res = build_results('one', s, None, 1.0, 2.0)
    assert not is_team(res)
    assert [len(r) for r in table_rows(res, 'SLAM')] == [7, 7]
    assert [r[1] for r in table_rows(res, 'SLAM', robot_column=True)] == ['-', '-']


# ---------------------------------------------------------------- configuration

def test_robot_specs():
    assert split_robots('chinook  husky:/a/b.artifacts') == ['chinook', 'husky:/a/b.artifacts']
    assert split_robots(['chinook', 'husky']) == ['chinook', 'husky']
    assert robot_names('chinook husky:/x') == ['chinook', 'husky']


def test_team_configuration_is_validated_as_a_whole(tmp_path):
    gt = tmp_path / 'gt.txt'
    gt.write_text('backpack 0 0 0\n')
    a = tmp_path / 'a.artifacts'
    a.write_text('')
    base = dict(ground_truth=str(gt), fiducials=str(gt), results=str(tmp_path / 'r.json'))
    cfg = ScoringConfig(robots='chinook husky', artifacts_pattern=str(tmp_path / '{robot}.artifacts'),
                        **base)
    (tmp_path / 'chinook.artifacts').write_text('')
    with pytest.raises(ConfigError) as e:
        cfg.validate()
    assert 'husky.artifacts: no such file (the coded artifacts of robot husky)' in str(e.value)
    assert 'robot chinook' not in str(e.value)
    (tmp_path / 'husky.artifacts').write_text('')
    assert cfg.validate().robot_artifacts() == [('chinook', str(tmp_path / 'chinook.artifacts')),
                                                ('husky', str(tmp_path / 'husky.artifacts'))]
    for robots, says in (('chinook', 'two or more robots'),
                         ('chinook chinook:%s' % a, 'chinook is given more than once'),
                         ('chinook:%s bad/name:%s' % (a, a), "'bad/name' is not a robot name"),
                         ('a:%s b' % a, 'b has no coded-artifacts file')):
        with pytest.raises(ConfigError, match=says):
            ScoringConfig(robots=robots, **base).validate()
    with pytest.raises(ConfigError, match='one coded-artifacts file per robot'):
        ScoringConfig(robots='a:%s b:%s' % (a, a), artifacts=str(a), **base).validate()
    with pytest.raises(ConfigError, match="team_mode: 'darpa'"):
        ScoringConfig(robots='a:%s b:%s' % (a, a), team_mode='darpa', **base).validate()


def test_robot_config_takes_the_robots_frames_and_no_budget():
    cfg = ScoringConfig(results='/r/run.json', report_limit=40, mode='unique')
    r = robot_config(cfg, 'husky', '/a/husky.artifacts')
    assert (r.map_frame, r.report_frame, r.length_frame) == ('husky/map', 'husky/base', 'husky/odom')
    assert (r.report_limit, r.mode, r.artifacts) == (0, 'unique', '/a/husky.artifacts')
    assert r.derived_rmse_file() == '/r/run.husky.rmse.txt'
    assert not r.is_team
