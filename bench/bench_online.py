#!/usr/bin/env python3
"""bench_online: the online pipeline at 1x, 10x and 50x, side by side in one run.

For each rate it plays the sample run through score.launch (odometry only, its own
roscore on a private port), samples each node's CPU time from /proc while it plays, and
compares the per-report darpa positions with the offline `subt_score score` on the same
bag. At 1x only the first 60 s of the bag are played (its reports come later), so that
row measures CPU only. Prints one line per rate.
"""

import json
import os
import subprocess
import sys
import time
import xmlrpc.client

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_offline import work_dir  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BAG = os.path.join(REPO, 'artifacts', 'sample_sr.bag')
ARTIFACTS = os.path.join(REPO, 'artifacts', 'sample_sr.bag.artifacts')
GT = os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt')
FIDUCIALS = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')
NODES = ('/scoring_node', '/frame_aligner', '/tf_filter', '/player')
TICK = os.sysconf('SC_CLK_TCK')


def cpu_seconds(pid):
    with open('/proc/%d/stat' % pid) as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK  # utime + stime


def node_pids(master_uri):
    import rosgraph
    master = rosgraph.Master('/bench_online', master_uri=master_uri)
    pids = {}
    for name in NODES:
        try:
            uri = master.lookupNode(name)
            pids[name] = xmlrpc.client.ServerProxy(uri).getPid('/bench_online')[2]
        except Exception:
            pass
    return pids


def play(rate, port, out_dir, play_args=''):
    """(results dict, {node: cpu %}, wall s) of one score.launch run."""
    results = os.path.join(out_dir, 'online_%g.json' % rate)
    env = dict(os.environ, ROS_MASTER_URI='http://localhost:%d' % port)
    cmd = ['roslaunch', '-p', str(port), 'subt_scoring', 'score.launch', 'bag:=' + BAG,
           'odom_only:=true', 'rate:=%g' % rate, 'results:=' + results]
    if play_args:
        cmd.append('play_args:=' + play_args)
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    pids, cpu, started = {}, {}, None
    try:
        while proc.poll() is None:
            if len(pids) < len(NODES):
                pids.update(node_pids(env['ROS_MASTER_URI']))
                if len(pids) == len(NODES) and started is None:
                    started = time.time()
                    base = {n: cpu_seconds(p) for n, p in pids.items()}
            for name, pid in pids.items():
                try:
                    cpu[name] = cpu_seconds(pid)
                except OSError:
                    pass  # the node has ended: keep its last reading
            time.sleep(0.2)
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(30)
    wall = time.time() - (started or time.time())
    with open(results) as f:
        data = json.load(f)
    usage = {n: 100.0 * (cpu[n] - base[n]) / wall for n in cpu if started and wall > 0}
    return data, usage, wall


def offline(out_dir):
    out = os.path.join(out_dir, 'offline.json')
    subprocess.run(['rosrun', 'subt_scoring', 'subt_score', 'score', '--bag', BAG, '--odom-only',
                    '--ground-truth', GT, '--fiducials', FIDUCIALS, '--artifacts', ARTIFACTS,
                    '--json', out], check=True, stdout=subprocess.DEVNULL)
    with open(out) as f:
        return json.load(f)


def agreement(online, reference):
    """Max position difference (m) and whether statuses and summary agree."""
    a, b = online['reports_detail'], reference['reports_detail']
    if len(a) != len(b):
        return None, False
    diffs = [np.linalg.norm(np.subtract(x['position'], y['position']))
             for x, y in zip(a, b) if x['position'] and y['position']]
    same = (all(x['status'] == y['status'] for x, y in zip(a, b))
            and online['score'] == reference['score'])
    return (max(diffs) if diffs else 0.0), same


def measure(out_dir):
    if not os.path.exists(BAG):
        print('bench_online: %s is made by make bags' % BAG)
        return 1
    reference = offline(out_dir)
    for i, (rate, args) in enumerate(((1, '-u 60'), (10, ''), (50, ''))):
        data, usage, wall = play(rate, 11720 + i, out_dir, args)
        cpu = ', '.join('%s %.0f%%' % (n.strip('/'), usage.get(n, float('nan'))) for n in NODES)
        if args:
            print('online %2gx (first 60 s of bag, %.0f s wall): CPU %s' % (rate, wall, cpu))
            continue
        diff, same = agreement(data, reference)
        verdict = ('agrees with offline: max position difference %.1e m, statuses and score %s'
                   % (diff, 'equal' if same else 'DIFFER')) if diff is not None else \
            'DIFFERS from offline: %d vs %d reports' % (len(data['reports_detail']),
                                                         len(reference['reports_detail']))
        print('online %2gx (%.0f s wall): CPU %s; %s' % (rate, wall, cpu, verdict))
    return 0


def main():
    # the bags, results and logs a measurement writes go with it
    with work_dir('bench_online_') as out_dir:
        return measure(out_dir)


if __name__ == '__main__':
    sys.exit(main())
