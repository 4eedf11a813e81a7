#!/usr/bin/env python3
"""Benchmark: offline scoring (`subt_score score`) of a long run.

Writes a synthetic run into a temporary directory: a 2000 s bag with 100 Hz wheel
odometry (`chinook/odom -> chinook/base`), the recording team's 10 Hz
`map -> chinook/odom` (stripped, as in the SubT-Tunnel bags) and a static camera,
plus its surveyed fiducials, surveyed artifacts and coded reports. Then measures,
side by side in one run:

- offline scoring time (read TF, align, score, run length, results) against the
  bag's duration (target: at least 1000x faster than real time);
- offline scoring time against a bare read of the bag's /tf messages with
  rosbag (`for m in bag.read_messages(topics=['/tf'])`; target: within 3x).

Run with the workspace sourced: `make bench`, or
`source .ws/devel/setup.bash && .venv/bin/python3 bench/bench_offline.py`.
"""

import argparse
import contextlib
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
import rosbag
from geometry_msgs.msg import TransformStamped
from rospy import Time
from tf2_msgs.msg import TFMessage

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
try:
    import subt_scoring  # noqa: F401
except ImportError:
    sys.path.insert(0, os.path.join(REPO, 'src'))
from subt_scoring.offline import offline  # noqa: E402
from subt_scoring.core.config import ScoringConfig  # noqa: E402

T0_NS = 1600000000 * 1000000000
ODOM_HZ = 100
MAP_HZ = 10
SPEED = 1.0        # m/s
RADIUS = 100.0     # m, a circle driven anticlockwise from (0, -R)
CAMERA = 'chinook/camera_optical'
# darpa <- odom of the synthetic course: a yaw of 30 deg and a shift
YAW_DARPA = math.radians(30.0)
SHIFT_DARPA = np.array([12.0, -4.0, 0.5])


def rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def base_pose(t):
    """(R, p) of chinook/base in chinook/odom at t s after the start."""
    a = SPEED * t / RADIUS
    p = np.array([RADIUS * math.sin(a), -RADIUS * math.cos(a) + RADIUS, 0.1 * math.sin(0.01 * t)])
    return rz(a), p


def to_darpa(p):
    return rz(YAW_DARPA).dot(p) + SHIFT_DARPA


def transform(stamp_ns, parent, child, R, p):
    ts = TransformStamped()
    ts.header.stamp = Time(stamp_ns // 1000000000, stamp_ns % 1000000000)
    ts.header.frame_id, ts.child_frame_id = parent, child
    ts.transform.translation.x, ts.transform.translation.y, ts.transform.translation.z = p
    yaw = math.atan2(R[1, 0], R[0, 0])
    ts.transform.rotation.z, ts.transform.rotation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return ts


def write_run(directory, duration_s, name='long_run', extra=None, compressions=('none',)):
    """The bag and text files of the synthetic run; returns their paths.

    `extra(bags, k, stamp_ns)`, when given, is called at every odometry step to write
    more topics (a LiDAR stream); `compressions` writes one bag per chunk compression,
    the same messages in each (`paths['bag']` the first, `paths['bag_' + c]` each).
    """
    bag_paths = [os.path.join(directory, name + ('' if c == 'none' else '_' + c) + '.bag')
                 for c in compressions]
    bag_path = bag_paths[0]
    n = int(duration_s * ODOM_HZ) + 1
    step_ns = 1000000000 // ODOM_HZ
    bags = [rosbag.Bag(p, 'w', compression=c) for p, c in zip(bag_paths, compressions)]
    try:
        def write(topic, msg, when):
            for bag in bags:
                bag.write(topic, msg, when)
        t0 = Time(T0_NS // 1000000000, T0_NS % 1000000000)
        cam = transform(T0_NS, 'chinook/base', CAMERA, rz(0.0), (0.2, 0.0, 0.5))
        write('/tf_static', TFMessage([cam]), t0)
        for k in range(n):
            stamp = T0_NS + k * step_ns
            R, p = base_pose(k / ODOM_HZ)
            when = Time(stamp // 1000000000, stamp % 1000000000)
            write('/tf', TFMessage([transform(stamp, 'chinook/odom', 'chinook/base', R, p)]), when)
            if k % (ODOM_HZ // MAP_HZ) == 0:  # the recording team's own map, to be stripped
                write('/tf', TFMessage([transform(stamp, 'map', 'chinook/odom', rz(0.01),
                                                  (0.3, 0.0, 0.0))]), when)
            if extra is not None:
                extra(write, k, stamp)
    finally:
        for bag in bags:
            bag.close()

    def seen_from(t, p_odom):
        R, p = base_pose(t)
        return R.T.dot(np.asarray(p_odom) - p)

    # four fiducials ahead of the robot over its first seconds, then artifacts
    # placed a few metres off its path through the run
    fiducials, lines = [], []
    for i, t in enumerate((2.0, 3.0, 4.0, 20.0)):
        R, p = base_pose(t)
        p_odom = p + R.dot([4.0, (-1) ** i * 1.5, 0.5 + 0.3 * i])
        fiducials.append('fiducial_%d %s' % (i + 1, ' '.join('%.6f' % v for v in to_darpa(p_odom))))
        lines.append(('fiducial_%d' % (i + 1), t, seen_from(t, p_odom)))
    artifacts = []
    labels = ('backpack', 'survivor', 'drill', 'fire_extinguisher', 'cell_phone')
    first = min(50.0, 0.25 * duration_s)  # 50 s .. the end - 50 s of a long run
    for j in range(20):
        t = first + j * (duration_s - 2 * first) / 19
        R, p = base_pose(t)
        p_odom = p + R.dot([5.0, 2.0 * (-1) ** j, 0.4])
        artifacts.append('%s %s' % (labels[j % 5], ' '.join('%.6f' % v for v in to_darpa(p_odom))))
        lines.append((labels[j % 5], t, seen_from(t, p_odom)))

    def stamp_text(t):
        ns = T0_NS + int(round(t * 1e9))
        return '%d.%06d' % (ns // 1000000000, (ns % 1000000000) // 1000)

    paths = {}
    for name, body in (('fiducials.txt', fiducials), ('gt.txt', artifacts)):
        paths[name] = os.path.join(directory, name)
        with open(paths[name], 'w') as f:
            f.write('\n'.join(body) + '\n')
    paths['artifacts'] = bag_path + '.artifacts'
    with open(paths['artifacts'], 'w') as f:
        for label, t, pb in lines:
            pc = (-pb[1], -pb[2] + 0.5, pb[0] - 0.2)  # not used by the scoring
            f.write('%s %s 320 240 %s %s chinook/base %s\n' % (
                label, stamp_text(t), CAMERA, ' '.join('%.6f' % v for v in pc),
                ' '.join('%.6f' % v for v in pb)))
    paths['bag'] = bag_path
    for c, p in zip(compressions, bag_paths):
        paths['bag_' + c] = p
    return paths


def bare_read(bag_path):
    """rosbag's Python API reading /tf through its index (what a user would write)."""
    n = 0
    with rosbag.Bag(bag_path) as bag:
        for _ in bag.read_messages(topics=['/tf']):
            n += 1
    return n


def raw_read(bag_path):
    """rosbag's own floor: open (index) and every /tf record, not deserialized."""
    n = 0
    with rosbag.Bag(bag_path) as bag:
        for _ in bag.read_messages(topics=['/tf', '/tf_static'], raw=True):
            n += 1
    return n


def score_once(paths, out):
    cfg = ScoringConfig(ground_truth=paths['gt.txt'], fiducials=paths['fiducials.txt'],
                        artifacts=paths['artifacts'], results=os.path.join(out, 'long.json'),
                        algorithm='Odometry')
    run = offline.score(cfg, offline.TfOptions(bags=[paths['bag']], odom_only=True))
    offline.write_outputs(run)
    return run


def timed(f, *args):
    t = time.perf_counter()
    value = f(*args)
    return time.perf_counter() - t, value


@contextlib.contextmanager
def work_dir(prefix, keep=False):
    """A temporary directory for a benchmark's bags, results and logs: removed afterwards,
    unless `keep` (its path is printed then)."""
    directory = tempfile.mkdtemp(prefix=prefix)
    try:
        yield directory
    finally:
        if keep:
            print('  kept %s' % directory)
        else:
            shutil.rmtree(directory, ignore_errors=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=2000.0, help='run length, s')
    parser.add_argument('--repeat', type=int, default=3, help='timings per measurement')
    parser.add_argument('--keep', action='store_true', help='keep the temporary directory')
    args = parser.parse_args()
    with work_dir('bench_offline_', args.keep) as directory:
        t_write, paths = timed(write_run, directory, args.duration)
        size = os.path.getsize(paths['bag']) / 1e6
        print('bench_offline: synthetic run of %.0f s, %d Hz odometry + %d Hz map (stripped), '
              '%.1f MB bag, written in %.1f s' % (args.duration, ODOM_HZ, MAP_HZ, size, t_write))
        bare, raw, scored, cpu = [], [], [], []
        for _ in range(args.repeat):  # interleaved, so all see the same machine state
            dt, n_tf = timed(bare_read, paths['bag'])
            bare.append(dt)
            raw.append(timed(raw_read, paths['bag'])[0])
            c = time.process_time()
            dt, run = timed(score_once, paths, directory)
            cpu.append(time.process_time() - c)
            scored.append(dt)
        t_bare, t_raw, t_score = min(bare), min(raw), min(scored)
        cli = [sys.executable, os.path.join(REPO, 'scripts', 'subt_score'), 'score',
               '--bag', paths['bag'], '--odom-only', '--ground-truth', paths['gt.txt'],
               '--fiducials', paths['fiducials.txt'], '--artifacts', paths['artifacts'],
               '--json', os.path.join(directory, 'cli.json')]
        t_cli, proc = timed(lambda: subprocess.run(cli, stdout=subprocess.PIPE,
                                                   stderr=subprocess.PIPE))
        r = run.results
        print('  results: %d/%d scored, rmse %.3g m, duration %.1f s, length %.1f m'
              % (r['score'], r['reports'], r['rmse'], r['duration_s'], r['length_m']))
        print('  phases of the last offline scoring: %s' % ', '.join(
            '%s %.3f s' % kv for kv in run.seconds.items()))
        print('  bare read of /tf (%d messages):      %.3f s (best of %d)' % (n_tf, t_bare,
                                                                               args.repeat))
        print('  rosbag Python raw-record read:       %.3f s (best of %d, = %.0fx real time)'
              % (t_raw, args.repeat, args.duration / t_raw))
        print('  offline scoring, in process:         %.3f s (best of %d)' % (t_score, args.repeat))
        print('  subt_score score, whole process:     %.3f s (exit %d)' % (t_cli, proc.returncode))
        print('  real time / offline scoring:         %.0fx (target >= 1000x); by its CPU time '
              '(%.3f s): %.0fx' % (args.duration / t_score, min(cpu), args.duration / min(cpu)))
        print('  real time / subt_score process:      %.0fx' % (args.duration / t_cli))
        print('  offline scoring / bare /tf read:     %.2fx (target <= 3x)' % (t_score / t_bare))
        if proc.returncode != 0:
            print(proc.stderr.decode(), file=sys.stderr)
            return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
