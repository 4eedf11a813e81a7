#!/usr/bin/env python3
"""bench_rates: the playback rates the online pipeline holds, with and without lockstep.

For each course run (`sr_B_loop`, `ex_B_drifts`: 10-11 minutes of bag, 50 Hz odometry)
it plays the bag through score.launch (odometry only, its own master on a private port)
at rising rates, each rate twice side by side: `lockstep:=false` (rosbag play as it is,
until a rate first fails) and `lockstep:=true` (the default: the player waits for the
scoring node), and compares each result with the offline `subt_score score` of the same
bag. A rate holds when every report's status and the score equal offline's, the
positions agree within 1e-6 m and the scoring node says no TF was dropped
(`tf_dropped: false`). Prints one line per run, rate and mode (wall time, the backlog
the node waited for after the player ended, samples lost, how long lockstep held the
player) and the highest rate that held per run and mode.
"""

import json
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_offline import work_dir  # noqa: E402
from bench_online import agreement  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RUNS = {'sr_B_loop': 'gt_sr_B.txt fiducials_sr.txt', 'ex_B_drifts': 'gt_ex_B.txt fiducials_ex.txt'}
RATES = (50, 150, 300, 600)


def bag_of(run, tmp):
    """The run's bag: artifacts/<run>.bag when built, else generated into `tmp`."""
    path = os.path.join(REPO, 'artifacts', run + '.bag')
    if os.path.exists(path):
        return path
    subprocess.run([sys.executable, os.path.join(REPO, 'scripts', 'make_sample_run'), '--run',
                    run, '--out-dir', tmp, '--bag-only'], check=True, stdout=subprocess.DEVNULL)
    return os.path.join(tmp, run + '.bag')


def inputs(run):
    gt, fiducials = RUNS[run].split()
    return (os.path.join(REPO, 'artifacts', run + '.bag.artifacts'),
            os.path.join(REPO, 'ground_truth', gt), os.path.join(REPO, 'ground_truth', fiducials))


def offline(run, bag, out_dir):
    artifacts, gt, fiducials = inputs(run)
    out = os.path.join(out_dir, run + '_offline.json')
    subprocess.run(['rosrun', 'subt_scoring', 'subt_score', 'score', '--bag', bag, '--odom-only',
                    '--ground-truth', gt, '--fiducials', fiducials, '--artifacts', artifacts,
                    '--json', out], check=True, stdout=subprocess.DEVNULL)
    with open(out) as f:
        return json.load(f)


def online(run, bag, rate, port, out_dir, lockstep):
    artifacts, gt, fiducials = inputs(run)
    results = os.path.join(out_dir, '%s_%g_%s.json' % (run, rate, lockstep))
    course = 'ex' if run.startswith('ex') else 'sr'
    env = dict(os.environ, ROS_MASTER_URI='http://localhost:%d' % port)
    started = time.time()
    subprocess.run(['roslaunch', '-p', str(port), 'subt_scoring', 'score.launch', 'bag:=' + bag,
                    'artifacts:=' + artifacts, 'ground_truth:=' + gt, 'fiducials:=' + fiducials,
                    'course:=' + course, 'odom_only:=true', 'rate:=%g' % rate,
                    'lockstep:=%s' % str(lockstep).lower(), 'results:=' + results], env=env, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, timeout=900)
    with open(results) as f:
        return json.load(f), time.time() - started


def measure(out_dir):
    held = {}
    port = 11760
    for run in RUNS:
        bag = bag_of(run, out_dir)
        reference = offline(run, bag, out_dir)
        failed = {False: False, True: False}
        for rate in RATES:
            for lockstep in (False, True):
                if failed[lockstep]:
                    continue
                port += 1
                data, wall = online(run, bag, rate, port, out_dir, lockstep)
                diff, same = agreement(data, reference)
                delivery = data.get('tf_delivery') or {}
                missing = sum(m['missing'] for m in (delivery.get('missing') or {}).values())
                holds = (diff is not None and diff < 1e-6 and same
                         and data.get('tf_dropped') is False)
                ls = delivery.get('lockstep') or {}
                print('%-11s %4gx lockstep %-5s: %5.1f s wall, backlog %4.1f s, %5d of %d TF '
                      'samples lost, played at %5.1fx (let go %d times), positions %s, '
                      'statuses and score %s: %s'
                      % (run, rate, str(lockstep).lower(), wall, delivery.get('backlog_s') or 0.0,
                         missing, delivery.get('bag_samples') or 0, ls.get('played_rate') or 0.0,
                         ls.get('released', 0),
                         'within %.1e m' % diff if diff is not None else 'not comparable',
                         'equal' if same else 'DIFFER', 'holds' if holds else 'does NOT hold'),
                      flush=True)
                if holds:
                    held[run, lockstep] = rate
                else:
                    failed[lockstep] = True
    for run in RUNS:
        for lockstep in (False, True):
            rate = held.get((run, lockstep))
            print('highest rate that held for %s, lockstep %s: %s'
                  % (run, str(lockstep).lower(), '%gx' % rate if rate else 'none'))
    return 0


def main():
    # the bags, results and logs a measurement writes go with it
    with work_dir('bench_rates_') as out_dir:
        return measure(out_dir)


if __name__ == '__main__':
    sys.exit(main())
