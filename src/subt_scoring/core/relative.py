"""The SubT-Tunnel paper's relative metric, computed exactly (ROS-free, numpy only).

The relative metric scores a map without the entrance fiducials: it looks for the
label-consistent assignment of the artifact reports (positions in the SLAM `map`
frame) to the surveyed artifacts, together with the rigid transform (rotation and
translation, no scale) `T` that minimises

    SSE(a, T) = sum_i || T p_i - q_a(i) ||^2,        RMSE = sqrt(SSE / n),

where `a(i)` is a surveyed artifact with the label of report `i`. ARL's original tool
searched best-first on the RMSE of partial assignments; that is not a lower bound (the
RMSE of a set can drop when a well-fitting point is added), so it could return a worse
assignment than the best one, and its queue could grow without limit. Here the search
is a depth-first branch and bound with an admissible bound, so the answer is the
optimum (`exact=True`) unless a node or time limit stops it first (`exact=False`, with
the best assignment found so far).

The bound
---------
For a fixed assignment the best rigid fit has a closed form (Kabsch 1976, Umeyama
1991; Horn 1987 for the same value as the largest eigenvalue of his 4x4 matrix): with
the cross-covariance of the centred points H = sum (p - p_bar)(q - q_bar)^T and its
singular values s1 >= s2 >= s3,

    SSE*(S) = sum ||p - p_bar||^2 + sum ||q - q_bar||^2 - 2 (s1 + s2 + sign(det H) s3).

This holds for any rank of H: one pair gives 0, two pairs give
(|p1 - p2| - |q1 - q2|)^2 / 2, collinear sets give s2 = s3 = 0 (the sign is then
irrelevant). For a partial assignment S and any completion A of it,
SSE(A, T) >= SSE(S, T) for every T, since the extra pairs only add squared terms; hence
SSE*(A) >= SSE*(S): the optimal SSE of the partial assignment is a lower bound on every
completion (admissible), and a branch is pruned once it reaches the incumbent's SSE.
Every completion also assigns each still-unassigned report k to some candidate c of
its domain, so max_k min_c SSE*(S + (k, c)) is a lower bound as well (forward
checking); and a candidate with SSE*(S + (k, c)) >= incumbent cannot be part of a
strictly better completion, so it is removed from k's domain for the whole subtree.
A report whose domain empties prunes the node.

The bounds are evaluated from running sums (count, sum p, sum q, sum p q^T, sum |p|^2,
sum |q|^2), in coordinates centred on the data to limit cancellation, all candidates
of a node at once with numpy's batched SVD. Pruning only fires when a bound exceeds
the incumbent by more than a rounding margin, so rounding cannot cut the optimum.

These bounds use a numpy Kabsch of this module rather than the package's C++ Umeyama
(`subt_scoring.core.alignment.umeyama`): inside the search most partial sets have one or
two pairs or are collinear, which the C++ fit (a fiducial alignment, which must refuse
degenerate geometry) rejects, while here their optimal SSE is exactly what is needed.
The final transform is computed with the same numpy Kabsch on the final assignment:
for non-degenerate sets it is the same least-squares optimum the C++ Umeyama returns
(the tests check this); for degenerate final sets (1 or 2 reports, or all collinear)
it is one of the optimal transforms (the rotation about the line is then free).

Search order
------------
The incumbent comes first: ICP-style iterations (nearest same-label candidate under
the current transform, then re-fit) started from the previous answer's transform when
one is given (`warm_start`), and from the best-fitting candidate triples of three
spread-out, few-candidate reports. Then the search branches on one report at a time:
reports with a single remaining candidate first; for the first three levels the report
that is farthest from the centroid / the first point / the line through the first two
(divided by its number of candidates), so the partial transform is pinned down early;
afterwards the report with the fewest remaining candidates, ties to the one whose
best candidate fits worst (fail first). Candidates are tried in the order of their
bound (their residual under the partial fit). When every remaining report has a
single candidate left, that completion is evaluated directly.

Conventions
-----------
- Reports whose label has no surveyed artifact are skipped: their assignment is None
  and they do not count in n.
- n = 0 (nothing to align): rmse is None, sse 0, T the identity.
  n = 1: sse 0, T the translation onto the candidate chosen (any candidate is optimal).
  n = 2: sse = (|p1 - p2| - |q1 - q2|)^2 / 2 minimised over the candidates.
- `one_to_one=True` lets each surveyed artifact be used by at most one report; when a
  label has more reports than surveyed artifacts no such assignment exists and
  `InfeasibleAssignment` is raised.
- Among assignments of equal SSE the one returned is whichever the search met first.
"""

import math
import time
from dataclasses import dataclass
from itertools import islice, product
from typing import List, Optional, Sequence

import numpy as np

from ..errors import SubtScoringError
from ..formats import SurveyedPoint

__all__ = ['RelativeResult', 'InfeasibleAssignment', 'relative_metric', 'kabsch',
           'assignment_sse']

#: Relative rounding margin of the bound comparisons (times the data's squared scale).
_MARGIN = 1e-10
#: ICP iterations per seed, and how many candidate triples seed the incumbent.
_ICP_ITERATIONS = 20
_SEED_TRIPLES = 6
#: At most this many candidate triples are fitted when choosing the seeds.
_SEED_COMBOS = 4096


class InfeasibleAssignment(SubtScoringError):
    """No one-to-one assignment exists (a label has more reports than surveyed artifacts)."""


@dataclass
class RelativeResult:
    """The relative metric of a set of reports.

    `assignment[i]` is the ground-truth index (0-based, file order) report `i` is
    assigned to, None for a skipped report (label not surveyed). `T` (4x4) maps
    map-frame points onto the surveyed (darpa-like) frame: q ~ T p. `sse` is the sum
    of squared distances (m^2) over the `n` assigned reports, `rmse` = sqrt(sse / n)
    (None when n = 0). `exact` is False when a node or time limit stopped the search
    before the optimum was proven; `nodes` counts the search nodes expanded.
    """
    rmse: Optional[float]
    sse: float
    assignment: List[Optional[int]]
    T: np.ndarray
    exact: bool
    nodes: int

    @property
    def n(self):
        """Number of reports that took part (not skipped)."""
        return sum(1 for a in self.assignment if a is not None)


def kabsch(P, Q):
    """(R, t, sse) of the rigid fit minimising sum ||R p + t - q||^2, for any rank.

    `P`, `Q` are (n, 3). Works for n = 0, 1, 2 and collinear points (the rotation is
    then one of the optimal ones). The SSE is summed from the residuals.
    """
    P = np.asarray(P, dtype=float).reshape(-1, 3)
    Q = np.asarray(Q, dtype=float).reshape(-1, 3)
    if len(P) == 0:
        return np.eye(3), np.zeros(3), 0.0
    pc, qc = P.mean(axis=0), Q.mean(axis=0)
    H = (P - pc).T.dot(Q - qc)
    U, _, Vt = np.linalg.svd(H)
    d = 1.0 if np.linalg.det(Vt.T.dot(U.T)) >= 0 else -1.0
    R = (Vt.T * np.array([1.0, 1.0, d])).dot(U.T)
    t = qc - R.dot(pc)
    r = P.dot(R.T) + t - Q
    return R, t, float(np.sum(r * r))


def _batched_sse(P, Q):
    """Optimal rigid-fit SSE of one point set `P` (m, 3) onto each of `Q` (C, m, 3)."""
    A = P - P.mean(axis=0)
    B = Q - Q.mean(axis=1, keepdims=True)
    H = np.einsum('mi,cmj->cij', A, B)
    s = np.linalg.svd(H, compute_uv=False)
    sign = np.sign(np.linalg.det(H))
    spread = np.sum(A * A) + np.sum(B * B, axis=(1, 2))
    return np.maximum(spread - 2.0 * (s[:, 0] + s[:, 1] + sign * s[:, 2]), 0.0)


def _matrix(R, t):
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def _ground_truth_points(ground_truth):
    points = getattr(ground_truth, 'points', ground_truth)
    labels, xyz = [], []
    for p in points:
        if not isinstance(p, SurveyedPoint):
            raise TypeError('ground truth must be a GroundTruth or SurveyedPoints, got %r' % (p,))
        labels.append(p.label)
        xyz.append(p.position)
    return labels, np.asarray(xyz, dtype=float).reshape(-1, 3)


def _report(item):
    if hasattr(item, 'label') and hasattr(item, 'position'):
        label, position = item.label, item.position
    else:
        label, position = item
    p = np.asarray(position, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError('a report position must be 3 finite numbers, got %r' % (position,))
    return label, p


def assignment_sse(reports, ground_truth, assignment):
    """Optimal rigid-fit SSE of a given assignment (None entries skipped)."""
    _, gt = _ground_truth_points(ground_truth)
    pairs = [(_report(r)[1], gt[a]) for r, a in zip(reports, assignment) if a is not None]
    if not pairs:
        return 0.0
    return kabsch([p for p, _ in pairs], [q for _, q in pairs])[2]


class _Stop(Exception):
    """A node or time limit was reached."""


class _Search:
    """Branch and bound over R reports (positions P, centred) and their candidate pairs."""

    def __init__(self, P, Q, candidates, one_to_one, node_limit, deadline):
        self.P, self.Q = P, Q
        self.R = len(P)
        self.one_to_one = one_to_one
        self.node_limit = node_limit
        self.deadline = deadline
        # candidate pairs, grouped by report
        self.pr = np.array([i for i, c in enumerate(candidates) for _ in c], dtype=int)
        self.pg = np.array([g for c in candidates for g in c], dtype=int)
        self.pp = P[self.pr]
        self.pq = Q[self.pg]
        self.pouter = self.pp[:, :, None] * self.pq[:, None, :]
        self.pp2 = np.sum(self.pp ** 2, axis=1)
        self.pq2 = np.sum(self.pq ** 2, axis=1)
        self.starts = np.searchsorted(self.pr, np.arange(self.R))
        scale = float(np.sum(P ** 2) + self.R * np.max(np.sum(Q[self.pg] ** 2, axis=1)))
        self.margin = _MARGIN * max(scale, 1e-300)
        self.best_sse = math.inf
        self.best = None
        self.nodes = 0

    # -- incumbent ---------------------------------------------------------------

    def _nearest(self, R, t):
        """Assignment (gt per report) of each report to a candidate under (R, t)."""
        r = self.pp.dot(R.T) + t - self.pq
        d2 = np.sum(r * r, axis=1)
        if not self.one_to_one:
            order = np.lexsort((d2, self.pr))
            return self.pg[order[self.starts]]
        out = np.full(self.R, -1)
        used = set()
        for k in np.argsort(d2, kind='stable'):
            i, g = self.pr[k], self.pg[k]
            if out[i] < 0 and g not in used:
                out[i] = g
                used.add(g)
        return out

    def offer(self, assign):
        """Make `assign` (gt per report) the incumbent if its optimal SSE is lower."""
        R, t, sse = kabsch(self.P, self.Q[assign])
        if sse < self.best_sse:
            self.best_sse, self.best = sse, np.array(assign)
        return R, t, sse

    def icp(self, R, t):
        """Alternate nearest-candidate assignment and re-fit until the assignment repeats."""
        seen = set()
        for _ in range(_ICP_ITERATIONS):
            assign = self._nearest(R, t)
            key = assign.tobytes()
            if key in seen:
                break
            seen.add(key)
            R, t, _ = self.offer(assign)
            if self._late():
                break

    def _late(self):
        return self.deadline is not None and time.monotonic() > self.deadline

    def seed(self, warm):
        """Incumbent: ICP from `warm` (R, t), and from the best-fitting anchor triples."""
        if warm is not None:
            self.icp(*warm)
        if self.R <= 3:  # few enough to try every assignment outright
            for c in self._combos(list(range(self.R))):
                self.offer(c)
                if self._late():
                    break
            return
        anchors = self._anchors()
        combos = self._combos(anchors)
        if not len(combos):
            return
        sses = _batched_sse(self.P[anchors], self.Q[combos])
        for k in np.argsort(sses, kind='stable')[:_SEED_TRIPLES]:
            if self.best is not None and self._late():
                break
            R, t, _ = kabsch(self.P[anchors], self.Q[combos[k]])
            self.icp(R, t)

    def ensure_incumbent(self):
        if self.best is None:
            self.icp(np.eye(3), np.zeros(3))

    def _combos(self, reports):
        doms = [self.pg[self.pr == i] for i in reports]
        combos = (c for c in product(*doms) if not self.one_to_one or len(set(c)) == len(c))
        combos = list(islice(combos, _SEED_COMBOS))
        return np.array(combos, dtype=int).reshape(-1, len(reports))

    def _anchors(self):
        """Three spread-out, few-candidate reports (the same rule as the first levels)."""
        counts = np.bincount(self.pr, minlength=self.R)
        chosen = []
        for _ in range(3):
            score = self._spread(chosen) / counts
            score[chosen] = -1.0
            chosen.append(int(np.argmax(score)))
        return chosen

    def _spread(self, chosen):
        P = self.P
        if not chosen:
            return np.linalg.norm(P - P.mean(axis=0), axis=1)
        a = P[chosen[0]]
        if len(chosen) == 1:
            return np.linalg.norm(P - a, axis=1)
        u = P[chosen[1]] - a
        nu = np.linalg.norm(u)
        if nu == 0:
            return np.linalg.norm(P - a, axis=1)
        u = u / nu
        v = P - a
        return np.linalg.norm(v - np.outer(v.dot(u), u), axis=1)

    # -- bounds --------------------------------------------------------------------

    def _bounds(self, state, idx):
        """SSE* of the partial assignment extended by each pair in `idx`."""
        n, sp, sq, M, spp, sqq, first = state
        if n == 0:
            return np.zeros(len(idx))
        if n == 1:  # two pairs: (|p1 - p2| - |q1 - q2|)^2 / 2
            dp = np.linalg.norm(self.pp[idx] - first[0], axis=1)
            dq = np.linalg.norm(self.pq[idx] - first[1], axis=1)
            return 0.5 * (dp - dq) ** 2
        n1 = n + 1.0
        sp1 = sp + self.pp[idx]
        sq1 = sq + self.pq[idx]
        H = (M + self.pouter[idx]) - sp1[:, :, None] * sq1[:, None, :] / n1
        spread = (spp + self.pp2[idx] - np.sum(sp1 ** 2, axis=1) / n1
                  + sqq + self.pq2[idx] - np.sum(sq1 ** 2, axis=1) / n1)
        s = np.linalg.svd(H, compute_uv=False)
        sign = np.sign(np.linalg.det(H))
        return np.maximum(spread - 2.0 * (s[:, 0] + s[:, 1] + sign * s[:, 2]), 0.0)

    def _add(self, state, k):
        n, sp, sq, M, spp, sqq, first = state
        if n == 0:
            first = (self.pp[k], self.pq[k])
        return (n + 1, sp + self.pp[k], sq + self.pq[k], M + self.pouter[k],
                spp + self.pp2[k], sqq + self.pq2[k], first)

    # -- search --------------------------------------------------------------------

    def _tick(self):
        self.nodes += 1
        if self.node_limit is not None and self.nodes > self.node_limit:
            raise _Stop()
        if self.deadline is not None and time.monotonic() > self.deadline:
            raise _Stop()

    def run(self):
        state = (0, np.zeros(3), np.zeros(3), np.zeros((3, 3)), 0.0, 0.0, None)
        alive = np.ones(len(self.pr), dtype=bool)
        self._node(state, alive, np.full(self.R, -1), [])

    def _node(self, state, alive, assign, order):
        self._tick()
        idx = np.flatnonzero(alive)
        b = self._bounds(state, idx)
        limit = self.best_sse + self.margin
        keep = b < limit
        idx, b = idx[keep], b[keep]
        free = assign < 0
        counts = np.bincount(self.pr[idx], minlength=self.R)
        if np.any(counts[free] == 0):
            return
        if np.all(counts[free] == 1):  # a single completion is left
            full = assign.copy()
            full[self.pr[idx]] = self.pg[idx]
            if not self.one_to_one or len(set(full.tolist())) == self.R:
                self.offer(full)
                return
        n = state[0]
        cand = np.flatnonzero(free)
        forced = cand[counts[cand] == 1]
        if len(forced):
            k = int(forced[0])
        elif n < 3:
            score = self._spread(order)[cand] / counts[cand]
            k = int(cand[np.argmax(score)])
        else:
            c = counts[cand]
            minb = np.full(self.R, np.inf)
            np.minimum.at(minb, self.pr[idx], b)
            best = cand[c == c.min()]
            k = int(best[np.argmax(minb[best])])
        mine = self.pr[idx] == k
        kidx, kb = idx[mine], b[mine]
        rest = np.zeros_like(alive)
        rest[idx[~mine]] = True
        for j in np.argsort(kb, kind='stable'):
            if not kb[j] < self.best_sse + self.margin:  # the incumbent may have improved
                break
            pair = kidx[j]
            child = rest
            if self.one_to_one:
                child = rest & (self.pg != self.pg[pair])
            assign[k] = self.pg[pair]
            self._node(self._add(state, pair), child, assign, order + [k])
            assign[k] = -1


def relative_metric(reports: Sequence, ground_truth, one_to_one: bool = False,
                    node_limit: Optional[int] = None, time_limit_s: Optional[float] = 2.0,
                    warm_start: Optional[RelativeResult] = None) -> RelativeResult:
    """The relative metric of `reports` against `ground_truth` (see the module docstring).

    `reports`: a sequence of (label, position) pairs, or of objects with `label` and
    `position` attributes; positions (3,) in the SLAM map frame, metres.
    `ground_truth`: a `subt_scoring.core.scoring.GroundTruth` or a list of `SurveyedPoint`.
    `one_to_one`: each surveyed artifact serves at most one report
    (`InfeasibleAssignment` when impossible).
    `node_limit`, `time_limit_s` (None for no limit): past either, the best assignment
    found so far is returned with `exact=False`.
    `warm_start`: a previous result (e.g. on the reports before the latest one); its
    transform seeds the incumbent. It only speeds the search up; the answer is the same.
    """
    start = time.monotonic()
    gt_labels, gt = _ground_truth_points(ground_truth)
    items = [_report(r) for r in reports]
    by_label = {}
    for j, label in enumerate(gt_labels):
        by_label.setdefault(label, []).append(j)
    used = [i for i, (label, _) in enumerate(items) if label in by_label]
    assignment: List[Optional[int]] = [None] * len(items)
    if not used:
        return RelativeResult(None, 0.0, assignment, np.eye(4), True, 0)
    if one_to_one:
        wanted = {}
        for i in used:
            wanted[items[i][0]] = wanted.get(items[i][0], 0) + 1
        over = ['%s: %d reports, %d surveyed' % (l, c, len(by_label[l]))
                for l, c in sorted(wanted.items()) if c > len(by_label[l])]
        if over:
            raise InfeasibleAssignment('no one-to-one assignment: ' + '; '.join(over))
    P0 = np.array([items[i][1] for i in used])
    candidates = [by_label[items[i][0]] for i in used]
    mp = P0.mean(axis=0)
    mq = gt[sorted({g for c in candidates for g in c})].mean(axis=0)
    P, Q = P0 - mp, gt - mq
    deadline = None if time_limit_s is None else start + float(time_limit_s)
    search = _Search(P, Q, candidates, one_to_one, node_limit, deadline)
    warm = None
    if warm_start is not None and warm_start.T is not None:
        Tw = np.asarray(warm_start.T, dtype=float)
        Rw = Tw[:3, :3]
        warm = (Rw, Rw.dot(mp) + Tw[:3, 3] - mq)
    search.seed(warm)
    search.ensure_incumbent()
    exact = True
    try:
        search.run()
    except _Stop:
        exact = False
    best = search.best
    R, t, sse = kabsch(P0, gt[best])
    for i, g in zip(used, best):
        assignment[i] = int(g)
    return RelativeResult(math.sqrt(sse / len(used)), sse, assignment, _matrix(R, t), exact,
                          search.nodes)
