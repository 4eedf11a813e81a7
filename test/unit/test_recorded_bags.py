"""Bags written by ROS's own recorder score as the bag they recorded (integration: a
master of its own, real rosbag play and record).

`rosbag play --clock` plays the sample run while a second node publishes on /tf and
/tf_static (so each topic has several connections, as every real robot's bag does), and
four C++ recorders (`rosrun rosbag record /tf /tf_static`) record it at once: default
options, `--lz4`, `--bz2` and `--chunksize=16`. Each recorded bag must score as the
source bag does (statuses, score, positions within 1e-9 m). A fifth recorder is
SIGKILLed: its `.bag.active` is refused in one line naming `rosbag reindex`, and after
`rosbag reindex` it scores too.
"""

import progress  # (test/progress.py: no deadline, a stall)
import math
import os
import signal
import subprocess
import sys
import time

import pytest
import rosbag

from ros_processes import ros_master, stop, subscribers, wait_until
from subt_scoring.offline import offline
from subt_scoring.core.config import ScoringConfig

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BAG = os.path.join(REPO, 'artifacts', 'sample_sr.bag')
ARTIFACTS = os.path.join(REPO, 'artifacts', 'sample_sr.bag.artifacts')
GT = os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt')
FIDUCIALS = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')
SCRIPT = os.path.join(REPO, 'scripts', 'subt_score')
RATE = 20
RECORDERS = {'default': [], 'lz4': ['--lz4'], 'bz2': ['--bz2'], 'chunk16': ['--chunksize=16'],
             'killed': []}

#: The second node: on sim time, a wheel on /tf every time the clock moves, a lidar
#: mount latched on /tf_static: frames the scored chain never uses.
SECOND_PUBLISHER = r'''
import time
import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped
rospy.init_node('second_publisher')
def tf(parent, child, stamp):
    t = TransformStamped()
    t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, parent, child
    t.transform.rotation.w = 1.0
    return t
tf2_ros.StaticTransformBroadcaster().sendTransform(
    tf('chinook/base', 'chinook/lidar', rospy.Time(0)))
wheel = tf2_ros.TransformBroadcaster()
last = rospy.Time(0)
while not rospy.is_shutdown():
    now = rospy.Time.now()
    if now > last:
        wheel.sendTransform(tf('chinook/base', 'chinook/wheel', now))
        last = now
    time.sleep(0.02)
'''


def score(path):
    cfg = ScoringConfig(ground_truth=GT, fiducials=FIDUCIALS, artifacts=ARTIFACTS,
                        results=os.devnull, algorithm='Odometry')
    return offline.score(cfg, offline.TfOptions(bags=[path], odom_only=True)).results


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp('recorded')
    procs = []
    with ros_master() as env:
        def start(cmd, **kw):
            p = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL, **kw)
            procs.append(p)
            return p
        try:
            subprocess.run(['rosparam', 'set', '/use_sim_time', 'true'], env=env, check=True)
            # paused, the player publishes its start time on /clock: the recorders (which
            # wait for a valid time) subscribe before a message is played
            player = start(['rosbag', 'play', '--clock', '--pause', '-r', str(RATE), BAG,
                            '__name:=player'])
            second = start([sys.executable, '-c', SECOND_PUBLISHER])
            recorders = {name: start(['rosrun', 'rosbag', 'record', '__name:=rec_' + name,
                                      '-O', str(out / (name + '.bag')), '/tf', '/tf_static']
                                     + options)
                         for name, options in RECORDERS.items()}
            for topic in ('/tf', '/tf_static'):
                wait_until(lambda: {'/rec_' + n for n in RECORDERS} <= subscribers(env, topic),
                           'the recorders subscribing to ' + topic,
                           lambda: (sorted(subscribers(env, topic)),
                                    sum(progress.cpu_seconds(p.pid) for p in procs)))
            time.sleep(2.0)   # registered is not yet connected: let the connections form
            progress.run(['rosservice', 'call', '/player/pause_playback', 'data: false'],
                           env=env, check=True, stdout=subprocess.DEVNULL)
            # (as long as it plays: its CPU time grows)
            progress.wait_until(lambda: player.poll() is not None, 'the player',
                                progress=lambda: progress.cpu_seconds(player.pid))
            time.sleep(1.0)   # the recorders write what they have received
            stop(recorders['killed'], signal.SIGKILL)
            for name, p in recorders.items():
                stop(p)   # SIGINT: the recorder closes its bag
            stop(second)
        finally:
            for p in procs:
                stop(p, signal.SIGKILL)
    return out


def test_each_topic_has_several_connections(recorded):
    with rosbag.Bag(str(recorded / 'default.bag')) as bag:
        per_topic = {}
        for c in bag._connections.values():
            callerid = c.header['callerid']
            per_topic.setdefault(c.topic, set()).add(
                callerid.decode() if isinstance(callerid, bytes) else callerid)
    assert per_topic['/tf'] == {'/player', '/second_publisher'}
    assert per_topic['/tf_static'] == {'/player', '/second_publisher'}


@pytest.mark.parametrize('name', ['default', 'lz4', 'bz2', 'chunk16'])
def test_recorded_bag_scores_as_its_source(recorded, name):
    path = str(recorded / (name + '.bag'))
    if name in ('lz4', 'bz2'):
        with rosbag.Bag(path) as bag:
            assert bag.get_compression_info().compression == name
    if name == 'chunk16':
        with rosbag.Bag(path) as bag:
            assert len(bag._chunks) > 100
    assert_same(score(path), score(reference_bag(path, recorded / (name + '.reference.bag'))))


def reference_bag(recorded_path, out_path):
    """The source bag as far as `recorded_path` holds it: every /tf transform of the
    player's that the recording has (by child and stamp), with the source's record times,
    and /tf_static. rosbag record drops what its 100-message queue cannot hold when the
    machine is busy (measured: 0.32 m on a report beside other builds): a recording then
    scores as the messages it holds, which is what this compares it with, whatever the
    machine's speed."""
    kept = set()
    with rosbag.Bag(str(recorded_path)) as bag:
        for topic, msg, _, header in bag.read_messages(topics=['/tf'], return_connection_header=True):
            callerid = header.get('callerid', b'')
            if (callerid.decode() if isinstance(callerid, bytes) else callerid) != '/player':
                continue
            for t in msg.transforms:
                kept.add((t.child_frame_id, t.header.stamp.to_nsec()))
    total = 0
    with rosbag.Bag(BAG) as source, rosbag.Bag(str(out_path), 'w') as out:
        for topic, msg, t in source.read_messages():
            if topic == '/tf':
                total += len(msg.transforms)
                msg.transforms = [x for x in msg.transforms
                                  if (x.child_frame_id, x.header.stamp.to_nsec()) in kept]
                if not msg.transforms:
                    continue
            out.write(topic, msg, t)
    assert kept, '%s holds none of the player\'s TF' % recorded_path
    print('%s holds %d of the source\'s %d TF samples' % (recorded_path, len(kept), total))
    return str(out_path)


def assert_same(got, want):
    assert (got['score'], got['reports']) == (want['score'], want['reports'])
    assert got['alignment']['fiducials'] == want['alignment']['fiducials']
    for a, b in zip(got['reports_detail'], want['reports_detail']):
        assert (a['label'], a['time'], a['status']) == (b['label'], b['time'], b['status']), \
            a['reason']
        if b['position'] is None:
            assert a['position'] is None
        else:
            assert math.dist(a['position'], b['position']) < 1e-9
    assert len(got['reports_detail']) == len(want['reports_detail'])


def test_killed_recorder_is_refused_then_reindexed(recorded, tmp_path):
    active = recorded / 'killed.bag.active'
    assert active.exists() and not (recorded / 'killed.bag').exists()
    p = progress.run([sys.executable, SCRIPT, 'score', '--bag', str(active), '--odom-only',
                        '--ground-truth', GT, '--fiducials', FIDUCIALS, '--artifacts', ARTIFACTS,
                        '--json', str(tmp_path / 'r.json')],
                       capture_output=True, text=True)
    assert p.returncode == 1
    assert len(p.stderr.splitlines()) == 1 and 'rosbag reindex' in p.stderr, p.stderr
    assert str(active) in p.stderr
    progress.run(['rosbag', 'reindex', str(active)], check=True, capture_output=True)
    got = score(str(active))
    want = score(reference_bag(active, tmp_path / 'killed.reference.bag'))
    # what a SIGKILLed recorder had not written yet is lost: the end of the run. Every
    # report scores as the source does as far as the recording holds it (the reports
    # after the TF's new end no_transform, for want of TF: "into the future")
    assert_same(got, want)
    statuses = [d['status'] for d in got['reports_detail']]
    if 'no_transform' in statuses:
        first = statuses.index('no_transform')
        assert all(d['status'] == 'no_transform' and 'into the future' in d['reason']
                   for d in got['reports_detail'][first:]), got['reports_detail']
