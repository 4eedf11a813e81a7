#!/usr/bin/env python3
"""Benchmark: trajectory extraction from one bag by evo and by `subt_score export-tum`.

Writes the synthetic run of bench_offline.py (100 Hz wheel odometry, the recording
team's stripped 10 Hz map, exact surveyed fiducials) into a temporary directory, then
runs, side by side in one run and interleaved, the two whole processes:

- evo (the pinned version in .venv-evo, `make evo-venv`):
  `evo_traj bag BAG /tf:chinook/odom.chinook/base --save_as_tum`, which fills a tf2
  buffer from the bag's /tf and /tf_static and looks the chain up every
  1/tf_cache_lookup_frequency s (10 Hz, evo's default) from the first /tf stamp;
- ours: `subt_score export-tum --bag BAG --odom-only --rate 10 ...`, which reads the
  same TF, aligns map to darpa on the fiducials and writes darpa <- chinook/base on
  the same 10 Hz grid.

It prints the wall-time ratio and checks that the two TUM files agree: evo's
odom-frame poses, carried into darpa with the generator's own darpa <- odom (not
with anything our code estimated), against ours at the stamps both hold. evo runs
with HOME set to the temporary directory, so a user's ~/.evo settings (e.g. another
lookup frequency) neither change the figures nor get written.

When evo is not installed or cannot read the bag here, it says why and exits 0: the
comparison is informative, our own figures are in the other benchmarks.

Run with the workspace sourced: `make bench`, or
`source .ws/devel/setup.bash && .venv/bin/python3 bench/bench_evo.py`.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from bench_offline import SHIFT_DARPA, YAW_DARPA, rz, work_dir, write_run  # noqa: E402

EVO_VENV = os.environ.get('EVO_VENV', os.path.join(REPO, '.venv-evo'))
EVO_TRAJ = os.path.join(EVO_VENV, 'bin', 'evo_traj')
CHAIN = '/tf:chinook/odom.chinook/base'
RATE_HZ = 10  # evo's default tf_cache_lookup_frequency, checked in its output below
AGREE_M = 1e-4  # fiducials are written with 6 decimals: the alignment is exact to ~1e-6 m


def evo_unavailable():
    """Why evo cannot run here, or None."""
    marker = os.path.join(EVO_VENV, 'unavailable')
    if os.path.exists(marker):
        with open(marker) as f:
            return f.read().strip()
    if not os.path.exists(EVO_TRAJ):
        return '%s not found: run `make evo-venv` (make bench does)' % EVO_TRAJ
    return None


def read_tum_rows(path):
    """{stamp rounded to 0.1 ms: (x, y, z)} of a TUM file, comments skipped."""
    rows = {}
    with open(path) as f:
        for line in f:
            tokens = line.split()
            if not tokens or tokens[0].startswith('#'):
                continue
            rows[round(float(tokens[0]) * 1e4)] = np.array([float(v) for v in tokens[1:4]])
    return rows


def rigid_fit_residual(a, b):
    """Max |R a_i + t - b_i| (m) after the least-squares rigid fit of points a onto b
    (Umeyama 1991, eqs. 34-42, no scale): what is left once any frame offset is taken out."""
    a, b = np.asarray(a), np.asarray(b)
    ma, mb = a.mean(axis=0), b.mean(axis=0)
    U, _, Vt = np.linalg.svd((b - mb).T.dot(a - ma) / len(a))
    S = np.diag([1.0, 1.0, np.sign(np.linalg.det(U) * np.linalg.det(Vt))])
    R = U.dot(S).dot(Vt)
    t = mb - R.dot(ma)
    return float(np.max(np.linalg.norm(a.dot(R.T) + t - b, axis=1)))


def timed_run(cmd, cwd, env):
    t = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True)
    return time.perf_counter() - t, proc


def last_line(text):
    lines = [l for l in text.strip().splitlines() if l.strip()]
    return lines[-1] if lines else '(no output)'


def evo_version():
    return subprocess.run([os.path.join(EVO_VENV, 'bin', 'python3'), '-c',
                           'import evo; print(evo.__version__)'], stdout=subprocess.PIPE,
                          stderr=subprocess.DEVNULL, text=True).stdout.strip()


def compare(evo_command, bag, paths, directory, repeat, expected, label='bench_evo'):
    """`evo_traj EVO_COMMAND BAG CHAIN --save_as_tum` (`bag` for ROS 1, `bag2` for a
    rosbag2 directory) against `subt_score export-tum` on the same bag, interleaved, and
    whether the two trajectories agree: prints the rows; returns 0 when they do (or evo
    could not run here), 1 when ours failed or they disagree."""
    evo_dir = tempfile.mkdtemp(prefix='evo_', dir=directory)
    evo_env = dict(os.environ, HOME=evo_dir, MPLBACKEND='Agg')
    evo_cmd = [EVO_TRAJ, evo_command, bag, CHAIN, '--save_as_tum']
    ours_tum = os.path.join(evo_dir, 'ours.tum')
    ours_cmd = [sys.executable, os.path.join(REPO, 'scripts', 'subt_score'), 'export-tum',
                '--bag', bag, '--odom-only', '--fiducials', paths['fiducials.txt'],
                '--artifacts', paths['artifacts'], '--rate', str(RATE_HZ), '-o', ours_tum]
    evo_tum = os.path.join(evo_dir, 'tf_chinook_odom.chinook_base.tum')
    t_evo, t_ours = [], []
    for _ in range(repeat):  # interleaved, so both see the same machine state
        if os.path.exists(evo_tum):  # evo would stop to ask before overwriting it
            os.unlink(evo_tum)
        dt, evo = timed_run(evo_cmd, evo_dir, evo_env)
        t_evo.append(dt)
        dt, ours = timed_run(ours_cmd, directory, None)
        t_ours.append(dt)
        if evo.returncode != 0 or ours.returncode != 0:
            break
    if ours.returncode != 0:
        print(ours.stderr, file=sys.stderr)
        print('%s: subt_score export-tum failed (exit %d)' % (label, ours.returncode))
        return 1
    version = evo_version()
    if evo.returncode != 0 or not os.path.exists(evo_tum):
        print('%s: evo %s not run to the end here (exit %d): %s'
              % (label, version, evo.returncode, last_line(evo.stderr + evo.stdout)))
        return 0
    evo_rows, ours_rows = read_tum_rows(evo_tum), read_tum_rows(ours_tum)
    common = sorted(set(evo_rows) & set(ours_rows))
    R, shift = rz(YAW_DARPA), np.asarray(SHIFT_DARPA)  # the generator's darpa <- odom
    diff = max(float(np.linalg.norm(R.dot(evo_rows[k]) + shift - ours_rows[k]))
               for k in common) if common else float('nan')
    fitted = rigid_fit_residual([evo_rows[k] for k in common],
                                [ours_rows[k] for k in common]) if common else float('nan')
    best_evo, best_ours = min(t_evo), min(t_ours)
    print('  evo %s, evo_traj %s %s --save_as_tum: %.2f s (best of %d), %d poses'
          % (version, evo_command, CHAIN, best_evo, len(t_evo), len(evo_rows)))
    print('  subt_score export-tum --odom-only --rate %d:        %.2f s (best of %d), %d poses'
          % (RATE_HZ, best_ours, len(t_ours), len(ours_rows)))
    print('  evo / ours, whole processes:                  %.2fx' % (best_evo / best_ours))
    print('  stamps in both: %d; max position difference at them '
          '(evo carried into darpa by the generator\'s darpa <- odom): %.2g m'
          % (len(common), diff))
    print('  and after a rigid fit of evo\'s onto ours (frame offset taken out):     %.2g m'
          % fitted)
    if not (len(common) == len(evo_rows) == len(ours_rows) == expected and diff < AGREE_M):
        print('%s: the two trajectories disagree (expected %d poses each, all within %g m)'
              % (label, expected, AGREE_M))
        return 1
    return 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=2000.0, help='run length, s')
    parser.add_argument('--repeat', type=int, default=2, help='timings per tool')
    parser.add_argument('--keep', action='store_true', help='keep the temporary directory')
    args = parser.parse_args()
    why = evo_unavailable()
    if why:
        print('bench_evo: evo not run: %s' % why)
        return 0
    with work_dir('bench_evo_', args.keep) as directory:
        paths = write_run(directory, args.duration)
        size = os.path.getsize(paths['bag']) / 1e6
        print('bench_evo: the synthetic run of bench_offline, %.0f s, %.1f MB bag'
              % (args.duration, size))
        return compare('bag', paths['bag'], paths, directory, args.repeat,
                       int(args.duration * RATE_HZ) + 1)


if __name__ == '__main__':
    sys.exit(main())
