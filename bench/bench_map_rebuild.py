#!/usr/bin/env python3
"""Benchmark: a map rebuilt from a LiDAR run's scans (`subt_score map --scans-bag`).

On the sample LiDAR run `sr_lidar` (120 s, 10 Hz simulated Ouster, `make bags`), side
by side in one run:

- rebuilding the map in process (`maps.evaluation.build_map`: every scan decoded, placed
  by TF at its stamp with the run's final alignment, gathered through the 5 cm voxel
  grid) against the run's duration (target: at least 20x real time);
- rosbag's own Python read of the same scans (`read_messages(topics=[...])`, decoded
  messages, no points): the floor any Python reader of the bag stands on;
- the whole `subt_score map` process with the SR course's surveyed cloud (1 M points):
  wall time and peak RSS.

Run with the workspace sourced: `make bench`, or
`source .ws/devel/setup.bash && .venv/bin/python3 bench/bench_map_rebuild.py`.
"""

import argparse
import os
import resource
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
try:
    import subt_scoring  # noqa: F401
except ImportError:
    sys.path.insert(0, os.path.join(REPO, 'src'))

BAG = os.path.join(REPO, 'artifacts', 'sr_lidar.bag')
CODED = os.path.join(REPO, 'artifacts', 'sr_lidar.bag.artifacts')
FIDUCIALS = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')
GT_CLOUD = os.path.join(REPO, 'artifacts', 'sr_course_cloud.pcd')
TOPIC = '/chinook/ouster/points'
DURATION_S = 120.0


def rosbag_read():
    import rosbag
    n = 0
    with rosbag.Bag(BAG) as bag:
        for _ in bag.read_messages(topics=[TOPIC]):
            n += 1
    return n


def rebuild():
    from subt_scoring.offline import offline
    from subt_scoring.core.config import ScoringConfig
    from subt_scoring.maps import evaluation
    cfg = ScoringConfig(fiducials=FIDUCIALS, artifacts=CODED)
    tf = offline.TfOptions(bags=[BAG], odom_only=True)
    placement, _ = evaluation.run_placement(cfg, tf)
    opts = evaluation.MapOptions(ground_truth_cloud=GT_CLOUD, scans_bags=[BAG], scan_topic=TOPIC)
    return evaluation.build_map(opts, placement)


def best(f, repeat):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return min(times), out


def whole_process():
    cmd = [sys.executable, os.path.join(REPO, 'scripts', 'subt_score'), 'map', '--scans-bag', BAG,
           '--scan-topic', TOPIC, '--bag', BAG, '--odom-only', '--fiducials', FIDUCIALS,
           '--artifacts', CODED, '--ground-truth-cloud', GT_CLOUD]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    if p.returncode:
        raise SystemExit('subt_score map failed: %s' % p.stderr.strip())
    rss_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    return wall, rss_mb, p.stdout.splitlines()[0]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeat', type=int, default=3, help='timings per measurement')
    args = parser.parse_args()
    for path in (BAG, GT_CLOUD):
        if not os.path.exists(path):
            print('bench_map_rebuild: skipped: %s is made by make bags' % path)
            return 0
    t_read, n = best(rosbag_read, args.repeat)
    t_build, built = best(rebuild, args.repeat)
    print('bench_map_rebuild: %s, %d scans over %.0f s, %d points -> %d voxels of %g m'
          % (os.path.basename(BAG), n, DURATION_S, built.raw_points, len(built.cloud),
             built.voxel_m))
    print('  rebuild (TF, alignment, %d scans placed and gathered): %.2f s = %.0fx real time '
          '(target >= 20x)' % (built.used, t_build, DURATION_S / t_build))
    print('  rosbag read of the same scans:                         %.2f s (rebuild / read '
          '= %.2f)' % (t_read, t_build / t_read))
    wall, rss, line = whole_process()
    print('  subt_score map, whole process with the 1 M-point survey: %.2f s, peak RSS %.0f MB'
          % (wall, rss))
    print('    ' + line)
    return 0 if DURATION_S / t_build >= 20.0 else 1


if __name__ == '__main__':
    sys.exit(main())
