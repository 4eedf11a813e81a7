"""SubT Challenge data: artifact reports already in the darpa frame, scored as DARPA did.

In the SubT Challenge every robot localised itself to the DARPA gate, so a report came
to DARPA as a type and a position in `darpa`, with nothing to align. DARPA's scorer
answered each one with its verdict; DARPA's scoring message (`subt_ros/ArtifactReport`
in the virtual challenge, `map_analysis/ArtifactReport` in DARPA's map scorer, the same
fields) carries both:

    time timestamp
    string reported_artifact_type
    geometry_msgs/Point reported_artifact_position
    string closest_artifact_name      (DARPA's: its model name, e.g. backpack_4)
    float64 distance                  (m; -1 when it has no artifact of that type)
    int32 points_scored
    int32 total_score

It is read from the bag's own message definition (`bags.typed`, rosbags' type system: no
ROS message package), from a ROS 1 bag, a rosbag2 copy, or a live topic alike; or from a
text file of `type x y z` / `time type x y z` lines (`formats.read_given_reports`).
Types are free names (`cube`, `gas`, `rope` as well as ours), in our spelling
(`formats.canonical_label`: `Cell Phone` is `cell_phone`, `extinguisher` is
`fire_extinguisher`).

The reports are scored as every report is (`scoring.Scorer`), by default under DARPA's
rules (`unique`: each surveyed artifact scores at most once, within 5 m of the closest
surveyed artifact of the report's type), with the paper's Table I columns. Where a
message carries DARPA's verdict, ours is put beside it (`darpa_verdicts` in the results)
and every difference is said: the distance (beyond `DISTANCE_TOLERANCE_M`), the points,
or one side having no artifact of that type. DARPA's scorer counted a report within
strictly less than 5 m, this package within at most the threshold: a report at exactly
5 m is the one case the rule itself tells apart.
"""

import logging
import os
import time
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import numpy as np

from ..core.config import ScoringConfig
from ..errors import ConfigError, FormatError, SubtScoringError
from ..formats import (canonical_label, format_stamp, read_given_reports, read_ground_truth,
                       timeseries_text)
from ..core.results import build_results
from ..core.scoring import GroundTruth, ReportResult

log = logging.getLogger(__name__)

DEFAULT_TOPIC = '/subt/artifact_reports'   # DARPA's and map_analysis's topic
MESSAGE_TYPE = 'subt_ros/ArtifactReport'
#: a distance DARPA's and ours may differ by and still agree (m): the survey's precision
DISTANCE_TOLERANCE_M = 0.01

#: DARPA's scoring message, as a bag recorded by rosbag holds it (the .msg text, then its
#: dependency): what the test bag generator writes, and what is read from a bag that
#: holds no definition (an old rosbag2 bag).
ARTIFACT_REPORT_DEFINITION = '''\
# An artifact report as DARPA's scorer received and judged it (SubT Challenge).
time timestamp                                   # when it was reported
string reported_artifact_type                    # the type the team reported
geometry_msgs/Point reported_artifact_position   # where, in the darpa frame (m)

# DARPA's verdict (may be left blank: map_analysis judges reports itself)
string closest_artifact_name                     # the closest artifact's model name
float64 distance                                 # to it (m); -1: none of that type
int32 points_scored                              # this report's points
int32 total_score                                # the score after it
================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z'''

EXPECTED = ("DARPA's artifact report (time timestamp, string reported_artifact_type, "
            "geometry_msgs/Point reported_artifact_position; and its verdict: string "
            "closest_artifact_name, float64 distance, int32 points_scored, int32 total_score)")
VERDICT_FIELDS = ('closest_artifact_name', 'distance', 'points_scored', 'total_score')
LENGTH_REASON = ('the reports were given in darpa, without the robot\'s path: no run length')


@dataclass
class DarpaVerdict:
    """DARPA's answer to a report: its closest artifact (model name), the distance to it
    (m, -1 for none of that type), the points and the score after it."""
    closest_artifact_name: str
    distance: float
    points_scored: int
    total_score: int

    def to_json(self):
        return {'closest_artifact_name': self.closest_artifact_name,
                'distance': self.distance, 'points_scored': self.points_scored,
                'total_score': self.total_score}


@dataclass
class DarpaReport:
    """A report given in darpa: the type as reported, ours (`label`), its stamp (ns),
    its position (darpa, m), DARPA's verdict (None: none given) and where it was read."""
    reported_type: str
    label: str
    stamp_ns: int
    position: Tuple[float, float, float]
    verdict: Optional[DarpaVerdict]
    where: str


def _field(msg, name, raw, kind):
    if not hasattr(msg, name):
        raise FormatError(raw.where(), 0, EXPECTED, detail='its type %s has no field %s'
                          % (raw.msgtype, name))
    value = getattr(msg, name)
    ok = {'string': lambda v: isinstance(v, str),
          'float': lambda v: isinstance(v, float),
          'int': lambda v: isinstance(v, int) and not isinstance(v, bool),
          'time': lambda v: all(isinstance(getattr(v, a, None), int) for a in ('sec', 'nanosec')),
          'point': lambda v: all(isinstance(getattr(v, a, None), float) for a in 'xyz')}[kind]
    if not ok(value):
        raise FormatError(raw.where(), 0, EXPECTED, detail='its field %s is not a %s'
                          % (name, kind))
    return value


def report_from_message(msg, raw) -> DarpaReport:
    """A decoded scoring message (`bags.typed`) of `raw` (a `bags.RawMessage`) as a
    DarpaReport. Its `timestamp`, or the record time when that is zero, is its stamp."""
    stamp = _field(msg, 'timestamp', raw, 'time')
    kind = _field(msg, 'reported_artifact_type', raw, 'string')
    p = _field(msg, 'reported_artifact_position', raw, 'point')
    position = (float(p.x), float(p.y), float(p.z))
    if not all(np.isfinite(position)):
        raise FormatError(raw.where(), 0, EXPECTED, detail='its reported_artifact_position '
                          '%r is not finite' % (position,))
    stamp_ns = int(stamp.sec) * 1000000000 + int(stamp.nanosec) or int(raw.record_ns)
    verdict = None
    if all(hasattr(msg, f) for f in VERDICT_FIELDS):
        v = DarpaVerdict(_field(msg, 'closest_artifact_name', raw, 'string'),
                         float(_field(msg, 'distance', raw, 'float')),
                         int(_field(msg, 'points_scored', raw, 'int')),
                         int(_field(msg, 'total_score', raw, 'int')))
        # all blank: a report for map_analysis, which judges it itself
        if v.closest_artifact_name or v.distance or v.points_scored or v.total_score:
            verdict = v
    return DarpaReport(kind, canonical_label(kind), stamp_ns, position, verdict, raw.where())


def decode_reports(raws, decoder=None) -> List[DarpaReport]:
    """The reports of `bags.RawMessage`s, in their order."""
    from ..bags.typed import MessageDecoder
    decoder = decoder or MessageDecoder()
    return [report_from_message(decoder.decode(raw, ARTIFACT_REPORT_DEFINITION), raw)
            for raw in raws]


def read_bag_reports(paths, topic=DEFAULT_TOPIC) -> List[DarpaReport]:
    """The reports on `topic` of one or more bags (any container `bags.open_bag` reads),
    in record order."""
    from ..bags import open_bag
    raws = []
    for path in paths:
        bag = open_bag(path, need_tf=None)
        if topic not in bag.topics:
            raise SubtScoringError('%s: no topic %s (topics: %s)' % (
                path, topic, ', '.join(bag.topics) or 'none'))
        raws += list(bag.raw_messages(topic))
    raws.sort(key=lambda r: r.record_ns)  # (stable: a bag's own order at equal times)
    return decode_reports(raws)


def read_file_reports(path) -> List[DarpaReport]:
    """The reports of a `type x y z` / `time type x y z` file (no DARPA verdict): in the
    order of their times, or of the file without a time column."""
    out = []
    for r in read_given_reports(path):
        out.append(DarpaReport(r.reported_type, canonical_label(r.reported_type),
                               r.stamp_ns or 0, r.position, None,
                               '%s:%d' % (path, r.line_number)))
    return sorted(out, key=lambda r: r.stamp_ns)


def bags_span_ns(paths):
    """(first, last) record time (ns) over the bags' messages, from their indexes."""
    from ..bags import open_bag
    bags = [open_bag(p, need_tf=None) for p in paths]
    return min(b.start_ns for b in bags), max(b.end_ns for b in bags)


def verdict_differences(verdict: DarpaVerdict, result: ReportResult,
                        tolerance=DISTANCE_TOLERANCE_M) -> List[str]:
    """Where our verdict on a report differs from DARPA's, one phrase each ([]: agree)."""
    out = []
    theirs = None if verdict.distance < 0 else verdict.distance
    ours = result.error
    if theirs is None and ours is not None:
        out.append('DARPA has no %s, ours is %.3f m away' % (result.label, ours))
    elif theirs is not None and ours is None:
        out.append('DARPA\'s %s is %.3f m away, ours has no %s' % (
            verdict.closest_artifact_name or 'artifact', theirs, result.label))
    elif theirs is not None and abs(theirs - ours) > tolerance:
        out.append('distance: DARPA %.3f m (%s), ours %.3f m' % (
            theirs, verdict.closest_artifact_name or '?', ours))
    points = 1 if result.scored else 0
    if verdict.points_scored != points:
        out.append('points: DARPA %d, ours %d' % (verdict.points_scored, points))
    return out


class DarpaReportScoring:
    """Reports given in darpa, scored one by one as they come (offline all at once, the
    scoring node as the bag plays): the scorer under `cfg`'s rules, the relative metric,
    the time series, and each report's verdict beside DARPA's."""

    def __init__(self, ground_truth: GroundTruth, cfg: ScoringConfig, source=''):
        self.cfg = cfg
        self.ground_truth = ground_truth
        self.scorer = cfg.scorer(ground_truth)
        self.source = source
        self.entries = []          # the darpa_verdicts detail, in the order decided
        self.timeseries = []
        self.relative = None
        self._placed = []          # (label, position) of every matched report
        self._decoder = None

    def add_raw(self, raw):
        """Decode a `bags.RawMessage` of DARPA's scoring message and `add` it."""
        from ..bags.typed import MessageDecoder
        self._decoder = self._decoder or MessageDecoder()
        (report,) = decode_reports([raw], self._decoder)
        return self.add(report)

    def stamps_span_ns(self):
        """(first, last) stamp (ns) of the reports so far ((0, 0): none)."""
        stamps = [r.stamp_ns for r in self.scorer.results] or [0]
        return min(stamps), max(stamps)

    def add(self, report: DarpaReport):
        """Decide one report: (its ReportResult, its darpa_verdicts entry)."""
        if self.ground_truth.has_label(report.label):
            result = self.scorer.add_position(report.label, report.stamp_ns, report.position)
        else:
            result = self.scorer.add_unknown(report.label, report.stamp_ns)
        if result.matched:
            from ..core.relative import relative_metric
            self._placed.append((report.label, np.asarray(report.position, dtype=float)))
            self.relative = relative_metric(self._placed, self.ground_truth,
                                            warm_start=self.relative, node_limit=20000,
                                            time_limit_s=None)
            self.timeseries.append(self.scorer.timeseries_row(result, self.relative.rmse))
        total = self.scorer.summary()['score']
        differences = None if report.verdict is None else verdict_differences(report.verdict,
                                                                               result)
        entry = {
            'time': report.stamp_ns / 1e9, 'reported_type': report.reported_type,
            'label': report.label, 'position': [float(c) for c in report.position],
            'darpa': None if report.verdict is None else report.verdict.to_json(),
            'ours': {'closest': None if result.gt_index is None
                     else '%s #%d' % (result.label, result.gt_index),
                     'distance': result.error, 'points_scored': 1 if result.scored else 0,
                     'total_score': total},
            'agree': None if differences is None else not differences,
            'differences': differences or []}
        self.entries.append(entry)
        return result, entry

    @property
    def relative_rmse(self):
        return None if self.relative is None else self.relative.rmse

    def verdicts(self):
        """The results' `darpa_verdicts` block."""
        judged = [e for e in self.entries if e['darpa'] is not None]
        return {'reports': len(judged),
                'agree': sum(1 for e in judged if e['agree']),
                'differ': sum(1 for e in judged if not e['agree']),
                'without_verdict': len(self.entries) - len(judged),
                'darpa_score': judged[-1]['darpa']['total_score'] if judged else None,
                'distance_tolerance_m': DISTANCE_TOLERANCE_M,
                'detail': sorted(self.entries, key=lambda e: e['time'])}

    def results(self, run, duration_s, tf=None):
        """The results dictionary: the contract's keys (no alignment fitted: `given`; no
        path, no length), then `reports_source` and `darpa_verdicts`."""
        out = build_results(run, self.scorer, None, duration_s, None, self.relative_rmse,
                            length_reason=LENGTH_REASON, tf=tf)
        out['alignment'] = {'fiducials': [], 'T_darpa_map': np.eye(4).tolist(),
                            'rms_residual': None, 'given': True}
        out['path_darpa'] = []
        out['reports_source'] = self.source
        out['darpa_verdicts'] = self.verdicts()
        return out

    def timeseries_text(self):
        return timeseries_text(self.timeseries)

    @staticmethod
    def describe(result: ReportResult, entry):
        """One log line for a decided report, with DARPA's verdict beside."""
        ours = ('%s, %.3f m to surveyed %s #%d' % (result.status, result.error, result.label,
                                                   result.gt_index) if result.matched
                else '%s: %s' % (result.status, result.reason))
        line = '%s (reported %r) at t=%s: %s' % (result.label, entry['reported_type'],
                                                 format_stamp(result.stamp_ns), ours)
        if entry['darpa'] is not None:
            line += '; DARPA %s' % ('agrees' if entry['agree'] else 'differs: ' +
                                    '; '.join(entry['differences']))
        return line


def source_name(bags=(), topic=DEFAULT_TOPIC, file=None):
    if file:
        return os.path.basename(file)
    return '%s:%s' % (', '.join(os.path.basename(b.rstrip('/')) for b in bags), topic)


def run_name(bags=(), file=None):
    """The run's name: the first bag's (or the reports file's) name without its suffix."""
    name = os.path.basename((list(bags) or [file or 'run'])[0].rstrip('/')) or 'run'
    for suffix in ('.bag', '.mcap', '.db3', '.csv', '.txt'):
        if name.endswith(suffix):
            return name[:-len(suffix)]
    return name


def check_inputs(cfg: ScoringConfig, bags=(), file=None):
    problems = []
    if bool(bags) == bool(file):
        problems.append('the reports: give --reports-bag BAG (with --reports-topic) or '
                        '--reports-file FILE, one of them')
    try:
        cfg.validate(given_reports=True)
    except ConfigError as e:
        problems.insert(0, str(e))
    if problems:
        raise ConfigError('; '.join(problems))


def score_offline(cfg: ScoringConfig, bags=(), topic=DEFAULT_TOPIC, file=None):
    """Score reports given in darpa from bags (`topic`) or a file: an `offline.OfflineRun`
    (its results, the time series), as `offline.score` gives for a coded run. The run's
    duration is the bags' span (a file: its reports' times)."""
    from .offline import OfflineRun
    check_inputs(cfg, bags, file)
    t0 = time.perf_counter()
    ground_truth = GroundTruth(read_ground_truth(cfg.ground_truth))
    reports = read_bag_reports(bags, topic) if bags else read_file_reports(file)
    t1 = time.perf_counter()
    scoring = DarpaReportScoring(ground_truth, cfg, source_name(bags, topic, file))
    for report in reports:
        result, entry = scoring.add(report)
        log.info(scoring.describe(result, entry))
    first, last = bags_span_ns(bags) if bags else scoring.stamps_span_ns()
    results = scoring.results(cfg.run or run_name(bags, file), (last - first) / 1e9)
    t2 = time.perf_counter()
    return OfflineRun(cfg, results, [], [], scoring.scorer, scoring.timeseries,
                      seconds={'inputs': t1 - t0, 'score': t2 - t1})


def differences_text(results) -> Sequence[str]:
    """For a terminal: how many verdicts agree with DARPA's, and a line per report whose
    verdict differs ([] when no report carried one)."""
    block = results.get('darpa_verdicts') or {}
    if not block.get('reports'):
        return []
    out = ["DARPA's verdicts: %d of %d reports agree, %d differ (DARPA's score %s, ours %d)"
           % (block['agree'], block['reports'], block['differ'], block['darpa_score'],
              results['score'])]
    for e in block['detail']:
        if e['agree'] is False:
            out.append('  differs: %s (reported %r) at t=%.3f: %s' % (
                e['label'], e['reported_type'], e['time'], '; '.join(e['differences'])))
    return out
