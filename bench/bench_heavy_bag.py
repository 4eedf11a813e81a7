#!/usr/bin/env python3
"""Benchmark: offline scoring of a bag shaped like a real robot's (LiDAR bytes, little TF).

Writes, into a temporary directory (deleted at the end), the synthetic run of
bench_offline.py (100 Hz odometry TF, the recording team's stripped 10 Hz map, a
static camera, fiducials and 24 coded reports) plus a 10 Hz `sensor_msgs/PointCloud2`
of 128 x 1024 points x 16 bytes (2 MB a cloud, 21 MB/s, an Ouster OS1-128's rate),
as `rosbag record` writes it by default: 768 kB chunks, uncompressed. Two lengths
(two bag sizes), and an lz4 copy of the shorter. Then, per bag, side by side and
interleaved:

- offline scoring, in process (`offline.score`: read TF, align, score, length,
  results) against the run's duration (target: >= 1000x real time warm), wall time
  and the process's CPU time (what a machine shared with other work skews less);
- rosbag's own indexed Python read of `/tf` (`rosbag.Bag(path).read_messages(
  topics=['/tf'])`, opening the index included): ours must be faster;
- the whole `subt_score score` process, of the catkin build (this checkout's
  scripts/subt_score in the workspace's Python) and of the pip install (`--pip-venv DIR`,
  default .ws/pip/venv, which `make bench` makes: README "Without ROS"), one after the
  other: wall time against the run's duration (target: >= 1000x real time for both),
  peak RSS (target < 200 MB whatever the bag's size), the same results JSON from both,
  and what our reader read of the file (bytes, reads);
- cold cache, where `/proc/sys/vm/drop_caches` can be written (root): both again
  after dropping the page cache (`--no-cold` skips it; it slows the machine's other
  work for a moment).

Run with the workspace sourced: `make bench`, or
`source .ws/devel/setup.bash && .venv/bin/python3 bench/bench_heavy_bag.py [--pip-venv DIR]`.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import time

import numpy as np
from sensor_msgs.msg import PointCloud2, PointField

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from bench_offline import bare_read, score_once, timed, work_dir, write_run  # noqa: E402

CLOUD_TOPIC = '/os_cloud_node/points'
CLOUD_HZ = 10
RINGS, COLUMNS = 128, 1024
DROP_CACHES = '/proc/sys/vm/drop_caches'
PIP_VENV = os.path.join(REPO, '.ws', 'pip', 'venv')


def clouds(variants=8, seed=1):
    """A few tunnel scans (a 2.5 m tube around the sensor, noisy ranges), as the bytes
    of x, y, z, intensity float32 points: compressible as real ones are (a little)."""
    rng = np.random.default_rng(seed)
    az = np.linspace(-math.pi, math.pi, COLUMNS, endpoint=False)
    el = np.radians(np.linspace(-22.5, 22.5, RINGS))
    out = []
    for _ in range(variants):
        r = 2.5 / np.maximum(np.abs(np.cos(el))[:, None], 0.3) * (1 + 0.02 * rng.standard_normal(
            (RINGS, COLUMNS)))
        x = r * np.cos(el)[:, None] * np.cos(az)[None, :]
        y = r * np.cos(el)[:, None] * np.sin(az)[None, :]
        z = r * np.sin(el)[:, None] * np.ones((1, COLUMNS))
        intensity = rng.integers(0, 4096, (RINGS, COLUMNS))
        points = np.stack([x, y, z, intensity], axis=-1).astype(np.float32)
        out.append(points.tobytes())
    return out


def lidar_stream():
    """`extra` for write_run: a PointCloud2 every 1/CLOUD_HZ s."""
    data = clouds()
    fields = [PointField(name, 4 * i, PointField.FLOAT32, 1)
              for i, name in enumerate(('x', 'y', 'z', 'intensity'))]
    msg = PointCloud2(height=RINGS, width=COLUMNS, fields=fields, is_bigendian=False,
                      point_step=16, row_step=16 * COLUMNS, is_dense=True)
    msg.header.frame_id = 'chinook/os_sensor'

    def extra(write, k, stamp):
        if k % (100 // CLOUD_HZ):
            return
        from rospy import Time
        when = Time(stamp // 1000000000, stamp % 1000000000)
        msg.header.stamp = when
        msg.data = data[(k // 10) % len(data)]
        write(CLOUD_TOPIC, msg, when)
    return extra


# A small go-between that forks the measured process and reports its peak RSS: Linux
# counts a forked child's copy of its parent's memory into the child's ru_maxrss, so
# forking from this benchmark (which holds a few clouds) would inflate the figure.
_PEAK_RSS = """
import os, sys
pid = os.fork()
if pid == 0:
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    os.execv(sys.argv[1], sys.argv[1:])
_, status, usage = os.wait4(pid, 0)
print(usage.ru_maxrss, os.waitstatus_to_exitcode(status))
"""


def cli_process(paths, bag, out, pip_venv=None):
    """The whole `subt_score score` process, of the catkin build or (with `pip_venv`)
    of the pip install with nothing but PATH and HOME: (wall s, peak RSS MB, exit code,
    results JSON)."""
    name = 'pip.json' if pip_venv else 'cli.json'
    cmd = ([os.path.join(pip_venv, 'bin', 'subt_score')] if pip_venv else
           [sys.executable, os.path.join(REPO, 'scripts', 'subt_score')])
    cmd += ['score', '--bag', bag,
            '--odom-only', '--ground-truth', paths['gt.txt'], '--fiducials', paths['fiducials.txt'],
            '--artifacts', paths['artifacts'], '--json', os.path.join(out, name)]
    env = ({'PATH': '/usr/bin:/bin', 'HOME': os.environ.get('HOME', '/tmp')} if pip_venv
           else None)
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, '-c', _PEAK_RSS] + cmd, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True, env=env)
    wall = time.perf_counter() - t
    try:
        rss_kb, rc = (int(v) for v in proc.stdout.split())
    except ValueError:
        rss_kb, rc = 0, proc.returncode or 1
    if rc != 0:
        print(proc.stderr, file=sys.stderr)
        return wall, rss_kb / 1024.0, rc, None
    with open(os.path.join(out, name)) as f:
        return wall, rss_kb / 1024.0, rc, json.load(f)


def drop_caches():
    """True when the page cache was dropped (root, and the machine allows it)."""
    try:
        os.sync()
        with open(DROP_CACHES, 'w') as f:
            f.write('3\n')
        return True
    except OSError:
        return False


def measure(label, paths, bag, duration, directory, repeat, cold, pip_venv=None):
    size_gb = os.path.getsize(bag) / 1e9
    ours, theirs, cpu = [], [], []
    for _ in range(repeat):  # interleaved, so both see the same machine state
        theirs.append(timed(bare_read, bag)[0])
        c = time.process_time()
        dt, run = timed(score_once, dict(paths, bag=bag), directory)
        cpu.append(time.process_time() - c)
        ours.append(dt)
    t_ours, t_theirs, t_cpu = min(ours), min(theirs), min(cpu)
    wall, rss, rc, cli_json = cli_process(paths, bag, directory)
    if pip_venv:
        pip_wall, pip_rss, pip_rc, pip_json = cli_process(paths, bag, directory, pip_venv)
    r = run.results
    src = run.source
    print('  %s: %.0f s, %.2f GB, %d TF messages; %d/%d scored, rmse %.2g m'
          % (label, duration, size_gb, src.messages, r['score'], r['reports'], r['rmse']))
    print('    offline scoring, in process:        %.3f s = %.0fx real time (best of %d; '
          'target >= 1000x); its CPU time %.3f s = %.0fx; reading the TF %.3f s of it'
          % (t_ours, duration / t_ours, repeat, t_cpu, duration / t_cpu, run.seconds['tf']))
    print('    rosbag Python read of /tf:          %.3f s = %.0fx real time; ours takes %.2fx '
          'its time (target < 1)' % (t_theirs, duration / t_theirs, t_ours / t_theirs))
    print('    subt_score score, whole process:    catkin %.3f s = %.0fx real time, peak RSS %.0f '
          'MB, exit %d' % (wall, duration / wall, rss, rc))
    if pip_venv:
        same = (pip_json is not None and cli_json is not None and
                json.dumps(pip_json, sort_keys=True) == json.dumps(cli_json, sort_keys=True))
        print('                                        pip    %.3f s = %.0fx real time, peak RSS %.0f '
              'MB, exit %d; the same JSON: %s' % (pip_wall, duration / pip_wall, pip_rss, pip_rc,
                                                 'yes' if same else 'NO'))
        rc = rc or pip_rc or (0 if same else 1)
    else:
        print('                                        pip    not measured (no pip install: '
              'make pip-venv, or --pip-venv DIR)')
    print('                                        (targets: >= 1000x real time, peak RSS '
          '< 200 MB, for both)')
    print('    bytes our reader read of the bag:   %.2f MB of %.0f MB (%.3f%%)'
          % (src.bytes_read / 1e6, size_gb * 1e3, 100.0 * src.bytes_read / (size_gb * 1e9)))
    row = {'ours': t_ours, 'cpu': t_cpu, 'rosbag': t_theirs, 'rss': rss, 'rc': rc}
    if cold:
        if drop_caches():
            t_cold_ours = timed(score_once, dict(paths, bag=bag), directory)[0]
            drop_caches()
            t_cold_theirs = timed(bare_read, bag)[0]
            print('    cold cache: ours %.2f s (%.0fx real time), rosbag %.2f s: %.2fx its time'
                  % (t_cold_ours, duration / t_cold_ours, t_cold_theirs, t_cold_ours / t_cold_theirs))
            row.update(cold_ours=t_cold_ours, cold_rosbag=t_cold_theirs)
        else:
            print('    cold cache: not measured (%s cannot be written here)' % DROP_CACHES)
    return row


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--durations', default='120,240',
                        help='run lengths, s, comma separated (21 MB of bag a second)')
    parser.add_argument('--repeat', type=int, default=3, help='timings per measurement')
    parser.add_argument('--no-cold', action='store_true', help='do not drop the page cache')
    parser.add_argument('--keep', action='store_true', help='keep the temporary directory')
    parser.add_argument('--pip-venv', default=PIP_VENV if os.path.isfile(
        os.path.join(PIP_VENV, 'bin', 'subt_score')) else None,
        help='a venv with the pip install (default %s, made by make pip-venv)' % PIP_VENV)
    args = parser.parse_args()
    durations = sorted(float(d) for d in args.durations.split(','))
    rows, ok = [], True
    with work_dir('bench_heavy_', args.keep) as directory:
        print('bench_heavy_bag: the run of bench_offline plus a %d Hz PointCloud2 of %d x %d '
              'points (%.1f MB a cloud)' % (CLOUD_HZ, RINGS, COLUMNS, RINGS * COLUMNS * 16 / 1e6))
        for i, duration in enumerate(durations):
            # the shortest also as lz4, the others uncompressed only (disk is shared)
            compressions = ('none', 'lz4') if i == 0 else ('none',)
            t_write, paths = timed(write_run, directory, duration, 'heavy_%d' % duration,
                                   lidar_stream(), compressions)
            print('  wrote %s in %.0f s' % (', '.join(os.path.basename(paths['bag_' + c])
                                                       for c in compressions), t_write))
            for c in compressions:
                bag = paths['bag_' + c]
                label = '%s chunks' % ('uncompressed' if c == 'none' else c)
                row = measure(label, paths, bag, duration, directory, args.repeat, not args.no_cold,
                              args.pip_venv)
                row.update(compression=c, duration=duration)
                rows.append(row)
                ok = ok and row['rc'] == 0
                os.unlink(bag)  # free the disk before the next one
        plain = [r for r in rows if r['compression'] == 'none']
        print('  peak RSS over the sizes: %s MB' % ', '.join('%.0f' % r['rss'] for r in plain))
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
