#!/usr/bin/env python3
"""Benchmark: how long `subt_score --help` takes to start, catkin build and pip install.

Target: under 0.15 s wall for the whole process (issue 27). Runs `subt_score --help`
REPEAT times (default 15) from this checkout's catkin build (the workspace's Python and
scripts/subt_score) and, with `--pip-venv DIR` (a venv the wheel is installed in, e.g.
made as README's "Without ROS" says; default .ws/pip/venv, which `make pip-venv` and
`make bench` make), the pip install's console script, interleaved;
prints the median and the best wall time and the median CPU time (user + system, which
a machine shared with other work skews less). Nothing is timed in a test.

    source .ws/devel/setup.bash && .venv/bin/python3 bench/bench_cli_start.py [--pip-venv DIR]
"""

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TARGET_S = 0.15


def once(argv, env):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(argv, env=env, stdout=subprocess.DEVNULL, check=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = os.path.join(REPO, '.ws', 'pip', 'venv')
    ap.add_argument('--pip-venv', default=default if os.path.isfile(
        os.path.join(default, 'bin', 'subt_score')) else None,
        help='a venv with the subt_scoring wheel installed (default %s, made by make '
        'pip-venv)' % default)
    ap.add_argument('--repeat', type=int, default=15)
    args = ap.parse_args()
    cases = {'catkin': ([sys.executable, os.path.join(REPO, 'scripts', 'subt_score'), '--help'],
                        dict(os.environ))}
    if args.pip_venv:
        cases['pip'] = ([os.path.join(args.pip_venv, 'bin', 'subt_score'), '--help'],
                        {'PATH': '/usr/bin:/bin', 'HOME': os.environ.get('HOME', '/tmp')})
    times = {name: [] for name in cases}
    for _ in range(args.repeat):
        for name, (argv, env) in cases.items():
            times[name].append(once(argv, env))
    ok = True
    for name, samples in times.items():
        walls = [w for w, _ in samples]
        cpu = statistics.median(c for _, c in samples)
        median = statistics.median(walls)
        ok = ok and median < TARGET_S
        print('%-6s subt_score --help: median %.3f s, best %.3f s wall; median %.3f s CPU '
              '(target < %.2f s wall)%s' % (name, median, min(walls), cpu, TARGET_S,
                                          '' if median < TARGET_S else '  OVER'))
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
