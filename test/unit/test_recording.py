"""The scoring node's recording (record:=, subt_scoring.online.recording), without a master.

The queue and the writer thread with a writer of this file's own (order, times, the
.active file, a failing disk, a put that never waits), then rosbag's writer
(ros_conversions.BagWriter): the sample run's TF fed as scoring_node's listener takes
it (after tf_filter's strip rule), rescored offline, gives what the bag itself gives.
"""

import os
import threading
import time

import pytest

from subt_scoring.online.recording import ACTIVE_SUFFIX, Recording, RecordingError

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ARTIFACTS = os.path.join(REPO, 'artifacts')
BAG = os.path.join(ARTIFACTS, 'sample_sr.bag')
GT = os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt')
FIDUCIALS = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')


class ListWriter:
    """A writer that keeps what it is given; `delay_s` a write (a slow disk), `fail_after`
    writes it raises OSError (a full disk)."""

    def __init__(self, path, delay_s=0.0, fail_after=None):
        self.path = path
        self.items = []
        self.closed = False
        self.delay_s = delay_s
        self.fail_after = fail_after
        open(path, 'w').close()

    def write(self, topic, message, t_ns):
        if self.fail_after is not None and len(self.items) >= self.fail_after:
            raise OSError(28, 'No space left on device')
        if self.delay_s:
            time.sleep(self.delay_s)
        self.items.append((topic, message, t_ns))

    def close(self):
        self.closed = True


def opener(**kw):
    made = []

    def open_writer(path):
        made.append(ListWriter(path, **kw))
        return made[-1]
    return open_writer, made


def test_everything_put_is_written_in_order_then_renamed(tmp_path):
    path = str(tmp_path / 'sub' / 'rec.bag')
    open_writer, made = opener()
    rec = Recording(path, open_writer)
    assert os.path.exists(path + ACTIVE_SUFFIX) and not os.path.exists(path)
    for k in range(1000):
        rec.put('/tf' if k % 3 else '/markers', k, 1000 + k)
    assert rec.close() is True
    assert os.path.exists(path) and not os.path.exists(path + ACTIVE_SUFFIX)
    w = made[0]
    assert w.closed and [m for _, m, _ in w.items] == list(range(1000))
    assert [t for _, _, t in w.items] == [1000 + k for k in range(1000)]
    assert rec.written == {'/tf': 666, '/markers': 334}
    assert rec.close() is True  # idempotent
    rec.put('/tf', 'late', 5000)
    assert rec.late == 1 and len(w.items) == 1000
    assert 'rec.bag' in rec.summary() and '/tf 666' in rec.summary()


def test_put_never_waits_for_a_slow_writer(tmp_path):
    # the TF callback must not be slowed: 2000 puts while each write takes 1 ms
    open_writer, made = opener(delay_s=0.001)
    rec = Recording(str(tmp_path / 'rec.bag'), open_writer)
    started = time.perf_counter()
    for k in range(2000):
        rec.put('/tf', k, 1 + k)
    put_s = time.perf_counter() - started
    assert put_s < 0.5
    assert rec.pending() > 1000   # the writer is far behind, nothing dropped
    rec.close()
    assert [m for _, m, _ in made[0].items] == list(range(2000))


def test_puts_from_many_threads_all_arrive(tmp_path):
    open_writer, made = opener()
    rec = Recording(str(tmp_path / 'rec.bag'), open_writer)

    def feed(name):
        for k in range(500):
            rec.put(name, k, 10 + k)
    threads = [threading.Thread(target=feed, args=('/t%d' % i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    rec.close()
    for i in range(4):
        assert [m for topic, m, _ in made[0].items if topic == '/t%d' % i] == list(range(500))
    times = [t for _, _, t in made[0].items]
    assert times == sorted(times)  # never back in time within the file


def test_receive_times_before_the_clock_take_its_first_time(tmp_path):
    # use_sim_time before the first /clock: ROS time 0 (a latched static transform)
    open_writer, made = opener()
    rec = Recording(str(tmp_path / 'rec.bag'), open_writer)
    rec.put('/tf_static', 'identity', 0)
    rec.put('/scoring_node/markers', 'outline', 0)
    rec.put('/tf', 'a', 5000)
    rec.put('/scoring_node/markers', 'late by a thread', 4000)  # not back in time
    rec.put('/tf', 'b', 6000)
    rec.close()
    assert made[0].items == [('/tf_static', 'identity', 5000),
                             ('/scoring_node/markers', 'outline', 5000), ('/tf', 'a', 5000),
                             ('/scoring_node/markers', 'late by a thread', 5000),
                             ('/tf', 'b', 6000)]


def test_the_clock_gives_the_time_of_a_put_without_one(tmp_path):
    open_writer, made = opener()
    now = [7000]
    rec = Recording(str(tmp_path / 'rec.bag'), open_writer, clock=lambda: now[0])
    rec.put('/a', 1)
    now[0] = 9000
    rec.put('/a', 2)
    rec.close()
    assert [t for _, _, t in made[0].items] == [7000, 9000]


def test_a_slow_disk_is_waited_for_past_the_stall_bound(tmp_path):
    """close(stall_s) bounds a stretch with nothing written, not the whole wait: a queue
    that takes several times stall_s to write, a message at a time, is written whole."""
    path = str(tmp_path / 'rec.bag')
    open_writer, made = opener(delay_s=0.03)
    rec = Recording(path, open_writer)
    for k in range(120):   # about 3.6 s of writing, the bound 1 s
        rec.put('/tf', k, 1 + k)
    assert rec.close(stall_s=1.0) is True and rec.error is None
    assert [m for _, m, _ in made[0].items] == list(range(120))
    assert os.path.exists(path) and not os.path.exists(path + ACTIVE_SUFFIX)


def test_a_disk_that_hangs_is_given_up_after_the_stall_bound(tmp_path):
    path = str(tmp_path / 'rec.bag')
    release = threading.Event()
    open_writer, made = opener()
    rec = Recording(path, open_writer)
    made[0].write = lambda *a: release.wait()   # no write ever returns
    for k in range(3):
        rec.put('/tf', k, 1 + k)
    assert rec.close(stall_s=1.0) is False
    assert 'still queued, none written for 1 s' in rec.error
    assert os.path.exists(path + ACTIVE_SUFFIX) and not os.path.exists(path)
    release.set()


def test_a_failing_disk_stops_the_recording_not_the_run(tmp_path):
    path = str(tmp_path / 'rec.bag')
    open_writer, made = opener(fail_after=10)
    rec = Recording(path, open_writer)
    for k in range(50):
        rec.put('/tf', k, 1 + k)   # never raises
    assert rec.close() is False
    assert len(made[0].items) == 10 and rec.lost == 40
    assert 'No space left on device' in rec.error
    # the file is never mistaken for a whole one
    assert os.path.exists(path + ACTIVE_SUFFIX) and not os.path.exists(path)
    assert 'INCOMPLETE' in rec.summary() and '40 messages lost' in rec.summary()


def test_a_recording_that_cannot_be_opened_is_refused(tmp_path):
    blocker = tmp_path / 'file'
    blocker.write_text('')
    with pytest.raises(RecordingError, match='cannot write the recording .*file/rec.bag'):
        Recording(str(blocker / 'rec.bag'), ListWriter)


def test_a_previous_runs_recording_is_replaced(tmp_path):
    path = tmp_path / 'rec.bag'
    path.write_text('old')
    (tmp_path / ('rec.bag' + ACTIVE_SUFFIX)).write_text('old, cut short')
    open_writer, made = opener()
    rec = Recording(str(path), open_writer)
    assert not path.exists()
    rec.put('/tf', 1, 1)
    rec.close()
    assert path.read_text() == '' and made[0].items == [('/tf', 1, 1)]


# ------------------------------------------------------------ rosbag's writer, rescored

needs_bag = pytest.mark.skipif(not os.path.exists(BAG),
                               reason='the sample bag is made by make bags')


def feed_like_the_listener(bag_path, rec, strip):
    """Put the bag's TF into `rec` as scoring_node's listener takes it: after tf_filter's
    strip rule, one TFMessage per message received, at the time it was received (the
    bag's record time); the odom_only identity first, latched before the clock runs.
    Returns the TfGaps of what was fed."""
    import rosbag
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage
    from subt_scoring.ros.ros_conversions import strip_frames, time_to_ns
    from subt_scoring.core.tf_gaps import TfGaps
    fed = TfGaps()
    identity = TransformStamped()
    identity.header.frame_id, identity.child_frame_id = 'map', 'chinook/odom'
    identity.transform.rotation.w = 1.0
    rec.put('/tf_static', TFMessage(transforms=[identity]), 0)
    fed.add('map', 'chinook/odom', 0, static=True)
    with rosbag.Bag(bag_path) as bag:
        for topic, msg, t in bag.read_messages(['/tf', '/tf_static']):
            kept = strip_frames(msg, strip)
            if kept:
                rec.put(topic, TFMessage(transforms=kept), time_to_ns(t))
                for tr in kept:
                    fed.add(tr.header.frame_id, tr.child_frame_id,
                            0 if topic == '/tf_static' else time_to_ns(tr.header.stamp),
                            static=topic == '/tf_static')
    return fed


@needs_bag
def test_a_recording_written_this_way_rescores_as_what_was_fed(tmp_path):
    import rosbag
    from subt_scoring.offline import offline
    from subt_scoring.core.config import ScoringConfig, default_strip_frames
    from subt_scoring.offline.offline import TfOptions
    from subt_scoring.ros.ros_conversions import BagWriter, time_to_ns
    from subt_scoring.online.tf_delivery import recording_line
    from subt_scoring.offline.tf_source import read_bags
    path = str(tmp_path / 'recording.bag')
    rec = Recording(path, BagWriter)
    fed = feed_like_the_listener(BAG, rec, default_strip_frames('map', 'chinook/odom'))
    assert rec.close() is True and rec.error is None
    # the read-back check of scoring_node: every sample taken is in the recording
    assert recording_line(fed, read_bags([path], strip=()).gaps(), path) is None
    with rosbag.Bag(path) as bag:
        assert bag.get_compression_info().compression == 'lz4'
        times = [time_to_ns(t) for _, _, t in bag.read_messages()]
        start = time_to_ns(bag.read_messages(['/tf']).__next__()[2])
    assert times == sorted(times) and times[0] == start > 0   # rosbag play --clock: sane

    def cfg(name):
        return ScoringConfig(ground_truth=GT, fiducials=FIDUCIALS,
                             artifacts=os.path.join(ARTIFACTS, 'sample_sr.bag.artifacts'),
                             results=str(tmp_path / (name + '.json')), run='sample_sr')
    fed_run = offline.score(cfg('bag'), TfOptions(bags=[BAG], odom_only=True))
    rescored = offline.score(cfg('recording'), TfOptions(slam_bags=[path]))
    a, b = fed_run.results, rescored.results
    assert a['reports_detail'] == b['reports_detail']
    for key in ('score', 'reports', 'rmse', 'min_error', 'max_error', 'score_2d', 'rmse_2d',
                'relative_rmse', 'alignment', 'length_m'):
        assert a[key] == b[key], key


def test_a_topic_taken_as_received_is_written_as_its_type(tmp_path):
    """record_topics: a message taken as rospy.AnyMsg (serialized, with its publisher's
    connection header) reads back as the publisher's type."""
    import io
    import rosbag
    import rospy
    from nav_msgs.msg import Path
    from geometry_msgs.msg import PoseStamped
    from subt_scoring.ros.ros_conversions import BagWriter
    path = Path()
    path.header.frame_id = 'map'
    pose = PoseStamped()
    pose.pose.position.x = 1.25
    path.poses.append(pose)
    buff = io.BytesIO()
    path.serialize(buff)
    raw = rospy.AnyMsg()
    raw._buff = buff.getvalue()
    raw._connection_header = {'type': Path._type, 'md5sum': Path._md5sum,
                              'message_definition': Path._full_text, 'callerid': '/slam',
                              'latching': '1', 'topic': '/slam/path'}
    out = str(tmp_path / 'rec.bag')
    rec = Recording(out, BagWriter)
    rec.put('/slam/path', raw, 1500000000)
    assert rec.close() is True
    with rosbag.Bag(out) as bag:
        [(topic, msg, t)] = list(bag.read_messages())
        [conn] = bag._connections.values()
    assert topic == '/slam/path' and t.to_nsec() == 1500000000
    assert msg._type == 'nav_msgs/Path' and msg.poses[0].pose.position.x == 1.25
    assert conn.header['latching'] in ('1', b'1')   # rosbag play republishes it latched
