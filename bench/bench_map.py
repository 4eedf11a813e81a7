#!/usr/bin/env python3
"""Benchmark: map scoring (subt_scoring.maps.metrics) of a 5M-point map against a
10M-point ground truth, side by side with open3d's compute_point_cloud_distance.

The clouds are synthetic and deterministic (seed 20): the ground truth is 10 M points
uniformly on the walls, floor and ceiling of a straight 4 m x 3 m drift 1800 m long (a
survey of ~400 points/m^2); the map is 5 M points on the same surfaces over the first
1500 m (the rest unmapped), with 2 cm noise, and 2 % of them 0.5-3 m off into the drift
(a map's smears). Each measurement runs in its own process, which loads the two clouds
from .npy files and reports its time and its peak RSS (VmHWM, the loaded clouds' 360 MB
included):

- ours, no voxel filter: score_map(voxel=0): both k-d trees, both directions, the curve
  and the statistics; points per second = (map + ground truth points) / time
  (target >= 1 M points/s on a 2-core machine; peak RSS target < 2 GB);
- ours as the scorer runs by default: the same with the 5 cm voxel filter of both clouds;
- open3d (Debian python3-open3d), on the raw clouds: compute_point_cloud_distance map ->
  ground truth and ground truth -> map (its k-d tree, OpenMP), plus the conversion to
  its PointCloud; asserted equal to ours without the filter: the same coverage and
  deviation counts at every tolerance of the curve, every distance equal to within
  float32 rounding (ours caps the ground truth's at the curve's largest tolerance).

Run: `make bench`, or `.venv/bin/python3 bench/bench_map.py [--gt 10000000 --map 5000000]`.
"""

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, HERE)
try:
    import subt_scoring  # noqa: F401
except ImportError:
    sys.path.insert(0, os.path.join(REPO, 'src'))
from subt_scoring.maps import metrics  # noqa: E402

SEED = 20
WIDTH, HEIGHT, LENGTH, MAPPED = 4.0, 3.0, 1800.0, 1500.0


def surface(rng, n, length):
    """n points uniformly on the four faces of the drift (x 0..length, y +-WIDTH/2,
    z 0..HEIGHT), as a survey or a map of its walls, floor and ceiling."""
    perimeter = 2 * (WIDTH + HEIGHT)
    x = rng.uniform(0.0, length, n)
    s = rng.uniform(0.0, perimeter, n)
    y, z = np.empty(n), np.empty(n)
    floor = s < WIDTH
    wall1 = (s >= WIDTH) & (s < WIDTH + HEIGHT)
    ceiling = (s >= WIDTH + HEIGHT) & (s < 2 * WIDTH + HEIGHT)
    wall2 = s >= 2 * WIDTH + HEIGHT
    y[floor], z[floor] = s[floor] - WIDTH / 2, 0.0
    y[wall1], z[wall1] = WIDTH / 2, s[wall1] - WIDTH
    y[ceiling], z[ceiling] = WIDTH / 2 - (s[ceiling] - WIDTH - HEIGHT), HEIGHT
    y[wall2], z[wall2] = -WIDTH / 2, HEIGHT - (s[wall2] - 2 * WIDTH - HEIGHT)
    return np.stack([x, y, z], axis=1)


def make_clouds(directory, n_gt, n_map):
    rng = np.random.default_rng(SEED)
    gt = surface(rng, n_gt, LENGTH)
    np.save(os.path.join(directory, 'gt.npy'), gt)
    del gt
    m = surface(rng, n_map, MAPPED) + rng.normal(0.0, 0.02, (n_map, 3))
    k = n_map // 50
    off = rng.choice(n_map, k, replace=False)
    # towards the drift's axis by 0.5-3 m (smears into the free space)
    centre = np.array([0.0, 0.0, HEIGHT / 2])
    to_axis = centre - m[off]
    to_axis[:, 0] = 0.0
    to_axis /= np.maximum(np.linalg.norm(to_axis, axis=1, keepdims=True), 1e-9)
    m[off] += to_axis * rng.uniform(0.5, 3.0, k)[:, None]
    np.save(os.path.join(directory, 'map.npy'), m)


def peak_rss_mb():
    with open('/proc/self/status') as f:
        for line in f:
            if line.startswith('VmHWM:'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


def current_rss_mb():
    with open('/proc/self/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


def child(mode, directory):
    """One measurement in this process: prints a JSON line."""
    gt = np.load(os.path.join(directory, 'gt.npy'))
    m = np.load(os.path.join(directory, 'map.npy'))
    loaded = current_rss_mb()
    out = {'mode': mode, 'loaded_mb': loaded}
    tol = metrics.CURVE_TOLERANCES
    cpu = time.process_time()
    if mode in ('ours', 'ours_voxel'):
        t = time.perf_counter()
        r = metrics.score_map(m, gt, voxel=0.0 if mode == 'ours' else metrics.DEFAULT_VOXEL)
        out['seconds'] = time.perf_counter() - t
        out['metrics'] = r.metrics.to_json()
        if mode == 'ours':
            np.save(os.path.join(directory, 'ours_map_d.npy'), r.map_distances)
            np.save(os.path.join(directory, 'ours_gt_d.npy'), r.gt_distances)
            out['cap'] = r.gt_cap
    else:
        import open3d as o3d
        t = time.perf_counter()
        pm = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(m))
        pg = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(gt))
        out['convert_seconds'] = time.perf_counter() - t
        t = time.perf_counter()
        map_d = np.asarray(pm.compute_point_cloud_distance(pg))
        gt_d = np.asarray(pg.compute_point_cloud_distance(pm))
        out['seconds'] = time.perf_counter() - t
        out['counts'] = {str(t_): [int(np.count_nonzero(gt_d <= t_)),
                                   int(np.count_nonzero(map_d > t_))] for t_ in tol + (1.0,)}
        np.save(os.path.join(directory, 'o3d_map_d.npy'), map_d)
        np.save(os.path.join(directory, 'o3d_gt_d.npy'), gt_d)
    out['cpu_seconds'] = time.process_time() - cpu
    out['peak_mb'] = peak_rss_mb()
    print(json.dumps(out))


def measure(mode, directory):
    proc = subprocess.run([sys.executable, os.path.abspath(__file__), '--child', mode,
                           directory], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True)
    if proc.returncode != 0:
        return None, proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else \
            'exit %d' % proc.returncode
    return json.loads(proc.stdout.strip().splitlines()[-1]), None


def compare(directory, ours, cap, o3d_counts, n_gt, n_map):
    """Assert open3d's and our answers equal; returns the largest distance difference."""
    om, og = (np.load(os.path.join(directory, n)) for n in ('ours_map_d.npy', 'ours_gt_d.npy'))
    pm, pg = (np.load(os.path.join(directory, n)) for n in ('o3d_map_d.npy', 'o3d_gt_d.npy'))
    # float32 rounding of a distance: 2^-24 relative, and at least the coordinates' own
    # (the drift's x reaches 1800 m)
    tol = lambda d: np.maximum(d, 1.0) * 2.0 ** -24 * 4  # noqa: E731
    assert np.all(np.abs(om - pm) <= tol(pm)), np.abs(om - pm).max()
    finite = np.isfinite(og)
    assert np.all(np.abs(og[finite] - pg[finite]) <= tol(pg[finite]))
    assert np.all(pg[~finite] > cap)
    for c in ours['curve'] + [{'tolerance_m': ours['tolerance_m'], 'coverage': ours['coverage'],
                               'deviation': ours['deviation']}]:
        covered, deviating = o3d_counts[str(c['tolerance_m'])]
        assert round(100.0 * covered / n_gt, 6) == c['coverage'], (c, covered)
        assert round(100.0 * deviating / n_map, 6) == c['deviation'], (c, deviating)
        assert np.count_nonzero(og <= c['tolerance_m']) == covered
        assert np.count_nonzero(om > c['tolerance_m']) == deviating
    return max(np.abs(om - pm).max(), np.abs(og[finite] - pg[finite]).max())


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--gt', type=int, default=10_000_000, help='ground-truth points')
    parser.add_argument('--map', type=int, default=5_000_000, help='map points')
    parser.add_argument('--keep', action='store_true', help='keep the temporary directory')
    parser.add_argument('--child', nargs=2, metavar=('MODE', 'DIR'), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(*args.child)
        return 0
    from bench_offline import work_dir  # (make bench builds the workspace it needs)
    n = args.gt + args.map
    with work_dir('bench_map_', args.keep) as directory:
        t = time.perf_counter()
        make_clouds(directory, args.gt, args.map)
        print('bench_map: ground truth %d points, map %d points (synthetic drift, seed %d), '
              'made in %.1f s; %d cores, load average %.1f' % (
                  args.gt, args.map, SEED, time.perf_counter() - t, os.cpu_count(),
                  os.getloadavg()[0]))
        ours, err = measure('ours', directory)
        if ours is None:
            print('  ours failed: %s' % err)
            return 1
        voxel, err_v = measure('ours_voxel', directory)
        o3d, why = measure('open3d', directory)
        m = ours['metrics']
        print('  result: coverage %.3f %%, deviation %.3f %% at %g m; mean %.4f m, median '
              '%.4f m, p95 %.4f m' % (m['coverage'], m['deviation'], m['tolerance_m'],
                                      m['mean_m'], m['median_m'], m['p95_m']))
        print('  %-40s %8s %8s %12s %10s' % ('', 'time s', 'CPU s', 'points/s', 'peak RSS'))

        def row(label, r, note=''):
            print('  %-40s %8.2f %8.2f %11.2fM %7.0f MB%s' % (
                label, r['seconds'], r['cpu_seconds'], n / r['seconds'] / 1e6, r['peak_mb'],
                note))
        row('ours, no voxel filter (both directions)', ours)
        if voxel is not None:
            mv = voxel['metrics']
            row('ours, 5 cm voxel filter (the default)', voxel,
                '   (%d + %d points after the filter; coverage %.3f %%, deviation %.3f %%)'
                % (mv['points'], mv['ground_truth_points'], mv['coverage'], mv['deviation']))
        else:
            print('  ours with the voxel filter failed: %s' % err_v)
        rc = 0
        if o3d is None:
            print('  open3d: not measured (%s)' % why)
        else:
            row('open3d compute_point_cloud_distance x2', o3d,
                '   (+ %.2f s to make its PointClouds)' % o3d['convert_seconds'])
            try:
                diff = compare(directory, m, ours['cap'], o3d['counts'], args.gt, args.map)
                print('  open3d == ours: coverage and deviation counts equal at every tolerance, '
                      'distances within %.2g m' % diff)
            except AssertionError as e:
                print('  open3d != ours: %s' % e)
                rc = 1
        print('  (each peak RSS includes the two clouds as loaded: %.0f MB; CPU s above time s: '
              'the queries\' 2 threads)' % ours['loaded_mb'])
        # the targets hold for the scorer as it runs by default and without the filter
        for label, r in (('without the filter', ours), ('with the 5 cm filter', voxel)):
            if r is None:
                continue
            rate = n / r['seconds']
            print('  %s: points/s %.2fM (target >= 1M): %s; peak RSS %.0f MB (target < 2048): '
                  '%s' % (label, rate / 1e6, 'ok' if rate >= 1e6 else 'MISSED', r['peak_mb'],
                          'ok' if r['peak_mb'] < 2048 else 'MISSED'))
    return rc


if __name__ == '__main__':
    sys.exit(main())
