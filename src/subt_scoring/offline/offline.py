"""Offline scoring: a recorded run scored in seconds, with the scoring node's semantics.

Where `score.launch` plays a bag through `tf_filter`, `frame_aligner` and
`scoring_node`, this reads the bag's TF straight into a tf2 buffer
(`tf_source.read_bags`) or takes a TUM trajectory, and then does what the nodes do:

- the aligner's steps (`aligner_steps`): the fiducial lines in (stamp, file line)
  order, each placed in the map frame with TF at its own stamp, the latest sighting
  of each fiducial kept, one step after every observation, valid from three distinct
  fiducials on, fitted with `alignment.align_fiducials` (the node's C++ Umeyama);
- the reports: `session.ScoringSession` given every step, then one final `advance`
  past the end of the run, which is the node's verdict once the bag has ended; their
  lookups refuse TF gaps wider than `max_tf_gap`, as the node's (`tf_gaps`);
- the run's duration and length: `session.RunMeter` on the node's grid (from the
  bag's first message time, every `length_sample_period`, the report frame in the
  length frame);
- the results: `results.build_results`, the time series and Table I, as the node.

Only what playback adds is missing: waiting. An observation or report is decided
with all the TF the run has, which is what the nodes reach after waiting for it.
As in playback, fiducial lines stamped after the run's last message are never
processed, and one whose TF is missing within `tf_timeout` of the end stops the
aligner there (the node would still be waiting for it when the bag ends).
"""

import csv
import io
import logging
import os
import sys
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence

import numpy as np

from . import provenance
from ..core.alignment import AlignmentStep, align_fiducials
from ..atomic import write_text_atomic
from ..core.config import ScoringConfig, default_strip_frames, frame_problem
from ..errors import AlignmentError, ConfigError, SubtScoringError
from ..formats import (CodedReport, fiducial_id, format_stamp, read_coded_artifacts,
                       read_fiducials, read_ground_truth, timeseries_text)
from ..core.geometry import apply_transform
from ..core.results import (build_results, format_table, path_rows, run_name, table_rows,
                            with_map_columns, write_json_atomic)
from ..core.scoring import GroundTruth, Scorer
from ..core.session import Decision, report_point
from ..core.team import (RobotScoring, build_team_results, robot_config, team_run_name, team_score,
                         team_timeseries_rows)
from ..core.tf_gaps import gap_checked
from ..core.tf_rules import invalid_text, repeat_text
from .tf_source import Progress, format_tum_line, read_bags, read_path, read_tum

log = logging.getLogger(__name__)

MIN_FIDUCIALS = 3  # the aligner's ~min_fiducials default
PATH_PERIOD_S = 1.0  # the results' path_darpa sample period: scoring_node's ~path_period
CSV_COLUMNS = ('label', 'time', 'status', 'scored', 'x', 'y', 'z', 'gt_index', 'error',
               'error_2d', 'reason')


@dataclass
class TfOptions:
    """Where the TF of a run comes from.

    `bags`: the recorded run (its `strip` frames removed, as tf_filter does);
    `slam_bags`: a recorded SLAM output, used as it is; `trajectory`: a TUM file of
    the report frame in the map frame, instead of any bag. `odom_only` adds the
    identity map -> the configuration's odom_frame. `strip` defaults to
    `config.default_strip_frames(map_frame, odom_frame)`: [map_frame, <robot>/map].
    """
    bags: Sequence[str] = ()
    slam_bags: Sequence[str] = ()
    trajectory: Optional[str] = None
    robot: str = 'chinook'
    odom_only: bool = False
    strip: Optional[Sequence[str]] = None
    posterior: Optional[str] = None        # TUM file: the SLAM's final trajectory of the report frame
    posterior_topic: Optional[str] = None  # or a nav_msgs/Path topic in the bags (last message)

    def strip_frames(self, map_frame, odom_frame):
        if self.strip is not None:
            return list(self.strip)
        return default_strip_frames(map_frame, odom_frame)

    def identity(self, map_frame, odom_frame):
        """(map_frame, odom_frame): the odometry-only identity, or None."""
        return (map_frame, odom_frame) if self.odom_only else None

    def problems(self):
        out = []
        if self.trajectory:
            if self.bags or self.slam_bags:
                out.append('--trajectory replaces the bags\' TF: give it without --bag/--slam-bag')
            if self.odom_only:
                out.append('--odom-only needs bag odometry, not a --trajectory')
        elif not self.bags and not self.slam_bags:
            out.append('no TF source: give --bag (and --slam-bag) or --trajectory')
        seen = {}
        for option, path in ([('--bag', b) for b in self.bags]
                             + [('--slam-bag', b) for b in self.slam_bags]):
            key = os.path.realpath(path) if path else path
            if key in seen:
                # tf2 would print a TF_REPEATED_DATA line for every transform read again
                out.append('%s %s: the same bag as %s %s; give each bag once'
                           % (option, path, seen[key][0], seen[key][1]))
            else:
                seen[key] = (option, path)
        if self.odom_only and self.slam_bags:
            out.append('--odom-only stands in for SLAM: it contradicts --slam-bag')
        if self.posterior and self.posterior_topic:
            out.append('--posterior and --posterior-topic both give the final trajectory: '
                       'choose one')
        if self.posterior_topic and not (self.bags or self.slam_bags):
            out.append('--posterior-topic reads the bags: give --bag or --slam-bag')
        if frame_problem('robot', self.robot):
            out.append('robot: %r is not a frame prefix' % self.robot)
        return out


@dataclass
class AlignerOptions:
    """The frame aligner's fit options (its ~initialize_flat, ~yaw_only, ~reject_outliers)."""
    initialize_flat: bool = False
    yaw_only: bool = False
    reject_outliers: float = 0.0   # m; 0: never

    def problems(self):
        out = []
        if self.initialize_flat and self.yaw_only:
            out.append('--initialize-flat and --yaw-only exclude each other (yaw_only is the '
                       'exact 4-DoF fit, initialize_flat zeroes roll and pitch of the full fit)')
        if not (self.reject_outliers >= 0 and self.reject_outliers < float('inf')):
            out.append('reject_outliers: must be a finite number >= 0 m, got %r'
                       % self.reject_outliers)
        return out


def check_options(cfg: ScoringConfig, tf: TfOptions, aligner: Optional[AlignerOptions] = None):
    """Raise ConfigError naming every problem of the configuration and the options."""
    problems = tf.problems() + (aligner.problems() if aligner else [])
    try:
        cfg.validate()
    except ConfigError as e:
        problems.insert(0, str(e))
    if problems:
        raise ConfigError('; '.join(problems))


def default_results_path(tf: TfOptions, cwd=None):
    """`$PWD/results/<bag name>.json`, as score.launch names it."""
    source = (list(tf.bags) + list(tf.slam_bags) + [tf.trajectory or 'run'])[0]
    name = os.path.basename(source.rstrip('/')) or 'run'
    for suffix in ('.bag', '.mcap', '.db3', '.tum', '.txt'):
        if name.endswith(suffix):
            name = name[:-len(suffix)]
            break
    return os.path.join(cwd or os.getcwd(), 'results', name + '.json')


def load_tf(cfg: ScoringConfig, tf: TfOptions, progress: Optional[Progress] = None):
    """The run's TF source: a `tf_source.BagTf` or a `tf_source.TumTrajectory`."""
    if tf.trajectory:
        return read_tum(tf.trajectory, cfg.report_frame, cfg.map_frame)
    return read_bags(tf.bags, tf.slam_bags, tf.strip_frames(cfg.map_frame, cfg.odom_frame),
                     tf.identity(cfg.map_frame, cfg.odom_frame), cfg.tf_cache_time, progress)


def load_posterior(cfg: ScoringConfig, tf: TfOptions):
    """The SLAM's final trajectory of the report frame in the map frame, or None."""
    if tf.posterior:
        return read_tum(tf.posterior, cfg.report_frame, cfg.map_frame)
    if tf.posterior_topic:
        path = read_path(list(tf.bags) + list(tf.slam_bags), tf.posterior_topic, cfg.report_frame)
        if path.parent_frame != cfg.map_frame:
            raise SubtScoringError('%s: the path is in %s, not in the map frame %s'
                                   % (path.path, path.parent_frame, cfg.map_frame))
        return path
    return None


def _stamp_text(stamp_ns):
    return '%d.%09d' % (stamp_ns // 1000000000, stamp_ns % 1000000000)


def aligner_steps(reports: Sequence[CodedReport], surveyed: Dict[str, Sequence[float]],
                  lookup, map_frame='map', fiducials_path='the fiducials file',
                  aligner: Optional[AlignerOptions] = None, use_optical_frame_report=False,
                  horizon_ns=None, tf_timeout_ns=None,
                  min_fiducials=MIN_FIDUCIALS, edge_lookup=None) -> List[AlignmentStep]:
    """The frame aligner's history for these coded lines, as the node publishes it.

    `surveyed`: fiducial label -> darpa position, in the fiducials file's order.
    `lookup(frame, stamp_ns) -> (T_map_frame or None, error)`. Observations stamped
    after `horizon_ns` (the run's end) are never processed; with `tf_timeout_ns`, an
    observation without TF within that much of the horizon stops the history there.
    `edge_lookup`: the same with the edge rule, tried when `lookup` cannot place an
    observation TF has passed (the node's aligner tries it once TF is `tf_timeout` past).
    """
    aligner = aligner or AlignerOptions()
    observations = sorted((r for r in reports if r.is_fiducial),
                          key=lambda r: (r.stamp_ns, r.line_number))
    surveyed_names = ', '.join(surveyed)
    sightings: Dict[str, np.ndarray] = {}
    steps: List[AlignmentStep] = []
    for obs in observations:
        if horizon_ns is not None and obs.stamp_ns > horizon_ns:
            break
        used, why = False, ''
        if obs.label not in surveyed:
            why = '%s is not in the fiducials file %s (surveyed: %s)' % (
                obs.label, fiducials_path, surveyed_names)
        else:
            frame, point = report_point(obs, use_optical_frame_report)
            T, error = lookup(frame, obs.stamp_ns)
            if T is None:
                if (horizon_ns is not None and tf_timeout_ns is not None
                        and horizon_ns - obs.stamp_ns <= tf_timeout_ns):
                    log.warning('%s at t=%s: no TF by the end of the run; the aligner stops '
                                'there as the node would', obs.label, format_stamp(obs.stamp_ns))
                    break
                if edge_lookup is not None:
                    T = edge_lookup(frame, obs.stamp_ns)[0]
            if T is None:
                why = 'no transform from %s to %s at stamp %s: %s' % (
                    frame, map_frame, _stamp_text(obs.stamp_ns), error or 'no data')
            else:
                sightings[obs.label] = apply_transform(T, point)
                used = True
        if not used:
            log.info('aligner step %d: %s (line %d) not used: %s', len(steps) + 1,
                     obs.label, obs.line_number, why)
        held = sorted(sightings, key=fiducial_id)
        alignment, reason = None, ''
        if len(held) < min_fiducials:
            reason = 'holding %d of the %d fiducials needed (~min_fiducials)' % (
                len(held), min_fiducials)
            if held:
                reason += ': ' + ', '.join(held)
        else:
            try:
                alignment = align_fiducials(sightings, surveyed, aligner.initialize_flat,
                                            aligner.yaw_only, aligner.reject_outliers)
            except AlignmentError as e:
                reason = str(e)
        steps.append(AlignmentStep(len(steps) + 1, obs.stamp_ns, obs.label, used, why,
                                   alignment, reason))
    return steps


def bag_aligner_steps(reports, surveyed, source, map_frame, fiducials_path, aligner=None,
                      use_optical_frame_report=False, tf_timeout_s=5.0) -> List[AlignmentStep]:
    """`aligner_steps` over a bag's TF (`source`, a BagTf) as playback would reach them:
    up to the run's last message, an observation without TF within `tf_timeout_s` of it
    stopping the aligner there, and the edge rule tried for the rest."""
    return aligner_steps(reports, surveyed, source.lookup(map_frame), map_frame, fiducials_path,
                         aligner, use_optical_frame_report, horizon_ns=source.last_ns,
                         tf_timeout_ns=int(tf_timeout_s * 1e9),
                         edge_lookup=source.lookup(map_frame, at_edge=True))


@dataclass
class OfflineRun:
    """Everything one offline scoring produced; `results` is the JSON contract."""
    cfg: ScoringConfig
    results: dict
    steps: List[AlignmentStep]
    decisions: List[Decision]
    scorer: Scorer
    timeseries: List[list] = field(default_factory=list)
    source: object = None
    seconds: Dict[str, float] = field(default_factory=dict)
    # a team run: (RobotScoring, its time series) per robot, and the team's score
    robots: List[tuple] = field(default_factory=list)
    team: object = None

    def table(self, fmt='markdown'):
        return format_table(with_map_columns(
            [(self.results, table_rows(self.results, self.cfg.algorithm))]), fmt)


def _score_robot(cfg: ScoringConfig, tf: TfOptions, aligner: AlignerOptions, source, gaps,
                 ground_truth: GroundTruth, surveyed, reports, name=''):
    """One robot's pass over a loaded run, as its frame_aligner and its share of the
    scoring node would make it: (RobotScoring, aligner steps, decisions, time series).
    `gaps` is the run's `source.gaps()`, made once for all robots."""
    map_lookup = source.lookup(cfg.map_frame)
    edge_lookup = source.lookup(cfg.map_frame, at_edge=True)
    is_bag = not tf.trajectory
    if is_bag and not source.has_frame(cfg.map_frame):
        log.warning('no %s frame in the TF read (after stripping %s): nothing can be placed; '
                    'give --odom-only or a --slam-bag with %s', cfg.map_frame,
                    ', '.join(tf.strip_frames(cfg.map_frame, cfg.odom_frame)), cfg.map_frame)
    steps = aligner_steps(reports, surveyed, map_lookup, cfg.map_frame, cfg.fiducials,
                          aligner, cfg.use_optical_frame_report,
                          horizon_ns=source.last_ns if is_bag else None,
                          tf_timeout_ns=int(cfg.tf_timeout * 1e9) if is_bag else None,
                          edge_lookup=edge_lookup)
    robot = RobotScoring(name, cfg, ground_truth, reports)
    robot.session.set_alignment_steps(steps, len(steps))
    end_ns = max([source.last_ns] + [r.stamp_ns for r in reports])
    # reports are not placed across TF gaps (tf_gaps.py); the aligner's fiducials, as
    # frame_aligner places them, are
    report_lookup = gap_checked(map_lookup, gaps, cfg.map_frame, cfg.max_tf_gap)
    decisions = robot.session.advance(
        end_ns + int(cfg.tf_timeout * 1e9) + 1, time.time(), report_lookup, final=True,
        edge_lookup=gap_checked(edge_lookup, gaps, cfg.map_frame, cfg.max_tf_gap))
    # The node writes a time-series row as each report is decided, with the statistics
    # and the relative metric up to it; the same rows here, decided all at once.
    timeseries = []
    for d in decisions:
        if d.result is not None:
            _log_decision(d)
        elif d.reason:
            log.info('fiducial %s not placed: %s', d.report.label, d.reason)
        row = robot.record(d)
        if row is not None:
            timeseries.append(row)
    length_frame = cfg.map_frame if tf.trajectory else cfg.length_frame
    length_lookup = source.position_lookup(length_frame, cfg.report_frame)
    robot.meter.length_frame = length_frame
    robot.meter.advance(source.first_ns, length_lookup)
    robot.meter.advance(source.last_ns, length_lookup)
    if robot.meter.length_m is None:
        log.warning('%srun length unknown: %s', name + ': ' if name else '',
                    robot.meter.length_reason)
    return robot, steps, decisions, timeseries


def score(cfg: ScoringConfig, tf: TfOptions, aligner: Optional[AlignerOptions] = None,
          progress: Optional[Progress] = None, source=None) -> OfflineRun:
    """Score a recorded run; raises the package's errors on bad input.

    `source` (a BagTf or TumTrajectory already loaded) skips reading TF again. A team
    configuration (`cfg.robots`) is scored by `score_team`.
    """
    aligner = aligner or AlignerOptions()
    if cfg.is_team:
        return score_team(cfg, tf, aligner, progress, source)
    check_options(cfg, tf, aligner)
    t0 = time.perf_counter()
    ground_truth = GroundTruth(read_ground_truth(cfg.ground_truth))
    surveyed = {p.label: p.position for p in read_fiducials(cfg.fiducials)}
    reports = read_coded_artifacts(cfg.artifacts)
    t1 = time.perf_counter()
    if source is None:
        source = load_tf(cfg, tf, progress)
    t2 = time.perf_counter()
    if source.first_ns is None:
        raise SubtScoringError('%s: no TF message read' % ', '.join(tf.bags or tf.slam_bags))
    robot, steps, decisions, timeseries = _score_robot(cfg, tf, aligner, source, source.gaps(),
                                                       ground_truth, surveyed, reports)
    t3 = time.perf_counter()

    run = cfg.run or run_name(cfg.artifacts)
    alignment = robot.session.latest_alignment()
    posterior = load_posterior(cfg, tf)
    if posterior is None:
        final = robot.session.rescore(cfg.scorer(ground_truth), alignment)
    else:
        # the final timeline with the SLAM's final trajectory: fiducials and reports
        # placed with it, the alignment from all fiducials placed so
        post_lookup = posterior.lookup(cfg.map_frame, at_edge=True)  # all of it is final
        post_steps = aligner_steps(reports, surveyed, post_lookup, cfg.map_frame, cfg.fiducials,
                                   aligner, cfg.use_optical_frame_report)
        alignment = next((s.alignment for s in reversed(post_steps) if s.alignment), None)
        final = robot.session.rescore(cfg.scorer(ground_truth), alignment, post_lookup)
    relative_rmse = robot.relative_rmse
    results = build_results(run, robot.scorer, alignment, robot.meter.duration_s,
                            robot.meter.length_m, relative_rmse,
                            final=(final, alignment, relative_rmse),
                            length_reason=robot.meter.length_reason, tf=tf_report(source))
    results['path_darpa'] = darpa_path(source, cfg.map_frame, cfg.report_frame,
                                       robot.session.latest_alignment())
    t4 = time.perf_counter()
    return OfflineRun(cfg, results, steps, decisions, robot.scorer, timeseries, source,
                      {'inputs': t1 - t0, 'tf': t2 - t1, 'score': t3 - t2, 'results': t4 - t3})


def darpa_path(source, map_frame, frame, alignment, period_s=PATH_PERIOD_S):
    """The results' `path_darpa` (`results.path_rows`): `frame` in darpa every `period_s`
    of the run, from TF and the run's latest (causal) alignment, as the scoring node
    samples the path it shows in rviz (`~path_period`, 1 s). Samples TF cannot place are
    left out; [] without an alignment."""
    if alignment is None or source.first_ns is None:
        return []
    lookup = source.position_lookup(map_frame, frame)
    samples = []
    for stamp in range(source.first_ns, source.last_ns + 1, int(period_s * 1e9)):
        T, _ = lookup(stamp)
        if T is not None:
            samples.append((stamp, T[:3, 3]))
    return path_rows(samples, alignment.T_darpa_map)


def tf_report(source):
    """The results' keys on the TF read (`tf_repeated`, `tf_invalid`, `tf_dropped`:
    offline every message is read), and one warning line per link whose stamps repeated
    or whose samples tf2 refuses."""
    repeated, invalid = source.repeated_stamps, source.invalid_transforms
    for link, count in repeated.items():
        log.warning(repeat_text(link, count))
    for link, count in invalid.items():
        log.warning(invalid_text(link, count))
    return {'tf_repeated': repeated, 'tf_invalid': invalid, 'tf_dropped': False}


def team_tf_problems(tf: TfOptions):
    out = []
    if tf.trajectory:
        out.append('a team run reads its robots\' TF from bags, not from a --trajectory')
    if tf.posterior or tf.posterior_topic:
        out.append('--posterior/--posterior-topic give one robot\'s final trajectory: not '
                   'for a team run')
    return out


def score_team(cfg: ScoringConfig, tf: TfOptions, aligner: Optional[AlignerOptions] = None,
               progress: Optional[Progress] = None, source=None) -> OfflineRun:
    """Score a team run (`cfg.robots`): every robot as `score` would score it alone on
    its own frames (`team.robot_config`), then the team's row (`team.build_team_results`).

    The bags' `map` and every `<robot>/map` are stripped, as the launch's tf_filter does;
    `tf.odom_only` adds an identity `<robot>/map -> <robot>/odom` for every robot.
    """
    aligner = aligner or AlignerOptions()
    names = [n for n, _ in cfg.robot_artifacts()]
    strip = default_strip_frames('map', [n + '/odom' for n in names])
    tf = TfOptions(bags=tf.bags, slam_bags=tf.slam_bags, trajectory=tf.trajectory,
                   robot=names[0] if names else tf.robot, odom_only=tf.odom_only, strip=strip,
                   posterior=tf.posterior, posterior_topic=tf.posterior_topic)
    problems = team_tf_problems(tf)
    try:
        check_options(cfg, tf, aligner)
    except ConfigError as e:
        problems.insert(0, str(e))
    if problems:
        raise ConfigError('; '.join(problems))
    t0 = time.perf_counter()
    ground_truth = GroundTruth(read_ground_truth(cfg.ground_truth))
    surveyed = {p.label: p.position for p in read_fiducials(cfg.fiducials)}
    robot_cfgs = [robot_config(cfg, name, path) for name, path in cfg.robot_artifacts()]
    reports = [read_coded_artifacts(c.artifacts) for c in robot_cfgs]
    t1 = time.perf_counter()
    if source is None:
        source = read_bags(tf.bags, tf.slam_bags, strip, None, cfg.tf_cache_time, progress)
        if tf.odom_only:
            for name in names:
                source.add_identity(name + '/map', name + '/odom')
    t2 = time.perf_counter()
    if source.first_ns is None:
        raise SubtScoringError('%s: no TF message read' % ', '.join(tf.bags or tf.slam_bags))
    gaps = source.gaps()
    passes = [_score_robot(c, tf, aligner, source, gaps, ground_truth, surveyed, r, name)
              for c, r, name in zip(robot_cfgs, reports, names)]
    t3 = time.perf_counter()
    robots = [p[0] for p in passes]
    results = build_team_results(team_run_name(cfg), robots, cfg.threshold, cfg.team_mode,
                                 cfg.report_limit, cfg.thresholds, tf=tf_report(source))
    for r in robots:
        results['robots'][r.name]['path_darpa'] = darpa_path(
            source, r.cfg.map_frame, r.cfg.report_frame, r.session.latest_alignment())
    team = team_score([(r.name, r.scorer.results) for r in robots], ground_truth,
                      cfg.threshold, cfg.team_mode, cfg.report_limit, cfg.thresholds)
    t4 = time.perf_counter()
    return OfflineRun(cfg, results, [s for p in passes for s in p[1]],
                      [d for p in passes for d in p[2]], team.scorer,
                      team_timeseries_rows(team), source,
                      {'inputs': t1 - t0, 'tf': t2 - t1, 'score': t3 - t2, 'results': t4 - t3},
                      robots=[(r, p[3]) for r, p in zip(robots, passes)], team=team)


def _log_decision(d: Decision):
    r = d.result
    if r.matched:
        log.info('%s at t=%s: %s, error %.3f m (2D %.3f m) to surveyed #%d', r.label,
                 format_stamp(r.stamp_ns), r.status, r.error, r.error_2d, r.gt_index)
    else:
        log.info('%s at t=%s: %s: %s', r.label, format_stamp(r.stamp_ns), r.status, r.reason)


def csv_text(scorer: Scorer, robots: Optional[Sequence[str]] = None):
    """The per-report detail as CSV, in the results' order (by stamp); with `robots`
    (a team: the robot of each of the scorer's results) a `robot` column first."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator='\n')
    w.writerow((('robot',) if robots is not None else ()) + CSV_COLUMNS)
    number = lambda v: '' if v is None else repr(float(v))
    who = robots if robots is not None else [None] * len(scorer.results)
    for robot, r in sorted(zip(who, scorer.results), key=lambda e: e[1].stamp_ns):
        p = r.position if r.position is not None else (None, None, None)
        w.writerow(([robot] if robots is not None else []) +
                   [r.label, format_stamp(r.stamp_ns), r.status, 'true' if r.scored else 'false',
                    number(p[0]), number(p[1]), number(p[2]),
                    '' if r.gt_index is None else r.gt_index,
                    number(r.error), number(r.error_2d), r.reason or ''])
    return out.getvalue()


def _writing(path, write, *args):
    try:
        return write(*args)
    except OSError as e:
        raise SubtScoringError('%s: cannot write it: %s' % (path, e.strerror or e)) from None


def write_outputs(run: OfflineRun, csv_path=None):
    """The results JSON (with its `provenance`), the time series (the node's files) and
    optionally the CSV."""
    run.results['provenance'] = provenance.of_run(run.cfg, run.results)
    _writing(run.cfg.results, write_json_atomic, run.cfg.results, run.results)
    rmse_file = run.cfg.derived_rmse_file()

    def timeseries(path, rows):  # all rows at once, atomically (the node appends as it goes)
        write_text_atomic(path, timeseries_text(rows))
    _writing(rmse_file, timeseries, rmse_file, run.timeseries)
    for robot, rows in run.robots:  # a team: each robot's own time series too
        path = robot.cfg.derived_rmse_file()
        _writing(path, timeseries, path, rows)
    if csv_path:
        _writing(csv_path, write_text_atomic, csv_path,
                 csv_text(run.scorer, run.team.robots if run.team is not None else None))


# ---------------------------------------------------------------------- export-tum

@dataclass
class Export:
    path: str
    poses: int
    skipped: int
    alignment_step: AlignmentStep


def export_tum(tf: TfOptions, fiducials, artifacts, out, frame='chinook/base', rate=10.0,
               map_frame='map', aligner: Optional[AlignerOptions] = None,
               use_optical_frame_report=False, progress: Optional[Progress] = None,
               odom_frame=None) -> Export:
    """The darpa-frame trajectory of `frame` as a TUM file, for evo and other tools.
    `odom_frame` (default `<robot>/odom`): the odometry-only identity's child.

    darpa <- frame at every 1/rate s of the run = the final alignment (from every
    fiducial, the aligner's last valid step) x map <- frame from TF. Samples where TF
    cannot place the frame are left out.
    """
    aligner = aligner or AlignerOptions()
    problems = tf.problems() + aligner.problems()
    if tf.trajectory:
        problems.append('export-tum reads bags, not a --trajectory')
    for name, path in (('fiducials', fiducials), ('artifacts', artifacts)):
        if not path:
            problems.append('%s: a file is required' % name)
        elif not os.path.isfile(path):
            problems.append('%s: no such file %s' % (name, path))
    odom_frame = odom_frame or tf.robot + '/odom'
    for name, value in (('map_frame', map_frame), ('frame', frame), ('odom_frame', odom_frame)):
        if frame_problem(name, value):
            problems.append(frame_problem(name, value))
    if not out:
        problems.append('output: a TUM file path is required (-o)')
    # a sample period of at least 1 ns and at most the span a ROS time can hold:
    # inf gave a zero step, 1e-300 an infinite one
    if not (rate > 0 and 1e9 / rate >= 1 and 1e9 / rate < 2 ** 63):
        problems.append('rate: must be a number of Hz > 0 and <= 1e9, got %r' % rate)
    if not problems and map_frame == odom_frame:
        problems.append('map_frame and odom_frame are both %r' % map_frame)
    if problems:
        raise ConfigError('invalid export options: ' + '; '.join(problems))
    surveyed = {p.label: p.position for p in read_fiducials(fiducials)}
    reports = read_coded_artifacts(artifacts)
    cfg = ScoringConfig()
    source = read_bags(tf.bags, tf.slam_bags, tf.strip_frames(map_frame, odom_frame),
                       tf.identity(map_frame, odom_frame), cfg.tf_cache_time, progress)
    steps = bag_aligner_steps(reports, surveyed, source, map_frame, fiducials, aligner,
                              use_optical_frame_report, cfg.tf_timeout)
    valid = [s for s in steps if s.alignment is not None]
    if not valid:
        why = steps[-1].reason if steps else 'it has no fiducial line'
        if not source.has_frame(map_frame):
            why += '; no %s frame in the TF read (give --odom-only or a --slam-bag)' % map_frame
        raise AlignmentError('%s: the fiducials never align %s to darpa: %s'
                             % (artifacts, map_frame, why))
    final = valid[-1]
    T_darpa_map = final.alignment.T_darpa_map
    lookup = source.position_lookup(map_frame, frame)
    period_ns = int(round(1e9 / rate))
    lines, skipped = [], 0
    for stamp in range(source.first_ns, source.last_ns + 1, period_ns):
        T, _ = lookup(stamp)
        if T is None:
            skipped += 1
            continue
        lines.append(format_tum_line(stamp, np.dot(T_darpa_map, T)))
    if not lines:
        raise SubtScoringError('%s: TF never places %s in %s' % (', '.join(source.bags), frame,
                                                                 map_frame))
    header = ('# %s in darpa (aligned on %s, step %d of %d), every %g s of the run, from %s\n'
              '# t x y z qx qy qz qw\n'
              % (frame, ', '.join(final.alignment.fiducials), final.step, len(steps),
                 period_ns / 1e9, ', '.join(os.path.basename(b.rstrip('/')) for b in source.bags)))
    _writing(out, write_text_atomic, out, header + '\n'.join(lines) + '\n')
    return Export(os.fspath(out), len(lines), skipped, final)


# ---------------------------------------------------------------------- progress

class TerminalProgress:
    """A one-line progress bar on a terminal stream (rewritten in place)."""

    def __init__(self, stream, width=30):
        self.stream = stream
        self.width = width
        self._last = -1
        self._path = ''

    def __call__(self, done, total, path):
        if self._last is None:
            return  # finished
        finished = done >= total
        percent = 100 if finished else int(100 * done / total)
        if percent == self._last and not finished:
            return
        self._last = percent
        if path:
            self._path = os.path.basename(path)
        filled = self.width * percent // 100
        self.stream.write('\rreading TF %s [%s%s] %3d%%' % (
            self._path, '#' * filled, '.' * (self.width - filled), percent))
        if finished:
            self.stream.write('\n')
            self._last = None
        self.stream.flush()


def terminal_progress(stream=None) -> Optional[Progress]:
    """A progress callback for `stream` (stderr) when it is a terminal, else None."""
    stream = sys.stderr if stream is None else stream
    try:
        return TerminalProgress(stream) if stream.isatty() else None
    except (AttributeError, ValueError):
        return None
