#!/usr/bin/env python3
"""The sample run with a SLAM map topic, for the map scoring tests (map_scoring.test,
test_map_cli.py).

Reads artifacts/sample_sr.bag and the SR course's surveyed-cloud stand-in
(artifacts/sr_course_cloud.pcd) and writes OUT (default artifacts/sample_sr_map.bag):
the sample run's messages, plus `/slam/map` (sensor_msgs/PointCloud2, frame `map`),
partial maps as a SLAM publishes them: every 10 s of the run, the surveyed points within
RADIUS of the robot's true path over those 10 s that no earlier message held, and GHOSTS
points 7 m above the path (farther than any tolerance from every surveyed point: known
deviation). The points are put in the map frame of an odometry-only run (map ==
chinook/odom, `odom_only:=true`), by the run's true T_darpa_odom, so the fiducial
alignment of that run moves them back onto the survey up to its residual; and
`/slam/map_whole`, the map so far whole in each message (every 6th partial one and with
the last: the last one counts).

Beside it, OUT's `.truth.json`: T_darpa_map (the true one), the topics, RADIUS, GHOSTS
and the message count, from which the tests compute what the numbers must be.
"""

import argparse
import json
import os
import sys

import numpy as np
import rosbag

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
try:
    import subt_scoring  # noqa: F401  (the workspace's, with its C++ modules)
except ImportError:
    sys.path.insert(0, os.path.join(REPO, 'src'))

PERIOD_S = 10.0
RADIUS = 8.0        # m around the true path
GHOSTS = 40         # per message
GHOST_LIFT = 7.0    # m above the path
TOPIC = '/slam/map'
WHOLE_TOPIC = '/slam/map_whole'
WHOLE_EVERY = 6     # a whole map every 6th partial one (and with the last)
FRAME = 'map'


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--bag', default=os.path.join(REPO, 'artifacts', 'sample_sr.bag'))
    parser.add_argument('--ground-truth-cloud',
                        default=os.path.join(REPO, 'artifacts', 'sr_course_cloud.pcd'))
    parser.add_argument('--out', default=os.path.join(REPO, 'artifacts', 'sample_sr_map.bag'))
    args = parser.parse_args(argv)

    from scipy.spatial import cKDTree
    from subt_scoring.maps.cloud_io import read_point_cloud
    from subt_scoring.ros.ros_conversions import cloud_message, ns_to_time
    from subt_scoring.sim.run import SampleRun, _stamp, invert

    run = SampleRun()
    gt = read_point_cloud(args.ground_truth_cloud).points
    T_darpa_map = run.T_darpa_odom          # odometry only: map is chinook/odom
    T_map_darpa = invert(T_darpa_map)
    tree = cKDTree(gt)
    rng = np.random.RandomState(20)
    sent = np.zeros(len(gt), dtype=bool)
    every = int(round(PERIOD_S / 0.02))     # 50 Hz samples per message
    messages = []                           # (stamp_ns, points in map)
    for end in range(every, run.n + every, every):
        window = run.poses[max(0, end - every):min(end, run.n)]
        xyz = np.array([T[:3, 3] for T in window[::25]])
        near = np.zeros(len(gt), dtype=bool)
        for idx in tree.query_ball_point(xyz, RADIUS):
            near[idx] = True
        new = near & ~sent
        sent |= new
        ghosts = xyz[rng.randint(0, len(xyz), GHOSTS)] + rng.uniform(-0.5, 0.5, (GHOSTS, 3))
        ghosts[:, 2] += GHOST_LIFT
        darpa = np.vstack([gt[new], ghosts])
        stamp = _stamp(min(end, run.n) - 1)
        messages.append((stamp, darpa @ T_map_darpa[:3, :3].T + T_map_darpa[:3, 3]))

    tmp = args.out + '.tmp'
    with rosbag.Bag(args.bag) as src, rosbag.Bag(tmp, 'w') as out:
        for topic, msg, t in src.read_messages(raw=True):
            out.write(topic, msg, t, raw=True)
        whole = np.zeros((0, 3))
        for i, (stamp, points) in enumerate(messages):
            whole = np.vstack([whole, points])
            out.write(TOPIC, cloud_message(points, FRAME, stamp), ns_to_time(stamp))
            if i % WHOLE_EVERY == WHOLE_EVERY - 1 or i == len(messages) - 1:
                out.write(WHOLE_TOPIC, cloud_message(whole, FRAME, stamp), ns_to_time(stamp))
    os.replace(tmp, args.out)
    truth = {'generator': 'test/make_map_bag.py', 'bag': os.path.basename(args.out),
             'source_bag': os.path.basename(args.bag),
             'ground_truth_cloud': os.path.basename(args.ground_truth_cloud),
             'topic': TOPIC, 'whole_topic': WHOLE_TOPIC, 'frame': FRAME,
             'T_darpa_map': [[float(v) for v in row] for row in T_darpa_map],
             'period_s': PERIOD_S, 'radius_m': RADIUS, 'ghosts_per_message': GHOSTS,
             'ghost_lift_m': GHOST_LIFT, 'messages': len(messages),
             'points': int(sum(len(p) for _, p in messages)),
             'surveyed_points_sent': int(sent.sum())}
    with open(os.path.splitext(args.out)[0] + '.truth.json', 'w') as f:
        json.dump(truth, f, indent=1)
        f.write('\n')
    print('%s: %d map messages, %d points (%d surveyed, %d ghosts)' % (
        args.out, len(messages), truth['points'], truth['surveyed_points_sent'],
        GHOSTS * len(messages)))


if __name__ == '__main__':
    main()
