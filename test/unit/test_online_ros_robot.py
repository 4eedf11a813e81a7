"""A ROS robot's bag scored online: `roslaunch subt_scoring score.launch` on `ros_robot`
with its frames (integration: roslaunch starts a master of its own on a free port; real
rosbag play --clock, tf_filter, frame_aligner, scoring_node and tf2).

Run from pytest rather than rostest because what every node prints is asserted: the
bag repeats every odometry stamp, where tf2 alone prints two lines per repeat in every
node with a TF listener. Odometry only (`odom_only:=true`, the identity
`map -> odom`) and the bag's own localization (`bag_map:=true`), each against the
generator's truth, the offline score of the same bag, and the true travelled distance.
"""

import progress  # (test/progress.py: no deadline, a stall)
import json
import math
import os
import subprocess

import pytest

from ros_processes import free_port, ros_env
from subt_scoring.offline import offline
from subt_scoring.core.config import ScoringConfig
from test_ros_robot import FIDUCIALS, GT, assert_reports, expected

RATE = 10


def launch(paths, out, *args, timeout=240):
    """Run score.launch to its end; (results or None, everything printed)."""
    port = free_port()
    results = str(out / 'online.json')
    p = progress.run(['roslaunch', '-p', str(port), 'subt_scoring', 'score.launch',
                        'bag:=' + paths['bag'], 'artifacts:=' + paths['artifacts'],
                        'results:=' + results, 'rate:=%d' % RATE, 'odom_frame:=odom',
                        'base_frame:=base_link'] + list(args),
                       env=ros_env(port), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       text=True)
    if not os.path.exists(results):
        return None, p.stdout
    with open(results) as f:
        return json.load(f), p.stdout


def offline_results(paths, **tf):
    cfg = ScoringConfig(ground_truth=GT, fiducials=FIDUCIALS, artifacts=paths['artifacts'],
                        results=os.devnull, odom_frame='odom', base_frame='base_link')
    return offline.score(cfg, offline.TfOptions(**tf)).results


def assert_online_is_offline(online, off):
    assert [d['status'] for d in online['reports_detail']] == \
        [d['status'] for d in off['reports_detail']]
    for a, b in zip(online['reports_detail'], off['reports_detail']):
        assert math.dist(a['position'], b['position']) < 1e-6
    assert online['alignment']['fiducials'] == off['alignment']['fiducials']
    assert online['length_m'] == pytest.approx(off['length_m'], rel=0.01)


def assert_bounded_output(text, n):
    """No line of tf2's, one line per node the first time a link repeats, one count."""
    lines = text.splitlines()
    assert not [l for l in lines if 'TF_REPEATED_DATA' in l]
    first = [l for l in lines if 'odom -> base_footprint repeats a stamp it already has' in l]
    assert len(first) == 2  # scoring_node and frame_aligner
    counts = [l for l in lines if 'repeated a stamp already read' in l]
    assert len(counts) == 1 and ': %d samples repeated' % n in counts[0]


@pytest.mark.parametrize('mode', ['odom_only', 'bag_map'])
def test_scored_online_in_the_robots_own_frames(ros_robot_run, tmp_path, mode):
    r, paths, truth = ros_robot_run
    online, text = launch(paths, tmp_path, mode + ':=true')
    assert online is not None, text[-3000:]
    assert online['tf_dropped'] is False, online['tf_delivery']
    assert_reports(online, expected(truth, slam=mode == 'bag_map'))
    if mode == 'odom_only':
        off = offline_results(paths, bags=[paths['bag']], odom_only=True)
    else:
        off = offline_results(paths, slam_bags=[paths['bag']])   # the offline twin
    assert_online_is_offline(online, off)
    assert online['length_m'] == pytest.approx(truth['true_path_length_m'], rel=0.02)
    assert online['tf_repeated'] == truth['tf_repeated'] == off['tf_repeated']
    delivery = online['tf_delivery']
    assert delivery['missing'] == {} and delivery['rate'] == RATE
    # the bag's samples after the strip rule: odometry, and with bag_map its localization
    assert delivery['bag_samples'] == r.n + ((r.n + 4) // 5 if mode == 'bag_map' else 0)
    assert_bounded_output(text, r.n)


def test_bag_map_refuses_a_second_map_source(ros_robot_run, tmp_path):
    _, paths, _ = ros_robot_run
    online, text = launch(paths, tmp_path, 'bag_map:=true', 'odom_only:=true', timeout=120)
    assert online is None
    refused = [l for l in text.splitlines() if 'scoring_node cannot start' in l]
    assert len(refused) == 1 and 'bag_map:=true' in refused[0] and 'odom_only:=true' in refused[0]
