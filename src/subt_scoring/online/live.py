"""Live artifact reports: points a robot (or an operator) reports while the run plays.

ROS-free; `scoring_node` serves them as the `~report_artifact` service and the
`~reports` topic. A live report is a label, a point in some frame and its stamp:

- a point in the darpa frame is scored as it is;
- a point in the map frame, or in any frame TF places in the map frame at the stamp
  (the robot's base, a sensor), is taken to map with TF at its stamp and to darpa with
  the aligner's alignment from exactly the fiducial sightings stamped at or before it,
  as coded reports are (`ScoringSession.steps_needed`);
- it is scored with its own `Scorer` (by default the Tunnel Circuit rules: 5 m,
  `unique` mode, a budget of 40 reports).

Spending the budget: only a report that is placed in darpa and matched against a
surveyed artifact of its type spends one, including a report of an artifact already
found (`missed`, "already found") and reports past the budget (`missed`, "over the
report budget"). A report that cannot be evaluated spends nothing: `unknown_label` (no
surveyed artifact of that type), `unaligned` (fewer than three fiducials sighted
before its stamp: the scoring side is not ready, the robot did nothing wrong) and
`no_transform` (TF never placed its frame at its stamp).
"""

import threading
from dataclasses import dataclass
from typing import Callable, List, Optional, Tuple

import numpy as np

from ..core.geometry import apply_transform
from ..core.markers import GREEN, RED, MarkerSpec
from ..core.scoring import NO_TRANSFORM, UNALIGNED, UNKNOWN_LABEL, ReportResult, Scorer

#: Placement outcomes besides UNALIGNED and NO_TRANSFORM.
PLACED = 'placed'
WAIT = 'wait'

Lookup = Callable[[str, int], Tuple[Optional[np.ndarray], str]]


@dataclass
class Placement:
    """Where a live point lands: `status` PLACED (with `position_darpa`), WAIT (inputs
    may still arrive), UNALIGNED or NO_TRANSFORM (with `reason`)."""
    status: str
    position_darpa: Optional[np.ndarray] = None
    position_map: Optional[np.ndarray] = None
    reason: str = ''


def place_point(frame, point, stamp_ns, session, lookup_map: Lookup, map_frame='map',
                darpa_frame='darpa', expired=False) -> Placement:
    """Place a live point in darpa. `session`: the `ScoringSession` (its aligner steps and
    fiducial stamps); `lookup_map(frame, stamp_ns)` -> (T_map_frame or None, error).

    Until `expired`, missing TF or a missing aligner step answer WAIT.
    """
    frame = frame.lstrip('/')
    p = np.asarray(point, dtype=float)
    if frame == darpa_frame:
        return Placement(PLACED, p.copy())
    stamp_text = '%.6f' % (stamp_ns / 1e9)
    k = session.steps_needed(stamp_ns)
    if k > len(session.steps) and not expired:
        return Placement(WAIT, reason='waiting for the aligner')
    if frame == map_frame:
        p_map = p.copy()
    else:
        T, error = lookup_map(frame, stamp_ns)
        if T is None:
            if not expired:
                return Placement(WAIT, reason=error)
            return Placement(NO_TRANSFORM, reason='no transform %s <- %s at t=%s: %s'
                             % (map_frame, frame, stamp_text, error or 'no data'))
        p_map = apply_transform(T, p)
    if k == 0:
        return Placement(UNALIGNED, None, p_map,
                         'no fiducial observed before t=%s: no alignment yet' % stamp_text)
    if k > len(session.steps):
        return Placement(UNALIGNED, None, p_map,
                         'the frame aligner never published its step for fiducial observation '
                         '%d (it has published %d)' % (k, len(session.steps)))
    step = session.steps[k - 1]
    if step.alignment is None:
        return Placement(UNALIGNED, None, p_map,
                         'not aligned at t=%s: %s' % (stamp_text, step.reason))
    return Placement(PLACED, apply_transform(step.alignment.T_darpa_map, p_map), p_map)


@dataclass
class LiveEntry:
    """One live report as decided: its result, who sent it, in which frame, and whether
    it spent one of the budget."""
    result: ReportResult
    robot: str
    frame: str
    spent: bool

    def to_json(self):
        out = self.result.to_json()
        out['robot'] = self.robot
        out['frame'] = self.frame
        out['spent'] = self.spent
        return out


class LiveReports:
    """The live reports of a run, scored with their own rules. Thread-safe."""

    def __init__(self, ground_truth, mode='unique', report_limit=40, threshold=5.0):
        self.scorer = Scorer(ground_truth, threshold, mode, report_limit)
        self.entries: List[LiveEntry] = []
        self.lock = threading.RLock()

    @property
    def reports_left(self):
        """Reports left in the budget, -1 without one."""
        if not self.scorer.report_limit:
            return -1
        return max(0, self.scorer.report_limit - len(self.scorer.results))

    def add(self, label, stamp_ns, robot, frame, placement: Optional[Placement]) -> LiveEntry:
        """Decide a report; `placement` may be None for a label with no surveyed artifact
        (nothing is placed for it)."""
        with self.lock:
            if not self.scorer.ground_truth.has_label(label):
                result = ReportResult(label, stamp_ns, None, None, None, None, False,
                                      UNKNOWN_LABEL,
                                      'no surveyed artifact of type %r (surveyed: %s); '
                                      'no report spent' % (label,
                                                           ', '.join(self.scorer.ground_truth.labels)))
                entry = LiveEntry(result, robot, frame, False)
            elif placement.status == PLACED:
                result = self.scorer.add_position(label, stamp_ns, placement.position_darpa)
                entry = LiveEntry(result, robot, frame, True)
            else:
                status = placement.status if placement.status in (UNALIGNED, NO_TRANSFORM) \
                    else NO_TRANSFORM
                result = ReportResult(label, stamp_ns, None, None, None, None, False, status,
                                      placement.reason + '; no report spent')
                entry = LiveEntry(result, robot, frame, False)
            self.entries.append(entry)
            return entry

    def answer(self, entry: LiveEntry):
        """The service response's fields for `entry` (NaN where nothing is known)."""
        with self.lock:
            r = entry.result
            nan = float('nan')
            return {
                'scored': bool(r.scored),
                'status': r.status,
                'reason': r.reason or '',
                'error': nan if r.error is None else float(r.error),
                'gt_index': -1 if r.gt_index is None else int(r.gt_index),
                'score': int(self.scorer.summary()['score']),
                'reports_left': int(self.reports_left),
                'position_darpa': (nan, nan, nan) if r.position is None
                else tuple(float(c) for c in r.position),
            }

    def summary(self):
        with self.lock:
            s = self.scorer.summary()
            return {'score': s['score'], 'reports': s['reports'], 'received': len(self.entries),
                    'rmse': s['rmse'], 'duplicates': s['duplicates'], 'mode': self.scorer.mode,
                    'threshold': self.scorer.threshold,
                    'report_limit': self.scorer.report_limit or None,
                    'reports_left': None if not self.scorer.report_limit else self.reports_left}

    def add_to_results(self, results: dict):
        """Append the `live_reports` block (and its `live_summary`) after the results'
        existing keys."""
        with self.lock:
            results['live_reports'] = [e.to_json() for e in self.entries]
            results['live_summary'] = self.summary()
        return results

    def markers(self):
        """Live reports placed in darpa: cubes (coded reports are spheres), green when
        scored, red otherwise, a line to the matched surveyed artifact, robot and error."""
        out = []
        with self.lock:
            placed = [e for e in self.entries if e.result.position is not None]
            for i, e in enumerate(placed):
                r = e.result
                colour = GREEN if r.scored else RED
                p = tuple(float(c) for c in r.position)
                out.append(MarkerSpec('live_reports', i, 'cube', p, (1.4, 1.4, 1.4), colour))
                gt = self.scorer.ground_truth.points[r.gt_index].position
                out.append(MarkerSpec('live_report_lines', i, 'lines', scale=(0.3, 0.0, 0.0),
                                      rgba=colour, points=[p, tuple(gt)]))
                out.append(MarkerSpec('live_report_errors', i, 'text', (p[0], p[1], p[2] + 2.5),
                                      (2.0, 2.0, 2.0), colour,
                                      text='%s%.2f m' % (e.robot + ': ' if e.robot else '',
                                                         r.error)))
        return out
