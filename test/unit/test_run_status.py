"""scoring_node's ~status and what it reads of a SLAM's output, without a master: the
message conversions of ros_conversions (RunStatus both ways, a Header's stamp from the raw
bytes of any message that starts with one), against messages serialized by genpy itself."""

import io

import pytest

rospy = pytest.importorskip('rospy')

from subt_scoring.ros.ros_conversions import header_stamp_ns, run_status_message, run_status_state  # noqa: E402
from subt_scoring.online.run_watch import RunWatch  # noqa: E402


def raw(msg):
    """A rospy.AnyMsg as a subscriber receives `msg` (its bytes and connection header)."""
    buff = io.BytesIO()
    msg.serialize(buff)
    out = rospy.AnyMsg()
    out._buff = buff.getvalue()
    out._connection_header = {'type': msg._type, 'message_definition': msg._full_text}
    return out


def test_a_headers_stamp_is_read_from_an_odometry_and_a_pose():
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    odom = Odometry()
    odom.header.stamp = rospy.Time(1566249005, 650000123)
    odom.header.seq = 77
    odom.pose.pose.position.x = 3.5
    assert header_stamp_ns(raw(odom)) == 1566249005650000123
    pose = PoseStamped()
    pose.header.stamp = rospy.Time(12, 5)
    assert header_stamp_ns(raw(pose)) == 12000000005


def test_a_message_without_a_header_first_has_no_stamp():
    from std_msgs.msg import UInt32
    from geometry_msgs.msg import Point
    assert header_stamp_ns(raw(UInt32(5))) is None
    assert header_stamp_ns(raw(Point(1.0, 2.0, 3.0))) is None


def test_the_status_message_round_trips_into_what_a_watch_reads():
    state = {'phase': 'slam', 'reports_decided': 5, 'reports_total': 6, 'tf_samples': 12016,
             'slam_processed': 1100, 'slam_scans': 1230, 'detail': 'waiting for the SLAM'}
    msg = run_status_message(state, 1566249100 * 10 ** 9 + 5)
    buff = io.BytesIO()
    msg.serialize(buff)
    back = type(msg)().deserialize(buff.getvalue())
    got = run_status_state(back)
    assert got == dict(state, stamp_ns=1566249100 * 10 ** 9 + 5, map_placed=-1)
    unknown = run_status_state(run_status_message({'phase': 'playing'}, 0))
    assert (unknown['slam_processed'], unknown['slam_scans'], unknown['map_placed']) == (-1, -1, -1)
    watch = RunWatch(stall_s=60.0, start_wall=0.0)
    watch.observe(got, 1.0)
    assert 'the SLAM processed 1100 of 1230 scans' in watch.describe(2.0)
    watch.observe(unknown, 3.0)
    assert 'SLAM' not in watch.describe(4.0)
