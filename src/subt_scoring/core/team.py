"""Several robots in one run: a row per robot and the team's row (DARPA rules).

Each robot is scored on its own (`RobotScoring`): its coded reports, its map frame
(`<robot>/map`) aligned to darpa on its own fiducial sightings by its own frame aligner,
its reports placed with its own TF, its run length measured in its own odometry. Its
row is exactly what scoring that robot alone would give (its `mode`, its threshold),
except that the report budget is the team's, not the robot's.

The team's row (`team_score`) takes every robot's decided reports together in stamp
order (equal stamps: the robots' order, then each robot's own order, so the answer does
not depend on which robot's TF arrived first) and scores them with one `Scorer`:

- `unique` mode by default (DARPA's rule): a surveyed artifact found by two robots
  counts once, the later report is `missed` with "already found";
- the report budget (`report_limit`, 40 in the Tunnel Circuit) is the team's: every
  report of any robot spends one, and reports past it are not scored;
- RMSE, min and max over every matched report of every robot;
- the team's length is the sum of the robots' lengths, its duration the longest one.

The relative metric (the best rigid fit of one map to the survey without fiducials)
is per robot: the robots' maps are different frames, so the team has none.
"""

import dataclasses
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

from .config import ScoringConfig
from ..formats import CodedReport
from .results import SUMMARY_KEYS, alignment_json, build_results, run_name
from .scoring import UNKNOWN_LABEL, GroundTruth, ReportResult, Scorer
from .session import Decision, RunMeter, ScoringSession

TEAM = 'team'


class RobotScoring:
    """One robot of a run: its session, its scorer, its run meter and relative metric.

    `cfg` is the robot's own configuration (`ScoringConfig.for_robot`): its artifacts,
    map frame, report and length frames, and its scorer's rules.
    """

    def __init__(self, name, cfg: ScoringConfig, ground_truth: GroundTruth,
                 reports: Sequence[CodedReport], scorer: Optional[Scorer] = None):
        self.name = name
        self.cfg = cfg
        self.ground_truth = ground_truth
        self.scorer = scorer if scorer is not None else cfg.scorer(ground_truth)
        self.session = ScoringSession(self.scorer, reports, cfg.map_frame,
                                      cfg.use_optical_frame_report, cfg.tf_timeout,
                                      cfg.tf_wall_timeout)
        self.meter = RunMeter(cfg.length_sample_period * 1e9, cfg.tf_timeout * 1e9,
                              cfg.report_frame, cfg.length_frame)
        self.relative = None  # the relative metric over the reports so far

    @property
    def relative_rmse(self):
        return None if self.relative is None else self.relative.rmse

    def record(self, decision: Decision):
        """Book a decided line: updates the relative metric when it was placed, and
        returns its time-series row when it was matched (else None)."""
        if decision.result is None:
            return None
        if decision.position_map is not None:
            self.relative = self.session.relative(self.relative, upto=decision.report)
        if decision.result.matched:
            return self.scorer.timeseries_row(decision.result, self.relative_rmse)
        return None

    def final(self, alignment=None, lookup=None) -> Scorer:
        """The final timeline's scorer: every decided report rescored with `alignment`
        (default: the latest one, from all fiducials) and optionally another `lookup`."""
        if alignment is None:
            alignment = self.session.latest_alignment()
        return self.session.rescore(self.cfg.scorer(self.ground_truth), alignment, lookup)

    def results(self, run, alignment=None, final: Optional[Scorer] = None, tf=None):
        """The robot's results dictionary (the single-robot contract) with `final`;
        `tf`: the TF source's own keys (see `results.build_results`)."""
        latest = self.session.latest_alignment()
        alignment = latest if alignment is None else alignment
        if final is None:
            final = self.final(alignment)
        return build_results(run, self.scorer, latest, self.meter.duration_s,
                             self.meter.length_m, self.relative_rmse,
                             final=(final, alignment, self.relative_rmse),
                             length_reason=self.meter.length_reason, tf=tf)


class TeamScore:
    """The team's scorer and, for each of its results, the robot that made the report."""

    def __init__(self, scorer: Scorer, robots: Sequence[str]):
        self.scorer = scorer
        self.robots = list(robots)

    def detail(self):
        """The team's `reports_detail`: every report in stamp order, with `robot`."""
        out = []
        for robot, r in sorted(zip(self.robots, self.scorer.results),
                               key=lambda e: e[1].stamp_ns):
            d = r.to_json()
            d['robot'] = robot
            out.append(d)
        return out

    def results_of(self, robot):
        """The team's verdicts on one robot's reports, in the team's order."""
        return [r for name, r in zip(self.robots, self.scorer.results) if name == robot]

    def contributions(self, names: Sequence[str]):
        """{robot: how many of the team's scored reports it made}, for every robot."""
        out = {name: 0 for name in names}
        for robot, r in zip(self.robots, self.scorer.results):
            if r.scored:
                out[robot] = out.get(robot, 0) + 1
        return out


def team_score(robot_results: Sequence[Tuple[str, Sequence[ReportResult]]],
               ground_truth: GroundTruth, threshold=5.0, mode='unique', report_limit=0,
               thresholds=()) -> TeamScore:
    """Score every robot's decided reports as one team.

    `robot_results`: (robot name, its results in its own decision order) for each robot,
    in the robots' order. Each report keeps its darpa position (or its status and reason
    when it was not placed); the team's verdicts come from one Scorer fed in stamp order.
    """
    entries = []
    for index, (robot, results) in enumerate(robot_results):
        for order, r in enumerate(results):
            entries.append((r.stamp_ns, index, order, robot, r))
    entries.sort(key=lambda e: e[:3])
    scorer = Scorer(ground_truth, threshold, mode, report_limit, thresholds)
    for _, _, _, _, r in entries:
        if r.position is not None:
            scorer.add_position(r.label, r.stamp_ns, r.position)
        elif r.status == UNKNOWN_LABEL:
            scorer.add_unknown(r.label, r.stamp_ns)
        else:
            scorer.add_unscored(r.label, r.stamp_ns, r.status, r.reason)
    return TeamScore(scorer, [e[3] for e in entries])


def _team_timeline(team: TeamScore, alignments: Dict[str, object]):
    summary = team.scorer.summary()
    out = {key: summary[key] for key in SUMMARY_KEYS}
    out['relative_rmse'] = None
    out['alignment'] = {name: alignment_json(a) for name, a in alignments.items()}
    out['thresholds'] = team.scorer.by_threshold()
    out['reports_detail'] = team.detail()
    return out


def build_team_results(run, robots: Sequence[RobotScoring], threshold=5.0, team_mode='unique',
                       report_limit=0, thresholds=(), robot_results=None, finals=None, tf=None):
    """The team's results dictionary.

    The top level has the single-robot contract's summary keys for the team (`mode` is
    the team's, `relative_rmse` null, `alignment` one block per robot, every
    `reports_detail` entry with its `robot`), then `thresholds`, `duplicates`,
    `report_limit`, `team` (robots, mode, budget, each robot's share of the score),
    `robots` (each robot's own results, the single-robot contract plus `robot` and
    `artifacts`) and `final` (the team's final timeline, from the robots' finals).

    `robot_results`: {name: results dict} already built (else built here);
    `finals`: {name: final Scorer} already computed (else computed here); `tf`: the TF
    source's own keys (`tf_repeated`, `tf_dropped`, ...), added after `length_reason`.
    """
    names = [r.name for r in robots]
    gt = robots[0].ground_truth
    finals = finals or {r.name: r.final() for r in robots}
    blocks = {}
    for r in robots:
        block = (robot_results or {}).get(r.name) or r.results(run, final=finals[r.name])
        block = dict(block, robot=r.name, artifacts=r.cfg.artifacts)
        for key in ('reports_detail',):
            block[key] = [dict(d, robot=r.name) for d in block[key]]
        if 'final' in block:
            block['final'] = dict(block['final'], reports_detail=[
                dict(d, robot=r.name) for d in block['final']['reports_detail']])
        blocks[r.name] = block
    team = team_score([(r.name, r.scorer.results) for r in robots], gt, threshold, team_mode,
                      report_limit, thresholds)
    final_team = team_score([(r.name, finals[r.name].results) for r in robots], gt, threshold,
                            team_mode, report_limit, thresholds)
    causal = _team_timeline(team, {r.name: r.session.latest_alignment() for r in robots})
    out = {'run': run}
    for key in SUMMARY_KEYS:
        out[key] = causal[key]
    out['relative_rmse'] = None
    out['mode'] = team_mode
    out['threshold'] = float(threshold)
    out['duration_s'] = max(float(r.meter.duration_s) for r in robots)
    unmeasured = [r for r in robots if r.meter.length_m is None]
    out['length_m'] = None if unmeasured else sum(float(r.meter.length_m) for r in robots)
    out['alignment'] = causal['alignment']
    out['reports_detail'] = causal['reports_detail']
    out['thresholds'] = causal['thresholds']
    out['duplicates'] = team.scorer.summary()['duplicates']
    out['report_limit'] = int(report_limit) or None
    out['length_reason'] = '; '.join('%s: %s' % (r.name, r.meter.length_reason)
                                     for r in unmeasured) or None
    out.update(tf or {})
    out['team'] = {'robots': names, 'mode': team_mode, 'report_limit': int(report_limit) or None,
                   'contributed': team.contributions(names)}
    out['robots'] = blocks
    out['final'] = _team_timeline(final_team, {name: None for name in names})
    out['final']['alignment'] = {name: blocks[name]['final']['alignment'] for name in names}
    return out


def team_timeseries_rows(team: TeamScore):
    """The team's time series: one row per matched report in stamp order, with the
    team's statistics up to it (no relative metric: the robots' maps differ)."""
    rows = []
    for r in sorted(team.scorer.results, key=lambda r: r.stamp_ns):
        if r.matched:
            rows.append(team.scorer.timeseries_row(r, None))
    return rows


def team_run_name(cfg: ScoringConfig):
    """The team run's name: `cfg.run`, else the first robot's artifacts file name
    without `.<robot>` (`sr_team` for `sr_team.chinook.artifacts`)."""
    if cfg.run:
        return cfg.run
    name, path = cfg.robot_artifacts()[0]
    run = run_name(path)
    return run[:-len(name) - 1] if run.endswith('.' + name) else run


def robot_config(cfg: ScoringConfig, name, artifacts) -> ScoringConfig:
    """A robot's own configuration in a team run: its artifacts, `<name>/map`,
    `<name>/base`, `<name>/odom`, no budget of its own (the team has it), and its own
    time series `<results>.<name>.rmse.txt`."""
    base = cfg.results[:-5] if cfg.results.endswith('.json') else cfg.results
    return dataclasses.replace(cfg, artifacts=artifacts, map_frame=name + '/map',
                               odom_frame=name + '/odom', base_frame=name + '/base',
                               report_frame=name + '/base', length_frame=name + '/odom',
                               report_limit=0, rmse_file='%s.%s.rmse.txt' % (base, name),
                               robots=[], problems=[])
