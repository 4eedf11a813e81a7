"""The ROS 1 messages the sample generators write, serialized with no genpy.

Each function returns a `Ros1Message`: the type's name, md5sum and full definition
(bags.ros1_types, data) and the message's bytes in ROS 1 serialization (little-endian;
a string or array is its uint32 length, then its elements; a Header is seq, stamp secs,
nsecs, frame_id; seq is 0, as a message built in Python leaves it). The bytes are
genpy's for the same values (test_ros1_writer compares them).

A stamp is integer nanoseconds; a transform is tq = (tx, ty, tz, qx, qy, qz, qw) (m).
"""

import struct
from dataclasses import dataclass

from .ros1_types import TYPES


@dataclass(frozen=True)
class Ros1Message:
    msgtype: str
    md5sum: str
    definition: str
    data: bytes


def message(msgtype, data):
    """A message of one of bags.ros1_types' types from its serialized bytes."""
    md5sum, definition = TYPES[msgtype]
    return Ros1Message(msgtype, md5sum, definition, bytes(data))


def _string(s):
    b = s.encode()
    return struct.pack('<I', len(b)) + b


def _header(stamp_ns, frame_id):
    return struct.pack('<3I', 0, stamp_ns // 1000000000, stamp_ns % 1000000000) + _string(frame_id)


def _transform_stamped(stamp_ns, parent, child, tq):
    return (_header(stamp_ns, parent) + _string(child)
            + struct.pack('<7d', *(float(v) for v in tq)))


def transform_stamped(stamp_ns, parent, child, tq):
    """geometry_msgs/TransformStamped parent -> child at `stamp_ns`."""
    return message('geometry_msgs/TransformStamped',
                   _transform_stamped(stamp_ns, parent, child, tq))


def tf_message(transforms):
    """tf2_msgs/TFMessage of [(stamp_ns, parent, child, tq)]."""
    return message('tf2_msgs/TFMessage', struct.pack('<I', len(transforms)) + b''.join(
        _transform_stamped(*t) for t in transforms))


def path(stamp_ns, frame_id, poses):
    """nav_msgs/Path in `frame_id` at `stamp_ns` of [(stamp_ns, tq)], each pose's header
    in the same frame."""
    return message('nav_msgs/Path', _header(stamp_ns, frame_id) + struct.pack('<I', len(poses))
                   + b''.join(_header(s, frame_id) + struct.pack('<7d', *(float(v) for v in tq))
                              for s, tq in poses))


#: sensor_msgs/PointField datatypes
INT8, UINT8, INT16, UINT16, INT32, UINT32, FLOAT32, FLOAT64 = range(1, 9)


def point_cloud2(stamp_ns, frame_id, height, width, fields, point_step, row_step, data,
                 is_bigendian=False, is_dense=True):
    """sensor_msgs/PointCloud2; fields = [(name, offset, datatype, count)]."""
    return message('sensor_msgs/PointCloud2', b''.join([
        _header(stamp_ns, frame_id), struct.pack('<2I', height, width),
        struct.pack('<I', len(fields)),
        b''.join(_string(n) + struct.pack('<IBI', o, d, c) for n, o, d, c in fields),
        struct.pack('<B2I', bool(is_bigendian), point_step, row_step),
        struct.pack('<I', len(data)), bytes(data), struct.pack('<B', bool(is_dense))]))


def _bytes(b):
    return struct.pack('<I', len(b)) + bytes(b)


def camera_info(stamp_ns, frame_id, height, width, distortion_model, D, K, R, P,
                binning_x=0, binning_y=0, roi=(0, 0, 0, 0, False)):
    """sensor_msgs/CameraInfo; roi = (x_offset, y_offset, height, width, do_rectify)."""
    return message('sensor_msgs/CameraInfo', b''.join([
        _header(stamp_ns, frame_id), struct.pack('<2I', height, width), _string(distortion_model),
        struct.pack('<I%dd' % len(D), len(D), *(float(v) for v in D)),
        struct.pack('<9d', *(float(v) for v in K)), struct.pack('<9d', *(float(v) for v in R)),
        struct.pack('<12d', *(float(v) for v in P)), struct.pack('<2I', binning_x, binning_y),
        struct.pack('<4IB', *(int(v) for v in roi[:4]), bool(roi[4]))]))


def image(stamp_ns, frame_id, height, width, encoding, step, data, is_bigendian=False):
    """sensor_msgs/Image: `data` the pixels' bytes, `step` a row's length in bytes."""
    return message('sensor_msgs/Image', b''.join([
        _header(stamp_ns, frame_id), struct.pack('<2I', height, width), _string(encoding),
        struct.pack('<BI', bool(is_bigendian), step), _bytes(data)]))


def compressed_image(stamp_ns, frame_id, format, data):
    """sensor_msgs/CompressedImage: `format` as image_transport writes it."""
    return message('sensor_msgs/CompressedImage', _header(stamp_ns, frame_id) + _string(format)
                   + _bytes(data))
