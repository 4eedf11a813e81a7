"""slam_input: the bag's scans on the SLAM's input topic against the scans it processed."""

import pytest

from subt_scoring.errors import SubtScoringError
from subt_scoring.online.slam_input import bag_scans, dropped_text, slam_input_block

TOPIC = '/chinook/ouster/points'


@pytest.fixture
def scan_bag(tmp_path):
    """A ROS 1 bag with 5 clouds on TOPIC, 2 on another topic and one /tf message."""
    import rosbag
    import rospy
    from geometry_msgs.msg import TransformStamped
    from sensor_msgs.msg import PointCloud2
    from tf2_msgs.msg import TFMessage
    path = str(tmp_path / 'scans.bag')
    with rosbag.Bag(path, 'w') as bag:
        for i in range(5):
            bag.write(TOPIC, PointCloud2(), rospy.Time(10 + i))
        for i in range(2):
            bag.write('/other/points', PointCloud2(), rospy.Time(10 + i))
        ts = TransformStamped()
        ts.header.frame_id, ts.child_frame_id = 'chinook/odom', 'chinook/base'
        ts.header.stamp = rospy.Time(10)
        ts.transform.rotation.w = 1.0
        bag.write('/tf', TFMessage([ts]), rospy.Time(10))
    return path


def test_bag_scans_from_the_index(scan_bag):
    assert bag_scans([scan_bag], TOPIC) == 5
    assert bag_scans([scan_bag, scan_bag], TOPIC) == 10
    assert bag_scans([scan_bag], '/no/such/topic') == 0


def test_bag_scans_of_a_missing_bag(tmp_path):
    with pytest.raises(SubtScoringError):
        bag_scans([str(tmp_path / 'none.bag')], TOPIC)


def test_block_and_its_warning_line():
    ok = slam_input_block(TOPIC, 1201, 1201)
    assert ok == {'topic': TOPIC, 'scans': 1201, 'processed': 1201, 'dropped': 0}
    assert dropped_text(ok) is None
    lost = slam_input_block(TOPIC, 1201, 1190)
    assert lost['dropped'] == 11
    line = dropped_text(lost, '/kiss_icp_node')
    assert '\n' not in line and 'dropped 11 of the 1201 scans' in line and TOPIC in line
    unknown = slam_input_block(TOPIC, None, 1190)
    assert unknown['dropped'] is None and 'unknown' in dropped_text(unknown)
    assert 'more than' in dropped_text(slam_input_block(TOPIC, 3, 4))

