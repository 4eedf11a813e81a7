"""The rendered camera data of the sample run (subt_scoring.sim.camera, make_camera_bag).

Rendered frames: depth at the tags against their true optical-frame z, poses against the
committed truth file; the camera bag: topics, counts, stamps on the 50 Hz odometry grid,
frame ids, CameraInfo, decodable images in which the coded tags are found. No ROS master.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from reference import (DEPTH_BOUNDS, plugin_compressed_depth, plugin_decode_compressed_depth,
                       point_bound)
from subt_scoring.coding import depth as dp
from subt_scoring.coding import detector, image_codecs
from subt_scoring.coding.session import CodingError
from subt_scoring.sim import camera
from subt_scoring.sim import run as sim

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(REPO, 'scripts', 'make_camera_bag')
TRUTH = os.path.join(REPO, 'artifacts', 'sample_sr.truth.json')
TOPICS = (camera.IMAGE_TOPIC, camera.IMAGE_INFO_TOPIC, camera.DEPTH_TOPIC, camera.DEPTH_INFO_TOPIC)


@pytest.fixture(scope='module')
def sample():
    return sim.SampleRun()


def built_or_made(name, tmp_path_factory, *args):
    """artifacts/<name> as `make bags` built it (make test and make unit build it first:
    it is this script's output), else made now by scripts/make_camera_bag."""
    built = os.path.join(REPO, 'artifacts', name)
    if os.path.exists(built):
        return built
    out = tmp_path_factory.mktemp('camera_bag')
    subprocess.run([sys.executable, SCRIPT, '--out-dir', str(out)] + list(args), check=True,
                   capture_output=True, cwd=str(out))
    return os.path.join(str(out), name)


@pytest.fixture(scope='module')
def bag_path(tmp_path_factory):
    return built_or_made('sample_sr_camera.bag', tmp_path_factory)


def test_true_poses_match_the_truth_file(sample):
    with open(TRUTH) as f:
        truth = json.load(f)
    assert np.allclose(truth['camera']['T_base_camera'], sim.camera_transform())
    for r in truth['reports']['sample_sr.bag.artifacts']:
        k = r['sample_index']
        assert np.allclose(sample.poses[k], r['T_darpa_base'], atol=1e-9)
        T = camera.camera_pose(sample.poses[k])
        uvz = camera.project(T, r['true_position_darpa'])[0]
        assert np.allclose(uvz[:2], (r['u'], r['v']), atol=0.51)
        assert np.isclose(uvz[2], r['point_image'][2], atol=1e-5)


def test_frame_shape_and_determinism(sample):
    T = camera.camera_pose(sample.poses[sample.fiducials[0]['k']])
    img, depth = camera.render_frame(T)
    assert img.shape == (camera.HEIGHT, camera.WIDTH, 3) and img.dtype == np.uint8
    assert depth.shape == (camera.HEIGHT, camera.WIDTH) and depth.dtype == np.float32
    img2, depth2 = camera.render_frame(T)
    assert np.array_equal(img, img2)
    assert np.array_equal(depth, depth2, equal_nan=True)
    finite = depth[np.isfinite(depth)]
    assert finite.min() > 0 and finite.max() <= camera.MAX_DEPTH
    assert np.isnan(depth).any()              # the far end of the tunnel is out of range


def test_depth_at_tag_centres_is_true_z(sample):
    checked = []
    for e in sample.fiducials:
        T = camera.camera_pose(sample.poses[e['k']])
        _, depth = camera.render_frame(T)
        for tag in camera.default_scene().tags:
            u, v, z = camera.project(T, tag.centre)[0]
            if not (0 < z < camera.MAX_DEPTH and 0 <= u < camera.WIDTH and 0 <= v < camera.HEIGHT):
                continue
            checked.append(tag.tag_id)
            p = dp.point_from_depth(depth, u, v, camera.K)
            truth = sim.apply(sim.invert(T), tag.centre)
            assert abs(p[2] - truth[2]) < 0.01, (tag.tag_id, p, truth)
            assert np.linalg.norm(p - truth) < 0.01
    assert sorted(set(checked)) == [4, 5, 6, 7]


def test_depth_at_artifacts(sample):
    for i in camera.ARTIFACT_WINDOWS:
        e = sample.reports[i]
        T = camera.camera_pose(sample.poses[e['k']])
        _, depth = camera.render_frame(T)
        u, v, z = camera.project(T, e['true_position'])[0]
        p = dp.point_from_depth(depth, u, v, camera.K)
        # the box's front face: nearer than the centre by at most half its diagonal
        assert 0.0 < z - p[2] < 0.5, (e['label'], p, z)


def test_tag_orientation_and_size():
    tag = camera.default_scene().tag(5)
    assert np.allclose(tag.normal, (-1, 0, 0)) and np.allclose(tag.up, (0, 0, 1))
    c = tag.corners()
    assert np.isclose(np.linalg.norm(c[0] - c[1]), camera.TAG_SIZE)
    assert np.allclose(c.mean(axis=0), sim.FIDUCIALS_SR[5])
    tex = camera.marker_texture(5)
    q = camera.QUIET_CELLS
    assert tex.shape == (10, 10) and np.all(tex[:q] == 1) and np.all(tex[q, q:-q] == 0)


def test_windows_cover_the_coded_sightings(sample):
    wins = camera.windows(sample)
    assert len(wins) == 2 + len(camera.ARTIFACT_WINDOWS)
    coded = {e['k'] for e in sample.fiducials} | \
        {sample.reports[i]['k'] for i in camera.ARTIFACT_WINDOWS}
    assert coded <= {k for w in wins for k in w['frames']}
    assert coded <= {k for w in wins for k in w['depth']}
    for w in wins:
        assert set(w['depth']) <= set(w['frames'])
        assert w['frames'] == sorted(set(w['frames']))


def test_camera_bag(bag_path, sample):
    import cv2
    import rosbag
    wins = camera.windows(sample)
    n_img = sum(len(w['frames']) for w in wins)
    n_depth = sum(len(w['depth']) for w in wins)
    depth_ks = {k for w in wins for k in w['depth']}
    coded = {sim.T0_NS + e['k'] * sim.DT_NS: e['fiducial_id'] for e in sample.fiducials}
    counts = dict.fromkeys(TOPICS, 0)
    stamps = {t: [] for t in TOPICS}
    found = {}
    with rosbag.Bag(bag_path) as bag:
        info = bag.get_type_and_topic_info().topics
        assert set(info) == set(TOPICS)
        assert info[camera.IMAGE_TOPIC].msg_type == 'sensor_msgs/CompressedImage'
        assert info[camera.DEPTH_TOPIC].msg_type == 'sensor_msgs/Image'
        assert info[camera.IMAGE_INFO_TOPIC].msg_type == 'sensor_msgs/CameraInfo'
        for topic, msg, t in bag.read_messages():
            counts[topic] += 1
            ns = msg.header.stamp.to_nsec()
            assert ns == t.to_nsec()
            assert (ns - sim.T0_NS) % sim.DT_NS == 0 and sim.T0_NS <= ns <= sample.last_ns
            assert msg.header.frame_id == sim.CAMERA_FRAME
            stamps[topic].append(ns)
            if topic.endswith('camera_info'):
                assert (msg.width, msg.height) == (1024, 544)
                assert np.allclose(msg.K, [600, 0, 512, 0, 600, 272, 0, 0, 1])
                assert np.allclose(msg.P, [600, 0, 512, 0, 0, 600, 272, 0, 0, 0, 1, 0])
            elif topic == camera.DEPTH_TOPIC:
                assert (msg.encoding, msg.width, msg.height, msg.step) == ('32FC1', 1024, 544, 4096)
                assert (ns - sim.T0_NS) // sim.DT_NS in depth_ks
                if ns in coded:
                    z = np.frombuffer(msg.data, dtype='<f4').reshape(544, 1024)
                    k = (ns - sim.T0_NS) // sim.DT_NS
                    T = camera.camera_pose(sample.poses[k])
                    tag = camera.default_scene().tag(coded[ns])
                    u, v, _ = camera.project(T, tag.centre)[0]
                    p = dp.point_from_depth(z, u, v, camera.K)
                    assert abs(p[2] - sim.apply(sim.invert(T), tag.centre)[2]) < 0.01
            elif topic == camera.IMAGE_TOPIC:
                assert msg.format == 'bgr8; jpeg compressed bgr8'
                if ns in coded:
                    img = cv2.imdecode(np.frombuffer(msg.data, np.uint8), cv2.IMREAD_COLOR)
                    assert img.shape == (544, 1024, 3)
                    found[coded[ns]] = [d.tag_id for d in detector.detect_tags(img)]
    assert counts == {camera.IMAGE_TOPIC: n_img, camera.IMAGE_INFO_TOPIC: n_img,
                      camera.DEPTH_TOPIC: n_depth, camera.DEPTH_INFO_TOPIC: n_depth}
    assert stamps[camera.IMAGE_TOPIC] == sorted(stamps[camera.IMAGE_TOPIC])
    assert stamps[camera.IMAGE_TOPIC] == stamps[camera.IMAGE_INFO_TOPIC]
    assert stamps[camera.DEPTH_TOPIC] == stamps[camera.DEPTH_INFO_TOPIC]
    assert sorted(found) == [4, 5, 6, 7]
    for tag_id, ids in found.items():         # the coded tag is found in its JPEG frame
        assert tag_id in ids
    assert os.path.getsize(bag_path) < 15e6


def test_other_runs_are_refused(tmp_path):
    with pytest.raises(ValueError):
        camera.write_camera_bag(str(tmp_path), 'sr_B_loop')


# -- the encodings bag: one window in every encoding ------------------------------------

@pytest.fixture(scope='module')
def encodings(tmp_path_factory, sample):
    import rosbag
    path = built_or_made('sample_sr_camera_encodings.bag', tmp_path_factory, '--encodings')
    win = camera.encodings_window(sample)
    stamps = [sim.T0_NS + k * sim.DT_NS for k in win['depth']]
    by_topic = {}
    with rosbag.Bag(path) as bag:
        types = {t: i.msg_type for t, i in bag.get_type_and_topic_info().topics.items()}
        for topic, msg, t in bag.read_messages():
            assert msg.header.stamp.to_nsec() == t.to_nsec()
            by_topic.setdefault(topic, {})[t.to_nsec()] = msg
    return path, win, stamps, types, by_topic


def test_encodings_bag_topics_and_stamps(encodings, sample):
    path, win, stamps, types, by_topic = encodings
    infos = {info for _, info in camera.ENCODING_STREAMS.values()}
    assert set(types) == set(camera.ENCODING_STREAMS) | infos | set(camera.UNDECODABLE_STREAMS)
    for topic, (encoding, _) in camera.ENCODING_STREAMS.items():
        raw = encoding in ('raw', '32FC1', '16UC1')
        assert types[topic] == ('sensor_msgs/Image' if raw else 'sensor_msgs/CompressedImage')
    report_ns = sim.T0_NS + sample.reports[camera.ARTIFACT_WINDOWS[0]]['k'] * sim.DT_NS
    assert win['name'].startswith('cell_phone') and report_ns in stamps
    assert stamps == [sim.T0_NS + k * sim.DT_NS for k in win['depth']] and len(stamps) == 5
    for topic in types:
        assert sorted(by_topic[topic]) == stamps, topic
    assert os.path.getsize(path) < 8e6


def test_every_encoding_decodes_independently_to_the_raw_frame(encodings, sample):
    """cv_bridge (colour, raw depth) and the plugin's own formula (compressedDepth, from
    test/reference.py) against the raw bgr8 / 32FC1 frame of the same stamp."""
    from cv_bridge import CvBridge
    bridge = CvBridge()
    _, _, stamps, _, by_topic = encodings
    e = '/encodings/'
    for ns in stamps:
        img = bridge.imgmsg_to_cv2(by_topic[e + 'colour/image'][ns], 'bgr8')
        assert img.shape == (camera.HEIGHT, camera.WIDTH, 3)
        png = by_topic[e + 'colour_png/image/compressed'][ns]
        assert png.format == 'bgr8; png compressed bgr8'
        assert np.array_equal(bridge.compressed_imgmsg_to_cv2(png, 'bgr8'), img)
        jpeg = by_topic[e + 'colour/image/compressed'][ns]
        assert jpeg.format == 'bgr8; jpeg compressed bgr8'
        assert np.abs(bridge.compressed_imgmsg_to_cv2(jpeg, 'bgr8').astype(int) - img).mean() < 2
        # the node's decoders read the same as cv_bridge
        assert np.array_equal(image_codecs.decode_compressed_colour(png.format, png.data), img)
        z = bridge.imgmsg_to_cv2(by_topic[e + 'depth_m/image'][ns])
        assert z.dtype == np.float32 and np.array_equal(z, camera.quantise_depth(z), equal_nan=True)
        mm = bridge.imgmsg_to_cv2(by_topic[e + 'depth_mm/image'][ns])
        valid = np.isfinite(z)
        assert mm.dtype == np.uint16 and np.array_equal(mm > 0, valid)
        assert np.abs(mm[valid] / 1000.0 - z[valid]).max() <= DEPTH_BOUNDS['16UC1'](0) + 1e-9
        cd32 = by_topic[e + 'depth_m/image/compressedDepth'][ns]
        assert cd32.format == '32FC1; compressedDepth png'
        assert bytes(cd32.data) == plugin_compressed_depth(z, '32FC1')   # byte for byte
        z32 = plugin_decode_compressed_depth(cd32.data, '32FC1')
        near = valid & (z < 10.0)
        assert np.array_equal(np.isfinite(z32), near)
        err = z32[near] - z[near]
        assert err.min() >= -1e-6 and np.all(err <= DEPTH_BOUNDS['compressedDepth 32FC1'](
            z[near].astype(np.float64)) + 1e-6)
        cd16 = by_topic[e + 'depth_mm/image/compressedDepth'][ns]
        assert cd16.format == '16UC1; compressedDepth png'
        assert bytes(cd16.data) == plugin_compressed_depth(mm, '16UC1')
        assert np.array_equal(plugin_decode_compressed_depth(cd16.data, '16UC1'),
                              np.where(mm > 10000, 0, mm))
        m32, m16 = (image_codecs.decode_compressed_depth(m.format, m.data) for m in (cd32, cd16))
        assert np.allclose(m32[0], z32, rtol=1e-6, equal_nan=True) and m32[1] == 1.0
        assert np.array_equal(m16[0], np.where(mm > 10000, 0, mm)) and m16[1] == 0.001
    # at the cell phone's pixel the stated bound is millimetres: the point moves < 5 mm
    report = sample.reports[camera.ARTIFACT_WINDOWS[0]]
    ns = sim.T0_NS + report['k'] * sim.DT_NS
    u, v, _ = camera.project(camera.camera_pose(sample.poses[report['k']]),
                             report['true_position'])[0]
    z = bridge.imgmsg_to_cv2(by_topic[e + 'depth_m/image'][ns])
    zc = dp.nearest_valid_depth(z, u, v)[2]
    assert 3.0 < zc < 10.0
    assert point_bound(DEPTH_BOUNDS['compressedDepth 32FC1'](zc), u, v, camera.FX, camera.FY,
                       camera.CX, camera.CY) < 0.005


@pytest.mark.parametrize('topic,reason', [
    ('/encodings/bad_format/image/compressed', 'unknown compressed image format'),
    ('/encodings/bad_png/image/compressedDepth', 'PNG does not decode'),
])
def test_undecodable_streams_are_refused_for_their_reason(encodings, topic, reason):
    msg = next(iter(encodings[4][topic].values()))
    decode = (image_codecs.decode_compressed_depth if topic.endswith('compressedDepth')
              else image_codecs.decode_compressed_colour)
    with pytest.raises(CodingError, match=reason):
        decode(msg.format, msg.data)


def test_the_wrong_size_depth_decodes_but_is_half_its_camera_info(encodings):
    msg = next(iter(encodings[4]['/encodings/bad_size/image'].values()))
    depth, _ = image_codecs.decode_raw_depth(msg.encoding, msg.height, msg.width, msg.step,
                                             msg.is_bigendian, msg.data)
    assert depth.shape == (camera.HEIGHT // 2, camera.WIDTH // 2)
