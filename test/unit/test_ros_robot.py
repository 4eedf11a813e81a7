"""A ROS robot's bag scored offline: `ros_robot` (subt_scoring.sim.ros_run) through
`subt_score`, as a user runs it.

The run's tree is a ROS navigation robot's (`map -> odom -> base_footprint -> base_link
-> camera_link -> camera_optical_frame`), its bag carries its own localization, every
odometry sample twice, and stamps with nanoseconds through `Time.from_sec`; its reports
are coded in the optical frame, the first fiducial at the first TF sample and the last
report at the last one. Expectations come from the generator's truth with the tests'
own Kabsch alignment (test/reference.py), the run length from its true travelled
distance.
"""

import progress  # (test/progress.py: no deadline, a stall)
import json
import os
import re
import subprocess
import sys

import genpy
import numpy as np
import pytest
import rosbag

from reference import expected_reports, placed_in_map, read_points
from subt_scoring.formats import format_stamp
from subt_scoring.sim import ros_run

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(REPO, 'scripts', 'subt_score')
GT = os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt')
FIDUCIALS = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')
ROS_FRAMES = ['--odom-frame', 'odom', '--base-frame', 'base_link']
POSITION_TOL = 1e-5   # m: a coded time is up to 0.5 us off its TF sample (about 1e-6 m)


@pytest.fixture
def run(ros_robot_run):
    return ros_robot_run


def score(tmp_path, paths, *args):
    out = str(tmp_path / 'r.json')
    p = progress.run([sys.executable, SCRIPT, 'score', '--ground-truth', GT, '--fiducials',
                        FIDUCIALS, '--artifacts', paths['artifacts'], '--json', out] + list(args),
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.returncode == 0, p.stderr
    return json.load(open(out)), p.stderr


def expected(truth, slam):
    lines = truth['reports'][ros_run.NAME + '.bag.artifacts']
    return expected_reports(lines, read_points(GT), dict(read_points(FIDUCIALS)),
                            placed_in_map(truth['T_base_report'], slam=slam))


def assert_reports(results, want):
    got = results['reports_detail']
    assert len(got) == len(want) == 2
    for d, (stamp, label, status, p, err, _) in zip(got, want):
        assert (d['label'], d['time'], d['status']) == (label, stamp / 1e9, status), d['reason']
        assert np.linalg.norm(np.array(d['position']) - p) < POSITION_TOL
        assert d['error'] == pytest.approx(err, abs=POSITION_TOL)


def test_the_bag_is_shaped_like_a_ros_robots(run):
    r, paths, truth = run
    links, statics, stamps = {}, set(), []
    with rosbag.Bag(paths['bag']) as bag:
        for topic, msg, _ in bag.read_messages(['/tf', '/tf_static']):
            for t in msg.transforms:
                if topic == '/tf_static':
                    statics.add((t.header.frame_id, t.child_frame_id))
                    continue
                key = (t.header.frame_id, t.child_frame_id)
                links[key] = links.get(key, 0) + 1
                if key == ('odom', 'base_footprint'):
                    stamps.append(t.header.stamp.to_nsec())
    assert statics == {('base_footprint', 'base_link'), ('base_link', 'camera_link'),
                       ('camera_link', 'camera_optical_frame')}
    assert links == {('odom', 'base_footprint'): 2 * r.n, ('map', 'odom'): (r.n + 4) // 5}
    # the robot's nanosecond clock through Time.from_sec, every sample twice
    assert stamps[::2] == stamps[1::2]
    assert stamps[::2] == [genpy.Time.from_sec(r._exact_ns(k) / 1e9).to_nsec() for k in range(r.n)]
    lines = truth['reports'][ros_run.NAME + '.bag.artifacts']
    first = min(lines, key=lambda e: e['stamp_ns'])
    last = max(lines, key=lambda e: e['stamp_ns'])
    # the file's %.6f: 0.3 us before the first TF sample, 0.3 us after the last
    assert first['label'] == 'fiducial_5' and first['stamp_ns'] == stamps[0] - 300
    assert last['label'] == 'cell_phone' and last['stamp_ns'] == stamps[-1] + 300
    assert format_stamp(last['stamp_ns']) == last['time']


def test_odometry_only_in_the_robots_own_frames(run, tmp_path):
    r, paths, truth = run
    results, stderr = score(tmp_path, paths, '--bag', paths['bag'], '--odom-only', *ROS_FRAMES)
    assert_reports(results, expected(truth, slam=False))
    assert sorted(results['alignment']['fiducials']) == ['fiducial_%d' % i for i in (4, 5, 6, 7)]
    # the length: base_link's odometry in odom against the true travelled distance (the
    # odometry's scale error is 0.8 %)
    assert results['length_m'] == pytest.approx(truth['true_path_length_m'], rel=0.02)
    assert results['length_reason'] is None
    assert results['tf_repeated'] == truth['tf_repeated'] == {'odom -> base_footprint': r.n}
    assert results['tf_dropped'] is False
    # one line for the repeats, none of tf2's
    assert 'TF_REPEATED_DATA' not in stderr
    assert stderr.splitlines() == ['WARNING: TF odom -> base_footprint: %d samples repeated a '
                                   'stamp already read (counted in tf_repeated, not read again)'
                                   % r.n]


def test_the_bags_own_localization(run, tmp_path):
    """--slam-bag: the bag's TF as it is, its map -> odom the system under test (the
    offline twin of bag_map:=true)."""
    r, paths, truth = run
    results, _ = score(tmp_path, paths, '--slam-bag', paths['bag'], *ROS_FRAMES)
    assert_reports(results, expected(truth, slam=True))
    assert results['length_m'] == pytest.approx(truth['true_path_length_m'], rel=0.02)


def test_frames_that_never_appear_give_no_length_and_say_why(run, tmp_path):
    r, paths, truth = run
    results, stderr = score(tmp_path, paths, '--bag', paths['bag'], '--odom-only')
    assert results['length_m'] is None
    assert 'chinook/base in chinook/odom' in results['length_reason']
    assert 'base_frame and odom_frame' in results['length_reason']
    unknown = [l for l in stderr.splitlines() if 'run length unknown' in l]
    assert len(unknown) == 1 and 'does not exist' in unknown[0]
    assert [d['status'] for d in results['reports_detail']] == ['no_transform'] * 2
    table = subprocess.run([sys.executable, SCRIPT, 'table', str(tmp_path / 'r.json')],
                           capture_output=True, text=True, check=True).stdout
    assert '| ros_robot | -      | -         | 0/2 ' in table  # no length: '-'


def test_the_edge_rule_stops_at_one_microsecond(run, tmp_path):
    """The first fiducial 2 us before the first TF sample and the last report 2 us after
    the last one (instead of 0.3 us) are outside the rule: not placed, tf2's reason."""
    r, paths, truth = run
    text = open(paths['artifacts']).read().splitlines()
    moved = []
    for line in text:
        tokens = line.split()
        if tokens and tokens[0] in ('fiducial_5', 'cell_phone'):
            stamp = r.tf_stamp_ns(0) - 2000 if tokens[0] == 'fiducial_5' else \
                r.tf_stamp_ns(r.n - 1) + 2000
            tokens[1] = format_stamp(stamp)
            line = ' '.join(tokens)
        moved.append(line)
    far = tmp_path / 'far.artifacts'
    far.write_text('\n'.join(moved) + '\n')
    results, _ = score(tmp_path, dict(paths, artifacts=str(far)), '--bag', paths['bag'],
                       '--odom-only', *ROS_FRAMES)
    assert sorted(results['alignment']['fiducials']) == ['fiducial_4', 'fiducial_6', 'fiducial_7']
    last = results['reports_detail'][-1]
    assert last['status'] == 'no_transform'
    ahead = re.search(r'extrapolation ([0-9.]+)s into the future', last['reason'])
    assert ahead and 2e-6 <= float(ahead.group(1)) < 3e-6, last['reason']


def test_export_tum_takes_the_base_frame(run, tmp_path):
    r, paths, truth = run
    out = tmp_path / 'r.tum'
    p = progress.run([sys.executable, SCRIPT, 'export-tum', '--bag', paths['bag'],
                        '--odom-only', '--fiducials', FIDUCIALS, '--artifacts',
                        paths['artifacts'], '-o', str(out)] + ROS_FRAMES,
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert 'poses of base_link in darpa' in p.stdout
    assert out.read_text().startswith('# base_link in darpa (aligned on fiducial_4, '
                                      'fiducial_5, fiducial_6, fiducial_7')
