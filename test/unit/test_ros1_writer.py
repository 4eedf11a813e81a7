"""The package's ROS 1 bag writer (bags.ros1_writer, bags.ros1_messages: no rosbag, no
genpy) against ROS's own: the same messages written by rosbag's `Bag(path, 'w')` give the
same bytes (md5), with several chunks, records out of stamp order, equal stamps, a latched
connection header, bz2 and lz4; our serialization is genpy's bytes; the bags it writes pass
`rosbag check` and `rosbag info` and read back in rosbags; and the sample bags make bags
writes are what rosbag writes from their messages."""

import progress  # (test/progress.py: no deadline, a stall)
import hashlib
import os
import subprocess

import numpy as np
import pytest

from subt_scoring.bags import ros1_messages
from subt_scoring.bags.ros1_writer import Ros1BagWriter
from subt_scoring.sim import bagwriting

rosbag = pytest.importorskip('rosbag')
genpy = pytest.importorskip('genpy')

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TQ = (1.5, -2.25, 0.125, 0.0, 0.0, 0.38268343236508984, 0.9238795325112867)


def md5(path):
    with open(path, 'rb') as f:
        return hashlib.md5(f.read()).hexdigest()


def genpy_messages():
    """{name: (ours, genpy's)} for each message type the generators write."""
    from geometry_msgs.msg import PoseStamped, TransformStamped
    from nav_msgs.msg import Path
    from sensor_msgs.msg import PointCloud2, PointField
    from tf2_msgs.msg import TFMessage

    def ts(stamp_ns, parent, child, tq):
        m = TransformStamped()
        m.header.stamp = genpy.Time(stamp_ns // 10 ** 9, stamp_ns % 10 ** 9)
        m.header.frame_id, m.child_frame_id = parent, child
        t, r = m.transform.translation, m.transform.rotation
        t.x, t.y, t.z, r.x, r.y, r.z, r.w = tq
        return m
    stamp = 1566248111460123456
    path = Path()
    path.header.stamp, path.header.frame_id = genpy.Time(1566248111, 5), 'map'
    for k in range(3):
        p = PoseStamped()
        p.header.stamp, p.header.frame_id = genpy.Time(1566248100 + k, 7 * k), 'map'
        p.pose.position.x, p.pose.position.y, p.pose.position.z = k, -k, 0.5
        o = p.pose.orientation
        o.x, o.y, o.z, o.w = TQ[3:]
        path.poses.append(p)
    points = np.arange(24, dtype='<f4').reshape(6, 4)
    cloud = PointCloud2()
    cloud.header.stamp, cloud.header.frame_id = genpy.Time(3, 4), 'os_sensor'
    cloud.height, cloud.width = 1, 6
    cloud.fields = [PointField(n, 4 * i, PointField.FLOAT32, 1)
                    for i, n in enumerate(('x', 'y', 'z', 'intensity'))]
    cloud.is_bigendian, cloud.point_step, cloud.row_step, cloud.is_dense = False, 16, 96, True
    cloud.data = points.tobytes()
    f32 = ros1_messages.FLOAT32
    return {
        'TFMessage': (ros1_messages.tf_message([(stamp, 'chinook/odom', 'chinook/base', TQ),
                                                (stamp + 1, 'map', 'chinook/odom', TQ)]),
                      TFMessage([ts(stamp, 'chinook/odom', 'chinook/base', TQ),
                                 ts(stamp + 1, 'map', 'chinook/odom', TQ)])),
        'TransformStamped': (ros1_messages.transform_stamped(stamp, 'map', 'odom', TQ),
                             ts(stamp, 'map', 'odom', TQ)),
        'Path': (ros1_messages.path(1566248111000000005, 'map',
                                    [((1566248100 + k) * 10 ** 9 + 7 * k, (k, -k, 0.5) + TQ[3:])
                                     for k in range(3)]), path),
        'PointCloud2': (ros1_messages.point_cloud2(
            3000000004, 'os_sensor', 1, 6, [(n, 4 * i, f32, 1) for i, n in
                                            enumerate(('x', 'y', 'z', 'intensity'))],
            16, 96, points.tobytes()), cloud),
    }


def camera_messages():
    """{name: (ours, genpy's)} of the camera generator's messages (sim.camera)."""
    from sensor_msgs.msg import CameraInfo, CompressedImage, Image
    from subt_scoring.sim import camera as cam
    stamp = 1566248111460123456
    when = genpy.Time(stamp // 10 ** 9, stamp % 10 ** 9)
    fields = cam.camera_info_fields()
    info = CameraInfo()
    info.header.stamp, info.header.frame_id = when, cam.CAMERA_FRAME
    info.width, info.height, info.distortion_model = cam.WIDTH, cam.HEIGHT, 'plumb_bob'
    info.D, info.K, info.R, info.P = fields['D'], fields['K'], fields['R'], fields['P']
    img = np.arange(4 * 6 * 3, dtype=np.uint8).reshape(4, 6, 3)
    raw = Image()
    raw.header.stamp, raw.header.frame_id = when, cam.CAMERA_FRAME
    raw.height, raw.width, raw.encoding, raw.is_bigendian, raw.step = 4, 6, 'bgr8', 0, 18
    raw.data = img.tobytes()
    depth = np.full((4, 6), 2.5, np.float32)
    depth[0, 0] = np.nan
    d32 = Image()
    d32.header.stamp, d32.header.frame_id = when, cam.CAMERA_FRAME
    d32.height, d32.width, d32.encoding, d32.is_bigendian, d32.step = 4, 6, '32FC1', 0, 24
    d32.data = depth.astype('<f4').tobytes()
    jpeg = CompressedImage()
    jpeg.header.stamp, jpeg.header.frame_id = when, cam.CAMERA_FRAME
    jpeg.format = 'bgr8; jpeg compressed bgr8'
    import cv2
    jpeg.data = cv2.imencode('.jpg', img, [cv2.IMWRITE_JPEG_QUALITY, cam.JPEG_QUALITY])[1].tobytes()
    return {'CameraInfo': (cam.camera_info(stamp), info),
            'Image': (cam.colour_message(img, stamp, 'raw'), raw),
            'Image32FC1': (cam.depth_message(depth, stamp, '32FC1'), d32),
            'CompressedImage': (cam.colour_message(img, stamp, 'jpeg'), jpeg)}


@pytest.mark.parametrize('name', ['TFMessage', 'TransformStamped', 'Path', 'PointCloud2',
                                  'CameraInfo', 'Image', 'Image32FC1', 'CompressedImage'])
def test_our_serialization_is_genpys(name):
    import io
    ours, theirs = dict(genpy_messages(), **camera_messages())[name]
    buffer = io.BytesIO()
    theirs.serialize(buffer)
    assert ours.data == buffer.getvalue()
    assert (ours.msgtype, ours.md5sum, ours.definition) == \
        (theirs._type, theirs._md5sum, theirs._full_text)


def write_both(tmp_path, compression, chunk_threshold):
    """The same messages through our writer and rosbag's: (our path, rosbag's path)."""
    msgs = genpy_messages()
    # (topic, name, stamp ns): several chunks, a stamp out of order, equal stamps
    plan = [('/tf', 'TFMessage', 100), ('/slam', 'TransformStamped', 100),
            ('/tf', 'TFMessage', 50), ('/cloud', 'PointCloud2', 200),
            ('/tf', 'TFMessage', 200), ('/tf', 'TFMessage', 150)] * 40 + \
        [('/path', 'Path', 10 ** 10)]
    ours, theirs = str(tmp_path / 'ours.bag'), str(tmp_path / 'rosbag.bag')
    latched = bagwriting.tf_static_header()
    with Ros1BagWriter(ours, compression=compression, chunk_threshold=chunk_threshold) as bag:
        bag.write('/tf_static', msgs['TFMessage'][0], 7, connection_header=latched)
        for i, (topic, name, stamp) in enumerate(plan):
            bag.write(topic, msgs[name][0], stamp + i)
    with rosbag.Bag(theirs, 'w', compression=compression, chunk_threshold=chunk_threshold) as bag:
        bag.write('/tf_static', msgs['TFMessage'][1], genpy.Time(0, 7), connection_header=latched)
        for i, (topic, name, stamp) in enumerate(plan):
            bag.write(topic, msgs[name][1], genpy.Time(0, stamp + i))
    return ours, theirs, len(plan) + 1


@pytest.mark.parametrize('compression, chunk_threshold', [
    ('none', 768 * 1024), ('none', 2000), ('none', 0), ('bz2', 3000), ('lz4', 3000)])
def test_the_bytes_are_rosbags(tmp_path, compression, chunk_threshold):
    ours, theirs, _ = write_both(tmp_path, compression, chunk_threshold)
    assert md5(ours) == md5(theirs)


def test_lz4_chunks_of_several_blocks_are_roslz4s(tmp_path):
    """lz4 chunks past liblz4's 1 MiB block, of data that compresses and data that does
    not (stored raw), cut into records of every size: rosbag's bytes (roslz4's frames)."""
    rng = np.random.default_rng(3)
    sizes = [5, 70000, 1 << 20, 3 * (1 << 20) + 17, 400000, 1]
    payloads = [bytes(rng.integers(0, 256, n, dtype=np.uint8)) if k % 2 else
                (b'tunnel %d ' % k) * (n // 9 + 1) for k, n in enumerate(sizes)]
    f32 = ros1_messages.FLOAT32
    ours, theirs = str(tmp_path / 'ours.bag'), str(tmp_path / 'rosbag.bag')
    messages = [ros1_messages.point_cloud2(k, 'os', 1, len(p) // 4, [('x', 0, f32, 1)], 4,
                                           len(p) // 4 * 4, p[:len(p) // 4 * 4])
                for k, p in enumerate(payloads)]
    with Ros1BagWriter(ours, compression='lz4') as bag:
        for k, m in enumerate(messages):
            bag.write('/cloud', m, 10 + k)
    raw = type('T', (), {'_md5sum': messages[0].md5sum, '_full_text': messages[0].definition})
    with rosbag.Bag(theirs, 'w', compression='lz4') as bag:
        for k, m in enumerate(messages):
            bag.write('/cloud', (m.msgtype, m.data, m.md5sum, raw), genpy.Time(0, 10 + k),
                      raw=True)
    assert md5(ours) == md5(theirs)


def test_rosbag_and_rosbags_read_what_it_writes(tmp_path):
    ours, _, count = write_both(tmp_path, 'bz2', 3000)
    check = progress.run(['rosbag', 'check', ours], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    assert check.returncode == 0 and 'does not need any migrations' in check.stdout, \
        check.stdout
    info = progress.run(['rosbag', 'info', '--yaml', '--key=messages', ours],
                        stdout=subprocess.PIPE, text=True, check=True)
    assert int(info.stdout) == count
    from rosbags.rosbag1 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.EMPTY)
    with Reader(ours) as reader:
        assert reader.message_count == count
        for connection in reader.connections:  # each type from the bag's own definition
            store.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        by_topic = {}
        for connection, stamp, data in reader.messages():
            by_topic.setdefault(connection.topic, []).append(
                (stamp, store.deserialize_ros1(data, connection.msgtype)))
    assert [s for s, _ in by_topic['/tf_static']] == [7]
    path = by_topic['/path'][0][1]
    assert [p.header.stamp.nanosec for p in path.poses] == [0, 7, 14]
    assert path.poses[2].pose.position.x == 2.0
    cloud = by_topic['/cloud'][0][1]
    assert cloud.width == 6 and bytes(cloud.data) == np.arange(24, dtype='<f4').tobytes()
    tf = by_topic['/tf'][0][1].transforms[1]
    assert (tf.header.frame_id, tf.child_frame_id, tf.transform.translation.y) == \
        ('map', 'chinook/odom', -2.25)


@pytest.mark.parametrize('name', ['sample_sr', 'sr_B_loop', 'sr_lidar', 'sample_sr_camera',
                                  'sample_sr_camera_encodings'])
def test_the_sample_bags_are_what_rosbag_writes(tmp_path, name):
    """make bags' sample bags (our writer) against rosbag writing the same records, as
    read back in the order they are stored, with their connection headers, and the
    compression the bag has (the camera bag bz2, the encodings bag lz4: roslz4's)."""
    bag = os.path.join(REPO, 'artifacts', name + '.bag')
    if not os.path.exists(bag):
        pytest.skip('%s is made by make bags' % bag)
    again = str(tmp_path / 'again.bag')
    with rosbag.Bag(bag) as src:
        compression = src.get_compression_info().compression
    assert compression == {'sample_sr_camera': 'bz2',
                           'sample_sr_camera_encodings': 'lz4'}.get(name, 'none')
    with rosbag.Bag(bag) as src, rosbag.Bag(again, 'w', compression=compression) as dst:
        types = {}
        for topic, raw, t, header in src.read_messages(raw=True, return_connection_header=True):
            msgtype, data, md5sum, _, _ = raw
            if msgtype not in types:
                types[msgtype] = type('T', (), {'_md5sum': md5sum,
                                                '_full_text': header['message_definition']})
            dst.write(topic, (msgtype, data, md5sum, types[msgtype]), t, raw=True,
                      connection_header=header)
    assert md5(again) == md5(bag)
