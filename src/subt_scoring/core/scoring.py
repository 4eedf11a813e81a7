"""Scoring of artifact reports against surveyed ground truth (darpa frame, metres).

Semantics (the SubT-Tunnel paper's, with the original tool's defects fixed):
- a report is matched with the closest surveyed artifact of its label and scores
  when that 3-D distance is <= `threshold` (5 m);
- paper mode counts every report (an artifact seen again scores again; the
  denominator is the number of reports); unique (DARPA) mode lets each surveyed
  artifact score at most once;
- RMSE, min and max are over every matched report, scored or not, and equal
  errors all count (the original kept them in a std::set, which merged them);
- the 2-D variant matches each report with the closest same-label artifact in XY,
  which may be a different one than the 3-D match;
- an optional report budget (`report_limit`, 40 in the Tunnel Circuit rules): every
  report spends one, and reports past the budget are not scored;
- extra `thresholds` (e.g. 2.5 m, the drift width that matters when drilling from
  above) are counted beside the primary one.
"""

import math
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..formats import SurveyedPoint

SCORED = 'scored'
MISSED = 'missed'
UNALIGNED = 'unaligned'
NO_TRANSFORM = 'no_transform'
UNKNOWN_LABEL = 'unknown_label'
STATUSES = (SCORED, MISSED, UNALIGNED, NO_TRANSFORM, UNKNOWN_LABEL)
MODES = ('paper', 'unique')


@dataclass
class ReportResult:
    """The outcome of one artifact report.

    `position` is in the darpa frame (metres) or None when it could not be placed;
    `gt_index` indexes the ground-truth file's artifacts (0-based, file order).
    """
    label: str
    stamp_ns: int
    position: Optional[Tuple[float, float, float]]
    gt_index: Optional[int]
    error: Optional[float]
    error_2d: Optional[float]
    scored: bool
    status: str
    reason: Optional[str]
    gt_index_2d: Optional[int] = None
    scored_2d: bool = False
    over_budget: bool = False
    duplicate: bool = False

    @property
    def matched(self):
        return self.error is not None

    def to_json(self):
        """The results contract's `reports_detail` entry."""
        return {
            'label': self.label,
            'time': self.stamp_ns / 1e9,
            'position': None if self.position is None else [float(c) for c in self.position],
            'gt_index': self.gt_index,
            'error': self.error,
            'error_2d': self.error_2d,
            'scored': self.scored,
            'status': self.status,
            'reason': self.reason,
        }


class GroundTruth:
    """Surveyed artifacts grouped by label for closest-artifact queries."""

    def __init__(self, points: Sequence[SurveyedPoint]):
        self.points = list(points)
        self._by_label: Dict[str, Tuple[np.ndarray, np.ndarray]] = {}
        for label in sorted({p.label for p in self.points}):
            idx = np.array([i for i, p in enumerate(self.points) if p.label == label])
            xyz = np.array([self.points[i].position for i in idx], dtype=float)
            self._by_label[label] = (idx, xyz)

    @property
    def labels(self):
        return sorted(self._by_label)

    def has_label(self, label):
        return label in self._by_label

    def closest(self, label, position, dims=3):
        """(index, distance) of the closest `label` artifact, over the first `dims` axes.

        Ties go to the earlier artifact in the file.
        """
        idx, xyz = self._by_label[label]
        d = np.linalg.norm(xyz[:, :dims] - np.asarray(position, dtype=float)[:dims], axis=1)
        j = int(np.argmin(d))
        return int(idx[j]), float(d[j])


def _stats(errors):
    """(rmse, min, max) of a list, None for each when it is empty."""
    if not errors:
        return None, None, None
    e = np.asarray(errors, dtype=float)
    return float(math.sqrt(np.mean(e * e))), float(e.min()), float(e.max())


class Scorer:
    """Accumulates report results in the order they are decided."""

    def __init__(self, ground_truth: GroundTruth, threshold=5.0, mode='paper', report_limit=0,
                 thresholds=()):
        if mode not in MODES:
            raise ValueError('mode must be one of %s, not %r' % ('|'.join(MODES), mode))
        if not threshold > 0 or not all(t > 0 for t in thresholds):
            raise ValueError('thresholds must be positive, not %r' % ((threshold,) + tuple(thresholds),))
        if report_limit < 0:
            raise ValueError('report_limit must be >= 0 (0: no limit), not %r' % report_limit)
        self.ground_truth = ground_truth
        self.threshold = float(threshold)
        self.thresholds = sorted({float(t) for t in thresholds} | {self.threshold})
        self.report_limit = int(report_limit)
        self.mode = mode
        self.results: List[ReportResult] = []
        self._found = set()
        self._found_2d = set()

    def add_position(self, label, stamp_ns, position_darpa) -> ReportResult:
        """Score a report placed in the darpa frame."""
        if not self.ground_truth.has_label(label):
            return self.add_unknown(label, stamp_ns)
        p = tuple(float(c) for c in position_darpa)
        gi, err = self.ground_truth.closest(label, p, 3)
        gi2, err2 = self.ground_truth.closest(label, p, 2)
        over = self.budget_spent
        within = err <= self.threshold
        duplicate = within and gi in self._found
        scored = within and not over and not (self.mode == 'unique' and duplicate)
        scored_2d = (err2 <= self.threshold and not over
                     and not (self.mode == 'unique' and gi2 in self._found_2d))
        if scored:
            self._found.add(gi)
        if scored_2d:
            self._found_2d.add(gi2)
        if scored:
            reason = None
        elif over:
            reason = 'over the report budget of %d (%.3f m from surveyed %s #%d)' % (
                self.report_limit, err, label, gi)
        elif duplicate:
            reason = 'surveyed %s #%d was already found (unique mode)' % (label, gi)
        else:
            reason = '%.3f m from the closest surveyed %s (#%d), over the %.1f m threshold' % (
                err, label, gi, self.threshold)
        result = ReportResult(label, stamp_ns, p, gi, err, err2, scored,
                              SCORED if scored else MISSED, reason, gi2, scored_2d, over,
                              duplicate)
        self.results.append(result)
        return result

    def add_unknown(self, label, stamp_ns) -> ReportResult:
        """Record a report whose label has no surveyed artifact."""
        return self.add_unscored(label, stamp_ns, UNKNOWN_LABEL,
                                 'no surveyed artifact of type %r (surveyed: %s)'
                                 % (label, ', '.join(self.ground_truth.labels)))

    def add_unscored(self, label, stamp_ns, status, reason) -> ReportResult:
        """Record a report that could not be placed (`unaligned`, `no_transform`, ...)."""
        if status not in (UNALIGNED, NO_TRANSFORM, UNKNOWN_LABEL):
            raise ValueError('not an unscored status: %r' % status)
        result = ReportResult(label, stamp_ns, None, None, None, None, False, status, reason,
                              over_budget=self.budget_spent)
        self.results.append(result)
        return result

    @property
    def budget_spent(self):
        """True once `report_limit` reports have been made (every report spends one)."""
        return self.report_limit > 0 and len(self.results) >= self.report_limit

    def _count(self, threshold, two_d):
        """Scores at `threshold` under this scorer's mode and budget."""
        found, n = set(), 0
        for r in self.results:
            if not r.matched or r.over_budget:
                continue
            err, gi = (r.error_2d, r.gt_index_2d) if two_d else (r.error, r.gt_index)
            if err <= threshold and not (self.mode == 'unique' and gi in found):
                found.add(gi)
                n += 1
        return n

    def by_threshold(self):
        """{threshold text: {'score', 'score_2d'}} for every threshold, primary included."""
        return {'%g' % t: {'score': self._count(t, False), 'score_2d': self._count(t, True)}
                for t in self.thresholds}

    def _upto(self, result: Optional[ReportResult]):
        if result is None:
            return self.results
        for i, r in enumerate(self.results):
            if r is result:
                return self.results[:i + 1]
        raise ValueError('not a result of this scorer')

    def summary(self, upto: Optional[ReportResult] = None):
        """score, reports, rmse, min/max error and their 2-D versions, so far
        (or over the results up to and including `upto`)."""
        results = self._upto(upto)
        matched = [r for r in results if r.matched]
        rmse, lo, hi = _stats([r.error for r in matched])
        rmse2, lo2, hi2 = _stats([r.error_2d for r in matched])
        return {
            'score': sum(1 for r in results if r.scored),
            'reports': len(results),
            'rmse': rmse, 'min_error': lo, 'max_error': hi,
            'score_2d': sum(1 for r in results if r.scored_2d),
            'rmse_2d': rmse2, 'min_error_2d': lo2, 'max_error_2d': hi2,
            'matched': len(matched),
            'duplicates': sum(1 for r in results if r.duplicate),
        }

    def timeseries_row(self, result: ReportResult, relative_rmse=None):
        """The time-series line for `result`: its residuals and the stats up to it."""
        s = self.summary(upto=result)
        return [result.stamp_ns / 1e9, result.error, s['matched'], s['rmse'], s['min_error'],
                s['max_error'], result.error_2d, s['matched'], s['rmse_2d'], s['min_error_2d'],
                s['max_error_2d'], relative_rmse]
