#!/usr/bin/env python3
"""Benchmark of the exact relative metric (subt_scoring.core.relative), one line per case.

Run after `source .ws/devel/setup.bash` with the workspace's Python:
    .venv/bin/python3 bench/bench_relative.py [--seeds 20]

Cases (ground truth: the 20 surveyed artifacts of ground_truth/gt_sr_B.txt; the reports
are the artifacts moved by a random rigid motion plus isotropic Gaussian noise, sigma
per axis; times are wall-clock per call, median and max over the seeds):
  20/20          20 reports, one per artifact, sigma 0.5 m
  20/20 1-1      the same with one_to_one=True
  40/20          40 reports (every artifact twice, second loop in random order)
  incremental    the scoring node's pattern: one call per report on the reports so far
                 (1..40), warm-started from the previous answer; time of the whole run
  noisy 20/20    sigma 2 m, with a 5 % scale error (a poor map)
  8 reports      8 random artifacts: brute force (every label-consistent assignment,
                 batched numpy Kabsch) vs branch and bound, and their time ratio
"""

import argparse
import itertools
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
try:
    import subt_scoring  # noqa: F401  (the sourced workspace)
except ImportError:
    sys.path.insert(0, os.path.join(HERE, '..', 'src'))

from subt_scoring.formats import read_ground_truth  # noqa: E402
from subt_scoring.core.relative import relative_metric  # noqa: E402

GT = read_ground_truth(os.path.join(HERE, '..', 'ground_truth', 'gt_sr_B.txt'))
Q = np.array([g.position for g in GT])


def rotation(rng):
    q = rng.normal(size=4)
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def moved(seed, order, sigma, scale=1.0):
    """Reports of the artifacts in `order`, in a map frame: R^T (scale * q + noise - t)."""
    rng = np.random.default_rng(seed)
    R, t = rotation(rng), rng.uniform(-200, 200, 3)
    if callable(order):
        order = order(rng)
    return [(GT[j].label, R.T.dot(scale * Q[j] + rng.normal(0, sigma, 3) - t)) for j in order], \
        list(order)


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def brute_force(reports):
    cands = [[j for j, g in enumerate(GT) if g.label == label] for label, _ in reports]
    combos = np.array(list(itertools.product(*cands)))
    P = np.array([p for _, p in reports])
    A = P - P.mean(axis=0)
    best = (np.inf, None)
    for chunk in np.array_split(combos, max(1, len(combos) // 8192)):
        B = Q[chunk]
        B = B - B.mean(axis=1, keepdims=True)
        H = np.einsum('ni,cnj->cij', A, B)
        U, _, Vt = np.linalg.svd(H)
        d = np.sign(np.linalg.det(np.matmul(np.swapaxes(Vt, 1, 2), np.swapaxes(U, 1, 2))))
        D = np.ones((len(chunk), 3))
        D[:, 2] = d
        R = np.matmul(np.swapaxes(Vt, 1, 2) * D[:, None, :], np.swapaxes(U, 1, 2))
        r = np.einsum('cij,nj->cni', R, A) - B
        sse = np.sum(r * r, axis=(1, 2))
        k = int(np.argmin(sse))
        if sse[k] < best[0]:
            best = (float(sse[k]), tuple(int(g) for g in chunk[k]))
    return best, len(combos)


def line(name, times, nodes, extra=''):
    t = np.array(times) * 1e3
    print('%-12s median %7.1f ms  max %7.1f ms  nodes median %5d max %5d%s'
          % (name, np.median(t), t.max(), np.median(nodes), max(nodes), extra))


def case(name, seeds, order, sigma, scale=1.0, **kw):
    times, nodes, exact, right = [], [], 0, 0
    for s in seeds:
        reports, truth = moved(s, order, sigma, scale)
        dt, r = timed(lambda: relative_metric(reports, GT, **kw))
        times.append(dt)
        nodes.append(r.nodes)
        exact += r.exact
        right += r.assignment == truth
    line(name, times, nodes, '  exact %d/%d  true assignment %d/%d'
         % (exact, len(seeds), right, len(seeds)))


def incremental(seeds):
    times, nodes, exact = [], [], 0
    for s in seeds:
        reports, _ = moved(s, lambda rng: list(range(20)) + list(rng.permutation(20)), 0.5)
        t0 = time.perf_counter()
        previous, total = None, 0
        ok = True
        for k in range(1, len(reports) + 1):
            previous = relative_metric(reports[:k], GT, warm_start=previous)
            total += previous.nodes
            ok &= previous.exact
        times.append(time.perf_counter() - t0)
        nodes.append(total)
        exact += ok
    line('incremental', times, nodes, '  (40 calls per run; all exact %d/%d)'
         % (exact, len(seeds)))


def versus_brute_force(seeds):
    ratios, bb_times, bf_times, agree = [], [], [], 0
    counts = []
    for s in seeds:
        reports, _ = moved(s, lambda rng: list(rng.permutation(20)[:8]), 0.5)
        t_bf, (best, count) = timed(lambda: brute_force(reports))
        t_bb, r = timed(lambda: relative_metric(reports, GT))
        bf_times.append(t_bf)
        bb_times.append(t_bb)
        ratios.append(t_bf / t_bb)
        counts.append(count)
        agree += abs(r.sse - best[0]) <= 1e-9 * max(best[0], 1.0)
    print('8 reports    brute force median %.1f ms (%d-%d assignments), branch and bound '
          'median %.1f ms, ratio median %.0fx min %.0fx, same SSE %d/%d'
          % (np.median(bf_times) * 1e3, min(counts), max(counts), np.median(bb_times) * 1e3,
             np.median(ratios), min(ratios), agree, len(seeds)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seeds', type=int, default=20)
    args = ap.parse_args()
    seeds = range(args.seeds)
    relative_metric(moved(0, range(20), 0.5)[0], GT)  # warm up numpy
    case('20/20', seeds, range(20), 0.5)
    case('20/20 1-1', seeds, range(20), 0.5, one_to_one=True)
    case('40/20', seeds, lambda rng: list(range(20)) + list(rng.permutation(20)), 0.5)
    incremental(seeds)
    case('noisy 20/20', seeds, range(20), 2.0, scale=1.05)
    versus_brute_force(seeds)


if __name__ == '__main__':
    main()
