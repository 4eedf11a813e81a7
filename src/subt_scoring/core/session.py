"""Deciding each coded report as time passes, without racing the aligner or TF.

A `ScoringSession` holds the coded reports in stamp order. `advance()` is called
repeatedly with the current ROS time and a TF lookup function; it decides every
report whose inputs are complete and leaves the rest waiting:

- a report waits until ROS time reaches its stamp;
- it is scored with the alignment from exactly the fiducial observations stamped
  at or before it: it waits until the aligner has published that many steps;
- it waits until TF covers its stamp (map <- report frame). A report whose inputs
  never arrive is given up once ROS time is `tf_timeout` past its stamp AND
  `wall_timeout` wall seconds have passed since it fell due, or five times the longest
  quiet stretch seen between two advances of the chain of a report past `tf_timeout`
  when that is longer (`core.patience.Patience`; so the verdict does not depend on the
  playback rate or on machine load), or when the run has ended. "ROS time" is the
  older of the clock and the TF the node has received (`tf_now_ns`): TF that lags the
  clock (playback faster than the graph carries it) is waited for; and
  while the report's own chain still gets newer TF (`chain_time`: a SLAM that lags
  the bag), the wall seconds count from its last progress;
- a report given up is tried once more with the edge rule (`edge_lookup`: a stamp at
  most 1 us outside the chain's samples is looked up at their end, `tf_rules`).

Fiducial lines are followed the same way, only to draw where they were observed.
Nothing here imports ROS: the node passes `lookup(frame, stamp_ns)` returning
(T_map_frame 4x4 or None, error text).
"""

import bisect
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .alignment import AlignmentStep
from ..formats import CodedReport
from .geometry import apply_transform
from .patience import Patience
from .scoring import NO_TRANSFORM, UNALIGNED, UNKNOWN_LABEL, ReportResult, Scorer

Lookup = Callable[[str, int], Tuple[Optional[np.ndarray], str]]


def report_point(report: CodedReport, use_optical_frame_report=False):
    """(frame, point) a report is scored from: its report-frame or its image-frame point."""
    if use_optical_frame_report:
        return report.image_frame, report.point_image
    return report.report_frame, report.point_report


@dataclass
class _Pending:
    report: CodedReport
    due_wall: Optional[float] = None
    chain_ns: Optional[int] = None       # the latest TF its chain had, when last seen
    waited_wall: Optional[float] = None  # since when it waits with no new TF for its chain
    at_risk_wall: Optional[float] = None  # since when TF's time is tf_timeout past its stamp


@dataclass
class Decision:
    """One decided line: an artifact `result` (with its map-frame point when TF placed
    it), or a fiducial observed at `position_map`."""
    report: CodedReport
    result: Optional[ReportResult] = None
    position_map: Optional[np.ndarray] = None
    reason: str = ''


class ScoringSession:
    def __init__(self, scorer: Scorer, reports: Sequence[CodedReport], map_frame='map',
                 use_optical_frame_report=False, tf_timeout=5.0, wall_timeout=2.0):
        self.scorer = scorer
        self.map_frame = map_frame
        self.use_optical_frame_report = use_optical_frame_report
        self.tf_timeout_ns = int(tf_timeout * 1e9)
        self.wall_timeout = float(wall_timeout)
        self._patience = Patience(self.wall_timeout)
        ordered = sorted(reports, key=lambda r: (r.stamp_ns, r.line_number))
        self._fiducial_stamps = [r.stamp_ns for r in ordered if r.is_fiducial]
        self._queue: List[_Pending] = [_Pending(r) for r in ordered]
        self.lines = len(ordered)       # coded lines (fiducials and artifacts) in all
        self.steps: List[AlignmentStep] = []
        self.steps_total: Optional[int] = None
        self.fiducials_map: Dict[str, np.ndarray] = {}
        # every decided artifact report: (report, its point in the map frame or None, causal result)
        self.decided: List[Tuple[CodedReport, Optional[np.ndarray], ReportResult]] = []

    @property
    def done(self):
        return not self._queue

    @property
    def lines_decided(self):
        """Coded lines (fiducials and artifacts) decided so far."""
        return self.lines - len(self._queue)

    @property
    def pending(self):
        return [p.report for p in self._queue]

    def set_alignment_steps(self, steps: Sequence[AlignmentStep], total: Optional[int] = None):
        """The aligner's history so far (all steps, oldest first)."""
        self.steps = list(steps)
        self.steps_total = total

    def steps_needed(self, stamp_ns):
        """How many fiducial observations are stamped at or before `stamp_ns`."""
        return bisect.bisect_right(self._fiducial_stamps, stamp_ns)

    def latest_alignment(self):
        """The most recent valid alignment the aligner has published, or None."""
        for step in reversed(self.steps):
            if step.alignment is not None:
                return step.alignment
        return None

    def advance(self, now_ns, wall_now, lookup: Lookup, final=False,
                tf_now_ns: Optional[int] = None, edge_lookup: Optional[Lookup] = None,
                chain_time: Optional[Callable[[str], Optional[int]]] = None,
                tf_coming: Optional[Callable[[int], bool]] = None) -> List[Decision]:
        """Decide every report whose turn has come; returns them in stamp order.

        `final` (the run has ended) decides everything left with what is known.
        `tf_now_ns`: the latest stamp TF has delivered (None: the clock's `now_ns`);
        `edge_lookup`: the lookup with the edge rule, tried when a report is given up;
        `chain_time(frame)`: the latest stamp (ns, or None) TF can place `frame` at in
        the map frame, so a report waits while its chain still advances;
        `tf_coming(stamp_ns)`: True while TF for that stamp is known to be still on its
        way (a SLAM in the lockstep that has not yet processed the scan after it): such a
        report waits however long it takes, not `wall_timeout`.
        """
        horizon = now_ns if tf_now_ns is None else min(now_ns, tf_now_ns)
        decided = []
        while self._queue:
            item = self._queue[0]
            r = item.report
            if not r.is_fiducial and not self.scorer.ground_truth.has_label(r.label):
                decision = Decision(r, self.scorer.add_unknown(r.label, r.stamp_ns))
                decided.append(decision)
                self.decided.append((r, None, decision.result))
                self._queue.pop(0)
                continue
            if now_ns < r.stamp_ns and not final:
                break
            if item.due_wall is None:
                item.due_wall = item.waited_wall = wall_now
            if chain_time is not None and not final:
                chain_ns = chain_time(report_point(r, self.use_optical_frame_report)[0])
                if chain_ns != item.chain_ns:
                    if item.chain_ns is not None:
                        item.waited_wall = wall_now  # newer TF for its chain: still coming
                        if item.at_risk_wall is not None:
                            self._patience.arrived(wall_now)
                    item.chain_ns = chain_ns
            at_risk = horizon > r.stamp_ns + self.tf_timeout_ns
            if at_risk and item.at_risk_wall is None:
                # the quiet stretches that count: those of a report that could be given up
                item.at_risk_wall = wall_now
                self._patience.restart(wall_now)
            expired = final or (at_risk
                                and self._patience.exhausted(item.waited_wall, wall_now)
                                and not (tf_coming is not None and tf_coming(r.stamp_ns)))
            decision = self._decide(r, lookup, expired, edge_lookup)
            if decision is None:
                break
            decided.append(decision)
            if decision.result is not None:
                self.decided.append((r, decision.position_map, decision.result))
            self._queue.pop(0)
        return decided

    def positions_map(self, upto: Optional[CodedReport] = None):
        """(label, map-frame point) of every decided report placed in the map frame,
        in the order decided; with `upto`, only those decided up to that report."""
        out = []
        for r, p, _ in self.decided:
            if p is not None:
                out.append((r.label, p))
            if r is upto:
                break
        return out

    def relative(self, previous=None, upto: Optional[CodedReport] = None, node_limit=20000):
        """The relative metric (no fiducials) over the reports placed so far, or None.

        `previous` (the last answer) warm-starts the exact search. The search is bounded
        by a node count, not wall time, so the answer (exact or, past the limit, the best
        found, `exact=False`) is the same on every machine and every run.
        """
        from .relative import relative_metric
        placed = self.positions_map(upto)
        if not placed:
            return None
        return relative_metric(placed, self.scorer.ground_truth, warm_start=previous,
                               node_limit=node_limit, time_limit_s=None)

    def rescore(self, scorer: Scorer, alignment, lookup: Optional[Lookup] = None) -> Scorer:
        """The `final` timeline: every decided report rescored with one alignment.

        `alignment` is typically the one from all fiducials; `lookup` (map <- frame at a
        stamp) replaces the causal TF by another estimate, e.g. the SLAM's posterior
        trajectory after its last loop closure.
        """
        for r, p_map, causal in sorted(self.decided, key=lambda d: (d[0].stamp_ns, d[0].line_number)):
            if causal.status == UNKNOWN_LABEL:
                scorer.add_unknown(r.label, r.stamp_ns)
                continue
            reason = causal.reason
            if lookup is not None:
                frame, point = report_point(r, self.use_optical_frame_report)
                T, error = lookup(frame, r.stamp_ns)
                p_map = None if T is None else apply_transform(T, point)
                reason = 'no transform %s <- %s at t=%.6f: %s' % (self.map_frame, frame,
                                                                  r.stamp_ns / 1e9, error)
            if p_map is None:
                scorer.add_unscored(r.label, r.stamp_ns, NO_TRANSFORM, reason)
            elif alignment is None:
                scorer.add_unscored(r.label, r.stamp_ns, UNALIGNED,
                                    'no valid alignment from all the fiducials')
            else:
                scorer.add_position(r.label, r.stamp_ns,
                                    apply_transform(alignment.T_darpa_map, p_map))
        return scorer

    def _decide(self, r: CodedReport, lookup: Lookup, expired,
                edge_lookup: Optional[Lookup] = None) -> Optional[Decision]:
        frame, point = report_point(r, self.use_optical_frame_report)
        k = self.steps_needed(r.stamp_ns)
        if not r.is_fiducial and k > len(self.steps) and not expired:
            return None  # the aligner has not caught up with this report's fiducials
        T, error = lookup(frame, r.stamp_ns)
        if T is None and not expired:
            return None
        if T is None and edge_lookup is not None:
            T = edge_lookup(frame, r.stamp_ns)[0]
        stamp_text = '%.6f' % (r.stamp_ns / 1e9)
        if T is None:
            reason = 'no transform %s <- %s at t=%s: %s' % (self.map_frame, frame, stamp_text,
                                                            error or 'no data')
            if r.is_fiducial:
                return Decision(r, reason=reason)
            return Decision(r, self.scorer.add_unscored(r.label, r.stamp_ns, NO_TRANSFORM, reason))
        p_map = apply_transform(T, point)
        if r.is_fiducial:
            self.fiducials_map[r.label] = p_map
            return Decision(r, position_map=p_map)
        if k == 0:
            reason = 'no fiducial observed before t=%s: no alignment yet' % stamp_text
            return Decision(r, self.scorer.add_unscored(r.label, r.stamp_ns, UNALIGNED, reason), p_map)
        if k > len(self.steps):
            reason = ('the frame aligner never published its step for fiducial observation %d '
                      '(it has published %d)' % (k, len(self.steps)))
            return Decision(r, self.scorer.add_unscored(r.label, r.stamp_ns, UNALIGNED, reason), p_map)
        step = self.steps[k - 1]
        if step.alignment is None:
            reason = 'not aligned at t=%s: %s' % (stamp_text, step.reason)
            return Decision(r, self.scorer.add_unscored(r.label, r.stamp_ns, UNALIGNED, reason), p_map)
        p_darpa = apply_transform(step.alignment.T_darpa_map, p_map)
        return Decision(r, self.scorer.add_position(r.label, r.stamp_ns, p_darpa), p_map)


class RunMeter:
    """The run's duration and the distance the report frame travelled (Table I's Length).

    The report frame's position in `length_frame` (odometry, so the length is the
    same whatever SLAM runs) is sampled on a fixed grid of ROS stamps, every
    `period_ns`, so the figure does not depend on the playback rate. When TF never
    places the frame at any sample (frames that never appear: a robot whose frames are
    not the ones named), `length_m` is None and `length_reason` says why, never a
    silent 0.
    """

    def __init__(self, period_ns, tf_timeout_ns, frame='', length_frame=''):
        self.period_ns = int(period_ns)
        self.tf_timeout_ns = int(tf_timeout_ns)
        self.frame = frame
        self.length_frame = length_frame
        self.first_ns = None
        self.last_ns = None
        self._next_ns = None
        self.positions: List[np.ndarray] = []
        self._length_m = 0.0
        self.missed = 0          # samples TF never placed
        self.last_error = ''     # tf2's word on the last of them

    @property
    def duration_s(self):
        if self.first_ns is None:
            return 0.0
        return (self.last_ns - self.first_ns) / 1e9

    @property
    def length_m(self) -> Optional[float]:
        """Metres travelled, or None when no sample could be placed."""
        return self._length_m if self.positions else None

    @property
    def length_reason(self) -> Optional[str]:
        """Why there is no length (None when there is one)."""
        if self.positions:
            return None
        what = '%s in %s' % (self.frame, self.length_frame) if self.frame else 'the frame'
        if not self.missed:
            return 'no length sample of %s was taken (the run has no TF time)' % what
        return ('TF never placed %s at any of the %d length samples (every %g s): %s; '
                'set base_frame and odom_frame to the robot\'s frames'
                % (what, self.missed, self.period_ns / 1e9, self.last_error or 'no data'))

    def advance(self, now_ns, lookup: Callable[[int], Tuple[Optional[np.ndarray], str]],
                tf_now_ns: Optional[int] = None):
        """Sample up to ROS time `now_ns`. A sample TF cannot place waits until TF time
        (`tf_now_ns`, the latest stamp TF has delivered; default `now_ns`) is
        `tf_timeout` past it, so TF that lags the clock is waited for."""
        if now_ns <= 0:
            return
        if self.first_ns is None:
            self.first_ns = self._next_ns = now_ns
        self.last_ns = max(self.last_ns or now_ns, now_ns)
        horizon = now_ns if tf_now_ns is None else min(now_ns, tf_now_ns)
        while self._next_ns <= now_ns:
            T, error = lookup(self._next_ns)
            if T is None and horizon - self._next_ns <= self.tf_timeout_ns:
                break  # TF may still arrive for this stamp
            if T is not None:
                p = np.asarray(T)[:3, 3].copy()
                if self.positions:
                    self._length_m += float(np.linalg.norm(p - self.positions[-1]))
                self.positions.append(p)
            else:
                self.missed += 1
                self.last_error = (error or '').strip()
            self._next_ns += self.period_ns
