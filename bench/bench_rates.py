#!/usr/bin/env python3
"""bench_rates: the highest playback rate the online pipeline holds, on the sample runs.

For each course run (`sr_B_loop`, `ex_B_drifts`: 10-11 minutes of bag, 50 Hz odometry)
it plays the bag through score.launch (odometry only, its own master on a private port)
at rising rates and compares each result with the offline `subt_score score` of the
same bag. A rate holds when every report's status and the score equal offline's, the
positions agree within 1e-6 m and the scoring node says no TF was dropped
(`tf_dropped: false`); the first rate that does not hold ends the run's row. Prints one
line per rate (wall time, the backlog the node waited for after the player ended,
samples lost) and the highest rate that held per run.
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
RATES = (50, 100, 150, 200, 300, 400)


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


def online(run, bag, rate, port, out_dir):
    artifacts, gt, fiducials = inputs(run)
    results = os.path.join(out_dir, '%s_%g.json' % (run, rate))
    course = 'ex' if run.startswith('ex') else 'sr'
    env = dict(os.environ, ROS_MASTER_URI='http://localhost:%d' % port)
    started = time.time()
    subprocess.run(['roslaunch', '-p', str(port), 'subt_scoring', 'score.launch', 'bag:=' + bag,
                    'artifacts:=' + artifacts, 'ground_truth:=' + gt, 'fiducials:=' + fiducials,
                    'course:=' + course, 'odom_only:=true', 'rate:=%g' % rate,
                    'results:=' + results], env=env, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, timeout=900)
    with open(results) as f:
        return json.load(f), time.time() - started


def measure(out_dir):
    held = {}
    port = 11760
    for run in RUNS:
        bag = bag_of(run, out_dir)
        reference = offline(run, bag, out_dir)
        held[run] = None
        for rate in RATES:
            port += 1
            data, wall = online(run, bag, rate, port, out_dir)
            diff, same = agreement(data, reference)
            delivery = data.get('tf_delivery') or {}
            missing = sum(m['missing'] for m in (delivery.get('missing') or {}).values())
            holds = diff is not None and diff < 1e-6 and same and data.get('tf_dropped') is False
            print('%-11s %4gx: %5.1f s wall, backlog %4.1f s, %5d of %d TF samples lost, '
                  'positions %s, statuses and score %s: %s'
                  % (run, rate, wall, delivery.get('backlog_s') or 0.0, missing,
                     delivery.get('bag_samples') or 0,
                     'within %.1e m' % diff if diff is not None else 'not comparable',
                     'equal' if same else 'DIFFER', 'holds' if holds else 'does NOT hold'),
                  flush=True)
            if not holds:
                break
            held[run] = rate
    for run, rate in held.items():
        print('highest rate that held for %s: %s' % (run, '%gx' % rate if rate else 'none tried'))
    return 0


def main():
    # the bags, results and logs a measurement writes go with it
    with work_dir('bench_rates_') as out_dir:
        return measure(out_dir)


if __name__ == '__main__':
    sys.exit(main())
