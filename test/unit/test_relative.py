"""The exact relative metric (subt_scoring.core.relative) against independent references.

The references here are written separately from the module: a brute force that
enumerates every label-consistent assignment and fits each with its own batched SVD
(residuals summed from the fitted transform), the closed forms of the small cases,
and a model of the original tool's best-first search on partial RMSE.
"""

import heapq
import itertools
import math
import os

import numpy as np
import pytest

from subt_scoring.errors import AlignmentError
from subt_scoring.formats import SurveyedPoint, read_ground_truth
from subt_scoring.core.relative import (InfeasibleAssignment, RelativeResult, assignment_sse,
                                        relative_metric)
from subt_scoring.core.scoring import GroundTruth

REPO = os.path.join(os.path.dirname(__file__), '..', '..')
GT_SR_B = os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt')


# -- references -----------------------------------------------------------------

def fit_sse(P, Q):
    """Batched rigid fit: P (A, n, 3) onto Q (A, n, 3) -> SSE (A,), from the residuals."""
    P = np.asarray(P, dtype=float)
    Q = np.asarray(Q, dtype=float)
    pc, qc = P.mean(axis=1, keepdims=True), Q.mean(axis=1, keepdims=True)
    H = np.einsum('ani,anj->aij', P - pc, Q - qc)
    U, _, Vt = np.linalg.svd(H)
    V = np.swapaxes(Vt, 1, 2)
    d = np.sign(np.linalg.det(np.matmul(V, np.swapaxes(U, 1, 2))))
    d[d == 0] = 1.0
    D = np.zeros((len(P), 3, 3))
    D[:, 0, 0] = D[:, 1, 1] = 1.0
    D[:, 2, 2] = d
    R = np.matmul(np.matmul(V, D), np.swapaxes(U, 1, 2))
    t = qc[:, 0] - np.einsum('aij,aj->ai', R, pc[:, 0])
    r = np.einsum('aij,anj->ani', R, P) + t[:, None, :] - Q
    return np.sum(r * r, axis=(1, 2))


def brute_force(reports, gt, one_to_one=False):
    """(best SSE, every assignment within 1e-9 of it) over all label-consistent assignments."""
    cands = [[j for j, g in enumerate(gt) if g.label == label] for label, _ in reports]
    combos = [c for c in itertools.product(*cands)
              if not one_to_one or len(set(c)) == len(c)]
    combos = np.array(combos, dtype=int)
    P = np.array([p for _, p in reports], dtype=float)
    Q = np.array([g.position for g in gt], dtype=float)
    sses = np.concatenate([fit_sse(np.broadcast_to(P, (len(chunk),) + P.shape), Q[chunk])
                           for chunk in np.array_split(combos, max(1, len(combos) // 8192))])
    best = float(sses.min())
    ties = {tuple(int(g) for g in combos[k]) for k in np.flatnonzero(sses <= best + 1e-9 * max(best, 1.0))}
    return best, ties


def best_first(reports, gt):
    """The original tool's search: best-first on the RMSE of partial assignments, reports
    taken in the given order; the first complete assignment popped is the answer."""
    P = np.array([p for _, p in reports], dtype=float)
    Q = np.array([g.position for g in gt], dtype=float)
    cands = [[j for j, g in enumerate(gt) if g.label == label] for label, _ in reports]
    heap = [(0.0, ())]
    while heap:
        _, a = heapq.heappop(heap)
        if len(a) == len(P):
            return a
        for j in cands[len(a)]:
            b = a + (j,)
            sse = fit_sse(P[None, :len(b)], Q[None, list(b)])[0]
            heapq.heappush(heap, (math.sqrt(sse / len(b)), b))


def random_rotation(rng):
    q = rng.normal(size=4)
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def random_instance(rng, n, one_to_one):
    """Random ground truth (2-5 labels, 2-4 artifacts each) and n noisy reports moved by a
    random rigid motion (n is capped by the artifacts when one_to_one)."""
    gt = []
    for k in range(int(rng.integers(2, 6))):
        for _ in range(int(rng.integers(2, 5))):
            gt.append(SurveyedPoint('label%d' % k, tuple(rng.uniform(-40, 40, 3))))
    if one_to_one:
        seen = rng.permutation(len(gt))[:n]
    else:
        seen = rng.integers(0, len(gt), n)
    R, t = random_rotation(rng), rng.uniform(-100, 100, 3)
    noise = rng.choice([0.3, 2.0, 8.0])
    reports = []
    for j in seen:
        q = np.array(gt[j].position) + rng.normal(0, noise, 3)
        reports.append((gt[j].label, R.T.dot(q - t)))  # map = R^T (darpa - t)
    return reports, gt


def check_result(r, reports, gt):
    """The result is self-consistent: labels match, T realises sse, rmse = sqrt(sse/n)."""
    P, Q = [], []
    for (label, p), a in zip(reports, r.assignment):
        if a is not None:
            assert gt[a].label == label
            P.append(p)
            Q.append(gt[a].position)
    P, Q = np.array(P), np.array(Q)
    T = np.asarray(r.T)
    assert T.shape == (4, 4) and np.allclose(T[3], [0, 0, 0, 1])
    assert np.allclose(T[:3, :3].dot(T[:3, :3].T), np.eye(3), atol=1e-9)
    assert np.linalg.det(T[:3, :3]) > 0
    res = P.dot(T[:3, :3].T) + T[:3, 3] - Q
    assert np.sum(res * res) == pytest.approx(r.sse, rel=1e-9, abs=1e-9)
    assert r.rmse == pytest.approx(math.sqrt(r.sse / len(P)), rel=1e-12, abs=1e-12)
    assert fit_sse(P[None], Q[None])[0] == pytest.approx(r.sse, rel=1e-9, abs=1e-9)


# -- optimality ----------------------------------------------------------------

@pytest.mark.parametrize('one_to_one', [False, True])
def test_matches_brute_force(one_to_one):
    rng = np.random.default_rng(20200 + one_to_one)
    sizes = [8] * 12 + list(rng.integers(1, 9, 48))
    for case, n in enumerate(sizes):
        reports, gt = random_instance(rng, int(n), one_to_one)
        r = relative_metric(reports, gt, one_to_one=one_to_one, time_limit_s=None)
        best, ties = brute_force(reports, gt, one_to_one)
        assert r.exact, case
        assert r.sse == pytest.approx(best, rel=1e-9, abs=1e-9), case
        assert tuple(r.assignment) in ties, case
        check_result(r, reports, gt)
        if one_to_one:
            assert len(set(r.assignment)) == len(r.assignment)


def test_one_to_one_differs_from_many_to_one():
    gt = [SurveyedPoint('drill', (0.0, 0.0, 0.0)), SurveyedPoint('drill', (30.0, 0.0, 0.0)),
          SurveyedPoint('survivor', (0.0, 20.0, 0.0)), SurveyedPoint('backpack', (0.0, 0.0, 15.0))]
    reports = [('drill', (0.0, 0.0, 0.0)), ('drill', (0.5, 0.0, 0.0)),
               ('survivor', (0.0, 20.0, 0.0)), ('backpack', (0.0, 0.0, 15.0))]
    many = relative_metric(reports, gt)
    assert many.assignment == [0, 0, 2, 3] and many.sse < 0.25
    one = relative_metric(reports, gt, one_to_one=True)
    assert one.assignment[0] != one.assignment[1] and sorted(one.assignment[:2]) == [0, 1]
    assert one.sse == pytest.approx(brute_force(reports, gt, True)[0], rel=1e-9)
    assert one.sse > many.sse


def test_best_first_on_partial_rmse_is_wrong_here():
    # The original search on this instance: after `a` and `b` the true surveyed `b` has a
    # partial RMSE of 1.0 m (the report is 2 m too far from `a`) and the decoy 0 m; the
    # decoy's partial RMSE stays under 1.0 m (0.78, 0.69, 0.87) down to its complete
    # assignment (0.81 m), which is popped before the true branch is ever expanded,
    # although the true assignment completes at 0.69 m.
    gt = [SurveyedPoint('a', (0.0, 0.0, 0.0)), SurveyedPoint('b', (10.0, 0.0, 0.0)),
          SurveyedPoint('b', (11.74, 2.5, 0.0)), SurveyedPoint('c', (0.0, 10.0, 0.0)),
          SurveyedPoint('d', (0.0, 0.0, 10.0)), SurveyedPoint('e', (10.0, 10.0, 0.0)),
          SurveyedPoint('f', (5.0, 5.0, 8.0))]
    reports = [('a', (0.0, 0.0, 0.0)), ('b', (12.0, 0.0, 0.0)), ('c', (0.0, 10.0, 0.0)),
               ('d', (0.0, 0.0, 10.0)), ('e', (10.0, 10.0, 0.0)), ('f', (5.0, 5.0, 8.0))]
    original = best_first(reports, gt)
    assert original == (0, 2, 3, 4, 5, 6)
    original_sse = assignment_sse(reports, gt, original)
    r = relative_metric(reports, gt)
    assert r.exact and r.assignment == [0, 1, 3, 4, 5, 6]
    best, _ = brute_force(reports, gt)
    assert r.sse == pytest.approx(best, rel=1e-9)
    assert math.sqrt(original_sse / 6) > 0.8 and r.rmse < 0.7


# -- a known motion --------------------------------------------------------------

def sr_b_moved(rng, noise, order=None):
    gt = read_ground_truth(GT_SR_B)
    R, t = random_rotation(rng), rng.uniform(-200, 200, 3)
    order = list(range(len(gt))) if order is None else order
    reports = [(gt[j].label, R.T.dot(np.array(gt[j].position) + rng.normal(0, noise, 3) - t))
               for j in order]
    return gt, reports, R, t, order


@pytest.mark.parametrize('one_to_one', [False, True])
def test_random_motion_recovered(one_to_one):
    rng = np.random.default_rng(11)
    for _ in range(5):
        noise = 0.05
        gt, reports, R, t, order = sr_b_moved(rng, noise, list(rng.permutation(20)))
        r = relative_metric(reports, GroundTruth(gt),
                            one_to_one=one_to_one)
        assert r.exact and r.assignment == order
        T = np.asarray(r.T)
        # T maps map onto darpa: the inverse of darpa -> map, i.e. (R, t) itself
        angle = np.degrees(np.arccos(np.clip((np.trace(T[:3, :3].dot(R.T)) - 1) / 2, -1, 1)))
        assert angle < 0.2
        assert np.linalg.norm(T[:3, 3] - t) < 0.5  # t is far from the points: lever arm
        centre = np.mean([g.position for g in gt], axis=0)
        moved = R.T.dot(centre - t)
        assert np.linalg.norm(T[:3, :3].dot(moved) + T[:3, 3] - centre) < 0.1
        assert 0.5 * noise * math.sqrt(3) < r.rmse < 1.5 * noise * math.sqrt(3)
        check_result(r, reports, gt)


def test_final_transform_matches_cpp_umeyama():
    try:
        from subt_scoring.core.alignment import umeyama
        umeyama(np.eye(3), np.eye(3))
    except AlignmentError as e:
        pytest.skip(str(e))
    rng = np.random.default_rng(5)
    gt, reports, _, _, order = sr_b_moved(rng, 0.5)
    r = relative_metric(reports, gt)
    src = np.array([p for _, p in reports])
    dst = np.array([gt[a].position for a in r.assignment])
    assert np.allclose(np.asarray(r.T), umeyama(src, dst), atol=1e-8)


def test_every_artifact_twice_and_warm_start():
    # the scoring node's pattern: called after every report, warm-started from the last
    rng = np.random.default_rng(3)
    order = list(range(20)) + list(rng.permutation(20))
    gt, reports, _, _, _ = sr_b_moved(rng, 0.5, order)
    previous = None
    for k in range(1, len(reports) + 1):
        warm = relative_metric(reports[:k], gt, warm_start=previous)
        cold = relative_metric(reports[:k], gt)
        assert warm.exact and cold.exact
        assert warm.sse == pytest.approx(cold.sse, rel=1e-9, abs=1e-9)
        previous = warm
    assert previous.assignment == order


# -- small and degenerate cases ------------------------------------------------------

def test_nothing_to_align():
    gt = [SurveyedPoint('drill', (1.0, 2.0, 3.0))]
    for reports in ([], [('robot', (0.0, 0.0, 0.0))]):
        r = relative_metric(reports, gt)
        assert r.rmse is None and r.sse == 0.0 and r.exact and r.n == 0
        assert r.assignment == [None] * len(reports) and np.allclose(r.T, np.eye(4))


def test_one_report():
    gt = [SurveyedPoint('drill', (1.0, 2.0, 3.0)), SurveyedPoint('drill', (50.0, 2.0, 3.0)),
          SurveyedPoint('survivor', (7.0, 7.0, 7.0))]
    r = relative_metric([('drill', (10.0, -4.0, 0.5))], gt)
    assert r.sse == 0.0 and r.rmse == 0.0 and r.assignment[0] in (0, 1)
    assert np.allclose(np.asarray(r.T)[:3, :3].dot([10.0, -4.0, 0.5]) + np.asarray(r.T)[:3, 3],
                       gt[r.assignment[0]].position)


def test_two_reports_closed_form():
    rng = np.random.default_rng(8)
    for _ in range(20):
        gt = [SurveyedPoint(l, tuple(rng.uniform(-20, 20, 3))) for l in 'aaabb']
        p1, p2 = rng.uniform(-20, 20, (2, 3))
        reports = [('a', p1), ('b', p2)]
        closed = min((np.linalg.norm(p1 - p2)
                      - np.linalg.norm(np.subtract(gt[i].position, gt[j].position))) ** 2 / 2
                     for i in (0, 1, 2) for j in (3, 4))
        r = relative_metric(reports, gt)
        assert r.sse == pytest.approx(closed, rel=1e-9, abs=1e-12)
        check_result(r, reports, gt)


def test_collinear_reports():
    # reports on one line and artifacts on another: the optimum is the 1-D fit of the
    # centred positions along the lines, in either direction
    rng = np.random.default_rng(4)
    for _ in range(20):
        u, v = (x / np.linalg.norm(x) for x in rng.normal(size=(2, 3)))
        s = rng.uniform(-30, 30, 4)
        tq = rng.uniform(-30, 30, 4)
        labels = ['w', 'x', 'y', 'z']
        gt = [SurveyedPoint(l, tuple(5.0 + v * c)) for l, c in zip(labels, tq)]
        reports = [(l, -3.0 + u * c) for l, c in zip(labels, s)]
        a, b = s - s.mean(), tq - tq.mean()
        closed = min(np.sum((a - b) ** 2), np.sum((a + b) ** 2))
        r = relative_metric(reports, gt)
        assert r.sse == pytest.approx(closed, rel=1e-9, abs=1e-9)
        check_result(r, reports, gt)


def test_unknown_labels_skipped():
    gt = read_ground_truth(GT_SR_B)
    rng = np.random.default_rng(9)
    _, reports, _, _, order = sr_b_moved(rng, 0.1, list(range(6)))
    mixed = [reports[0], ('robot', (1.0, 2.0, 3.0))] + reports[1:] + [('rope', (0.0, 0.0, 0.0))]
    r = relative_metric(mixed, gt)
    assert r.assignment == [0, None, 1, 2, 3, 4, 5, None] and r.n == 6
    plain = relative_metric(reports, gt)
    assert r.sse == pytest.approx(plain.sse, rel=1e-12)


def test_report_objects_and_ground_truth_object():
    class Report:
        def __init__(self, label, position):
            self.label, self.position = label, position
    gt = read_ground_truth(GT_SR_B)
    rng = np.random.default_rng(1)
    _, reports, _, _, order = sr_b_moved(rng, 0.2, list(range(8)))
    r = relative_metric([Report(l, p) for l, p in reports], GroundTruth(gt))
    assert isinstance(r, RelativeResult) and r.assignment == order


def test_infeasible_one_to_one_and_bad_input():
    gt = [SurveyedPoint('drill', (0.0, 0.0, 0.0)), SurveyedPoint('survivor', (5.0, 0.0, 0.0))]
    reports = [('drill', (0.0, 0.0, 0.0)), ('drill', (1.0, 0.0, 0.0))]
    with pytest.raises(InfeasibleAssignment, match='drill: 2 reports, 1 surveyed'):
        relative_metric(reports, gt, one_to_one=True)
    assert relative_metric(reports, gt).assignment == [0, 0]
    with pytest.raises(ValueError):
        relative_metric([('drill', (0.0, float('nan'), 0.0))], gt)
    with pytest.raises(ValueError):
        relative_metric([('drill', (0.0, 0.0))], gt)


# -- limits ----------------------------------------------------------------------------

def hard_instance(rng, n=30):
    """One label, n surveyed artifacts and n reports of unrelated random positions."""
    gt = [SurveyedPoint('drill', tuple(rng.uniform(-50, 50, 3))) for _ in range(n)]
    reports = [('drill', rng.uniform(-50, 50, 3)) for _ in range(n)]
    return reports, gt


@pytest.mark.parametrize('one_to_one', [False, True])
def test_time_limit_returns_best_found(one_to_one):
    rng = np.random.default_rng(2)
    reports, gt = hard_instance(rng)
    r = relative_metric(reports, gt, one_to_one=one_to_one, time_limit_s=0.05)
    assert not r.exact and r.nodes > 0
    assert all(a is not None for a in r.assignment)
    if one_to_one:
        assert len(set(r.assignment)) == len(r.assignment)
    assert r.sse == pytest.approx(assignment_sse(reports, gt, r.assignment), rel=1e-9)
    check_result(r, reports, gt)


def test_node_limit():
    rng = np.random.default_rng(6)
    reports, gt = hard_instance(rng, 20)
    r = relative_metric(reports, gt, node_limit=50, time_limit_s=None)
    assert not r.exact and r.nodes <= 51
    check_result(r, reports, gt)
    # a limit the search does not reach leaves the answer exact
    rng = np.random.default_rng(6)
    gt, reports, _, _, order = sr_b_moved(rng, 0.5)
    r = relative_metric(reports, gt, node_limit=10000, time_limit_s=None)
    assert r.exact and r.assignment == order
