#!/usr/bin/env python3
"""Benchmark: offline scoring and trajectory extraction from ROS 2 bags (sqlite3, MCAP).

Writes the synthetic 2000 s run of bench_offline.py (100 Hz odometry TF, the recording
team's stripped 10 Hz map, exact surveyed fiducials) into a temporary directory,
converts it with `rosbags-convert` into a rosbag2 sqlite3 directory and an MCAP one,
then measures, side by side in one run and interleaved:

- offline scoring, in process (`offline.score`), of the ROS 1 original and of each
  copy, against the run's duration (target: >= 1000x real time as MCAP and sqlite3),
  wall time and the process's CPU time;
- what reading the container alone costs: rosbags' reader of /tf and /tf_static (what
  subt_scoring reads ROS 2 bags with) and, for the MCAP file, the `mcap` package's;
- evo (`.venv-evo`, `make evo-venv`) `evo_traj bag2 DIR /tf:chinook/odom.chinook/base
  --save_as_tum` against `subt_score export-tum --bag DIR --odom-only --rate 10` on the
  same directories, whole processes, and that the two trajectories agree (evo's carried
  into darpa with the generator's own darpa <- odom, as bench_evo does).

When evo is not installed or cannot read the bags here, it says why and goes on.

Run with the workspace sourced: `make bench`, or
`source .ws/devel/setup.bash && .venv/bin/python3 bench/bench_rosbag2.py`.
"""

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from bench_evo import RATE_HZ, compare, evo_unavailable  # noqa: E402
from bench_offline import score_once, timed, work_dir, write_run  # noqa: E402

CONVERT = os.path.join(os.path.dirname(sys.executable), 'rosbags-convert')
TOPICS = ('/tf', '/tf_static')


def convert(src, dst, storage):
    subprocess.run([CONVERT, '--src', src, '--dst', dst, '--dst-storage', storage], check=True,
                   stdout=subprocess.DEVNULL)
    return dst


def rosbags_read(path):
    """rosbags' reader of a rosbag2 directory, /tf and /tf_static, bytes not decoded."""
    from rosbags.rosbag2 import Reader
    n = 0
    with Reader(Path(path)) as reader:
        for _ in reader.messages([c for c in reader.connections if c.topic in TOPICS]):
            n += 1
    return n


def mcap_read(path):
    """The mcap package's indexed reader of the same messages of an MCAP file."""
    from mcap.reader import make_reader
    n = 0
    with open(path, 'rb') as f:
        for _ in make_reader(f).iter_messages(topics=list(TOPICS), log_time_order=False):
            n += 1
    return n


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=2000.0, help='run length, s')
    parser.add_argument('--repeat', type=int, default=3, help='timings per measurement')
    parser.add_argument('--keep', action='store_true', help='keep the temporary directory')
    args = parser.parse_args()
    with work_dir('bench_rosbag2_', args.keep) as directory:
        paths = write_run(directory, args.duration)
        t_convert, copies = timed(lambda: {
            storage: convert(paths['bag'], os.path.join(directory, 'long_' + storage), storage)
            for storage in ('sqlite3', 'mcap')})
        sizes = {name: sum(f.stat().st_size for f in Path(p).iterdir()) / 1e6
                 for name, p in copies.items()}
        print('bench_rosbag2: the run of bench_offline, %.0f s, converted by rosbags-convert in '
              '%.0f s: %s' % (args.duration, t_convert, ', '.join(
                  '%s %.1f MB' % kv for kv in sizes.items())))
        sources = dict(ros1=paths['bag'], **copies)
        mcap_file = next(str(f) for f in Path(copies['mcap']).iterdir() if f.suffix == '.mcap')
        times = {name: [] for name in sources}
        cpu = {name: [] for name in sources}
        ok = True
        reads = {'rosbags sqlite3': [], 'rosbags mcap': [], 'mcap package': []}
        for _ in range(args.repeat):  # interleaved, so all see the same machine state
            for name, bag in sources.items():
                c = time.process_time()
                dt, run = timed(score_once, dict(paths, bag=bag), directory)
                cpu[name].append(time.process_time() - c)
                times[name].append(dt)
                if name == 'ros1':
                    reference = run.results
                elif run.results['reports_detail'] != reference['reports_detail']:
                    print('  the %s copy scores otherwise than the ROS 1 original' % name)
                    return 1
            reads['rosbags sqlite3'].append(timed(rosbags_read, copies['sqlite3'])[0])
            reads['rosbags mcap'].append(timed(rosbags_read, copies['mcap'])[0])
            reads['mcap package'].append(timed(mcap_read, mcap_file)[0])
        r = run.results
        print('  results (every copy the same reports, statuses and positions as the ROS 1 '
              'bag): %d/%d scored, rmse %.3g m' % (r['score'], r['reports'], r['rmse']))
        for name, values in times.items():
            best, best_cpu = min(values), min(cpu[name])
            print('  offline scoring, %-7s in process: %.3f s = %.0fx real time (best of %d%s); '
                  'its CPU time %.3f s = %.0fx' % (name, best, args.duration / best, len(values),
                                                   '' if name == 'ros1' else '; target >= 1000x',
                                                   best_cpu, args.duration / best_cpu))
        for name, values in reads.items():
            print('  container read alone, %-16s %.3f s (best of %d)'
                  % (name + ':', min(values), len(values)))
        why = evo_unavailable()
        if why:
            print('  evo not run: %s' % why)
        for name, bag in copies.items():
            if not why:
                print('  %s, evo_traj bag2 beside subt_score export-tum:' % name)
                ok = compare('bag2', bag, paths, directory, max(1, args.repeat - 1),
                             int(args.duration * RATE_HZ) + 1, 'bench_rosbag2') == 0 and ok
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
