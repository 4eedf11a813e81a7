"""PointCloud2 decoding (bags.pointcloud2, ros_conversions.cloud_from_message) and the
bag readers' point_clouds(), ROS 1 and ROS 2, against points built by hand."""

import os
import subprocess
import sys

import numpy as np
import pytest

from subt_scoring.errors import FormatError
from subt_scoring.bags.pointcloud2 import xyz_points

FLOAT32, FLOAT64, UINT16 = 7, 8, 4


def packed(points, layout, point_step, big=False, pad_row=0, width=None):
    """Bytes of `points` in a hand-made layout: {'x': (offset, np type)...}."""
    n = len(points)
    width = width or n
    height = n // width
    order = '>' if big else '<'
    row = bytearray()
    rows = []
    for i, p in enumerate(points):
        rec = bytearray(point_step)
        for axis, (offset, code) in layout.items():
            value = p['xyz'.index(axis)] if axis in 'xyz' else 7
            rec[offset:offset + np.dtype(code).itemsize] = np.array(value, dtype=order + code).tobytes()
        row += rec
        if (i + 1) % width == 0:
            rows.append(bytes(row) + b'\xee' * pad_row)
            row = bytearray()
    return b''.join(rows), width, height, width * point_step + pad_row


def fields_of(layout):
    codes = {'f4': FLOAT32, 'f8': FLOAT64, 'u2': UINT16}
    return [(name, offset, codes[code], 1) for name, (offset, code) in layout.items()]


POINTS = np.array([[1.5, -2.25, 3.0], [100.125, 0.5, -7.75], [-0.001, 2e3, 1e-3],
                   [4.0, 5.0, 6.0]])


@pytest.mark.parametrize('layout,step', [
    ({'x': (0, 'f4'), 'y': (4, 'f4'), 'z': (8, 'f4'), 'intensity': (12, 'f4')}, 16),
    ({'intensity': (0, 'f4'), 'z': (4, 'f8'), 'ring': (12, 'u2'), 'x': (16, 'f8'),
      'y': (24, 'f8')}, 40),
])
@pytest.mark.parametrize('big', [False, True])
def test_layouts(layout, step, big):
    data, w, h, row = packed(POINTS, layout, step, big)
    pts, dropped = xyz_points(fields_of(layout), data, w, h, step, row, big)
    assert dropped == 0
    expected = POINTS.astype(np.float32).astype(float) if layout['x'][1] == 'f4' else POINTS
    np.testing.assert_array_equal(pts, expected)


def test_organised_rows_with_padding_and_nans():
    layout = {'x': (0, 'f4'), 'y': (4, 'f4'), 'z': (8, 'f4')}
    pts = POINTS.copy()
    pts[1, 2] = np.nan
    pts[3, 0] = np.inf
    data, w, h, row = packed(pts, layout, 12, pad_row=4, width=2)
    assert (w, h) == (2, 2)
    out, dropped = xyz_points(fields_of(layout), data, w, h, 12, row, False)
    assert dropped == 2
    np.testing.assert_array_equal(out, POINTS[[0, 2]].astype(np.float32).astype(float))


def test_bad_layouts_are_format_errors():
    layout = {'x': (0, 'f4'), 'y': (4, 'f4')}
    data, w, h, row = packed(POINTS, layout, 8)
    with pytest.raises(FormatError, match='no z field'):
        xyz_points(fields_of(layout), data, w, h, 8, row, False, 'b.bag:/map')
    layout = {'x': (0, 'f4'), 'y': (4, 'f4'), 'z': (8, 'f4')}
    data, w, h, row = packed(POINTS, layout, 12)
    with pytest.raises(FormatError, match='b.bag:/map: .*bytes of data'):
        xyz_points(fields_of(layout), data[:-1], w, h, 12, row, False, 'b.bag:/map')
    with pytest.raises(FormatError, match='does not fit'):
        xyz_points([('x', 0, 7, 1), ('y', 4, 7, 1), ('z', 10, 7, 1)], data, w, h, 12, row, False)
    with pytest.raises(FormatError, match='datatype 42'):
        xyz_points([('x', 0, 42, 1), ('y', 4, 7, 1), ('z', 8, 7, 1)], data, w, h, 12, row, False)
    assert xyz_points(fields_of(layout), b'', 0, 1, 12, 0, False)[0].shape == (0, 3)


def test_ros_message_round_trip():
    import rospy  # noqa: F401  (genpy time)
    from subt_scoring.ros.ros_conversions import cloud_from_message, cloud_message
    msg = cloud_message(POINTS, '/map', 1566248111460000000)
    buff = __import__('io').BytesIO()
    msg.serialize(buff)
    from sensor_msgs.msg import PointCloud2
    back = PointCloud2().deserialize(buff.getvalue())
    cloud = cloud_from_message(back)
    assert cloud.frame == 'map' and cloud.stamp_ns == 1566248111460000000
    np.testing.assert_array_equal(cloud.points, POINTS.astype(np.float32).astype(float))


def write_cloud_bag(path, topic='/cloud'):
    from subt_scoring.ros.ros_conversions import cloud_message
    from subt_scoring.sim import bagwriting
    with bagwriting.writing_bag(path) as bag:
        bag.write('/tf', bagwriting.tf_message(1000000000, 'map', 'base', (0, 0, 0, 0, 0, 0, 1)),
                  1000000000)
        for k in range(3):
            stamp = 1000000000 + k * 100000000
            bag.write(topic, cloud_message(POINTS + k, 'base', stamp), stamp)


def test_bag_readers_ros1_and_ros2(tmp_path):
    from subt_scoring.bags import open_bag
    ros1 = str(tmp_path / 'clouds.bag')
    write_cloud_bag(ros1)
    clouds = [m.cloud() for m in open_bag(ros1, need_tf=None).point_clouds('/cloud')]
    assert [c.stamp_ns for c in clouds] == [1000000000, 1100000000, 1200000000]
    for k, c in enumerate(clouds):
        assert c.frame == 'base'
        np.testing.assert_array_equal(c.points, (POINTS + k).astype(np.float32).astype(float))
    convert = os.path.join(os.path.dirname(sys.executable), 'rosbags-convert')
    if not os.path.exists(convert):
        pytest.skip('rosbags-convert is not installed (pip install rosbags, requirements.txt)')
    ros2 = str(tmp_path / 'clouds_ros2')
    subprocess.run([convert, '--src', ros1, '--dst', ros2], check=True, capture_output=True)
    clouds2 = [m.cloud() for m in open_bag(ros2, need_tf=None).point_clouds('/cloud')]
    assert [c.stamp_ns for c in clouds2] == [c.stamp_ns for c in clouds]
    for a, b in zip(clouds, clouds2):
        assert b.frame == 'base'
        np.testing.assert_array_equal(a.points, b.points)


def test_wrong_topic_type(tmp_path):
    from subt_scoring.bags import open_bag
    ros1 = str(tmp_path / 'clouds.bag')
    write_cloud_bag(ros1)
    with pytest.raises(FormatError, match='sensor_msgs/PointCloud2 on /tf'):
        list(open_bag(ros1).point_clouds('/tf'))
