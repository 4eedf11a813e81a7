"""coding_node's run (coding.run.CodingRun) driven without a roscore: the camera bag's
frames as plain data, TF from the generator's camera mount, a fake clock.

The cases of coding_browser.test that need no browser and no player: a click on the
generator's cell-phone pixel codes the true point (within the rostest's tolerance), the
fiducials the camera windows show are coded first and lie on their pixels' rays,
/clicked_point is carried into the report frame, an undecodable stream is said once;
and the TF waits: a sighting waits while its chain advances and gives up after
core.patience's rule once it stops, a click gives up after ~tf_timeout when nothing
advances (the bag paused), waits while TF comes towards its stamp, and gives up at once
when the chain is past its stamp.
"""

import json
import os

import numpy as np
import pytest

from subt_scoring.coding.run import Camera, Clock, CodingRun, Picture, coding_params
from subt_scoring.coding.session import CodingError
from subt_scoring.errors import ConfigError
from subt_scoring.formats import read_coded_artifacts

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ART = os.path.join(REPO, 'artifacts')
CAMERA_BAG = os.path.join(ART, 'sample_sr_camera.bag')
ENCODINGS_BAG = os.path.join(ART, 'sample_sr_camera_encodings.bag')
TRUTH = os.path.join(ART, 'sample_sr.truth.json')
CLASSES = os.path.join(REPO, 'config', 'object_classes.txt')
IMAGE = '/chinook/multisense/left/image_rect_color/compressed'
IMAGE_INFO = '/chinook/multisense/left/image_rect_color/camera_info'
DEPTH = '/chinook/multisense/depth/image'
DEPTH_INFO = '/chinook/multisense/depth/camera_info'
BASE = 'chinook/base'
S = 1000000000

needs_bags = pytest.mark.skipif(not os.path.exists(CAMERA_BAG),
                                reason='the camera bag is made by make bags')


class FakeClock(Clock):
    """Wall time moved by the run's own sleeps; `on_sleep(wall)` lets a test make TF come
    while a lookup waits."""

    def __init__(self):
        self.wall_s, self.ros = 1000.0, 0
        self.on_sleep = None
        super().__init__(lambda: self.ros, wall=lambda: self.wall_s, sleep=self._sleep)

    def _sleep(self, s):
        self.wall_s += s
        if self.on_sleep:
            self.on_sleep(self.wall_s)


class StaticMount:
    """TF of a camera rigidly mounted on the base (the generator's T_base_camera), present
    once `since_ns` (the chain's samples reach `latest_ns`: None, no chain yet)."""

    def __init__(self, T_base_camera, camera_frame, latest_ns=10 ** 19):
        self.T = {(BASE, camera_frame): np.asarray(T_base_camera, dtype=float),
                  (camera_frame, BASE): np.linalg.inv(T_base_camera)}
        self.latest_ns = latest_ns

    def __call__(self, target, source, stamp_ns):
        if target == source:
            return np.eye(4), ''
        if (target, source) not in self.T:
            return None, '"%s" passed to lookupTransform argument source_frame does not ' \
                'exist' % source
        if self.latest_ns is None or stamp_ns > self.latest_ns:
            return None, 'extrapolation into the future'
        return self.T[(target, source)], ''

    def latest(self, target, source):
        return self.latest_ns if (target, source) in self.T else None


def params(tmp_path, **over):
    given = dict(object_classes=CLASSES, output=str(tmp_path / 'coded.artifacts'), **over)
    return coding_params(lambda name, default: given.get(name, default))


@pytest.fixture(scope='module')
def truth():
    with open(TRUTH) as f:
        return json.load(f)


def picture(m):
    return Picture(m.header.stamp.to_nsec(), m.header.frame_id, bytes(m.data),
                   format=getattr(m, 'format', ''), encoding=getattr(m, 'encoding', ''),
                   height=getattr(m, 'height', 0), width=getattr(m, 'width', 0),
                   step=getattr(m, 'step', 0), is_bigendian=bool(getattr(m, 'is_bigendian', 0)))


def bag_pairs(start_ns=0, end_ns=10 ** 19, bag_path=CAMERA_BAG,
              topics=(IMAGE, IMAGE_INFO, DEPTH, DEPTH_INFO)):
    """[(role, Picture, Camera)] of a camera bag between two stamps, in bag order, each
    image with the camera_info of its stamp (the node's synchronizer's match); `topics`:
    colour image, its info, depth image, its info."""
    import rosbag
    image, image_info, depth, depth_info = topics
    infos, images = {}, []
    with rosbag.Bag(bag_path) as bag:
        for topic, m, _ in bag.read_messages(topics=list(set(topics))):
            stamp = m.header.stamp.to_nsec()
            if not start_ns <= stamp <= end_ns:
                continue
            if topic in (image_info, depth_info):
                infos[(topic, stamp)] = Camera(tuple(m.K), m.width, m.height)
            else:
                images.append((topic, m))
    out = []
    for topic, m in images:
        info = image_info if topic == image else depth_info
        out.append(('colour' if topic == image else 'depth', picture(m),
                    infos[(info, m.header.stamp.to_nsec())]))
    return out


def feed(run, pairs):
    for role, pic, cam in pairs:
        run.received(role, pic, cam)
        while run.decode_next(0.0):
            pass


def logs():
    said = []
    return said, lambda level, text: said.append((level, text))


@needs_bags
def test_a_click_codes_the_true_point_and_the_fiducials_come_first(tmp_path, truth):
    """coding_browser.test's main page: the generator's cell-phone report clicked at its
    pixel in the frame at its stamp; the tags the camera windows show coded first."""
    said, log = logs()
    cam = truth['camera']
    clock = FakeClock()
    run = CodingRun(params(tmp_path), StaticMount(cam['T_base_camera'],
                                                   truth['frames']['camera']),
                    clock, lambda paused: None, log)
    lines = truth['reports']['sample_sr.bag.artifacts']
    report = [e for e in lines if e['label'] == 'cell_phone'][0]
    feed(run, bag_pairs())               # every frame: the fiducials' best sightings
    run.place_fiducials()
    # the page holds the newest ~frames_held: the click is on a page that played to the
    # report's window (the rostest pauses there)
    clicking = CodingRun(params(tmp_path / 'click'), run.tf, clock, lambda paused: None, log)
    feed(clicking, bag_pairs(report['stamp_ns'] - S, report['stamp_ns'] + S))
    clicking.session.select('cell_phone')
    (frame,) = [f for f in clicking.frames.held() if f.stamp_ns == report['stamp_ns']]
    coded = clicking.click(frame, report['u'], report['v'])
    assert coded.label == 'cell_phone' and coded.stamp_ns == report['stamp_ns']
    assert coded.report_frame == BASE
    assert np.linalg.norm(np.subtract(coded.point_report, report['point_report'])) < 0.2
    run.finish(0.0)
    reports = read_coded_artifacts(run.p.output) if os.path.exists(run.p.output) else []
    fid = [r for r in reports if r.is_fiducial]
    assert sorted(int(r.label.split('_')[1]) for r in fid) == [4, 5, 6, 7]
    for r in fid:   # stereo or tag pose, the point projects onto its (u, v)
        x, y, z = r.point_image
        assert z > 0.5, r.label
        u, v = cam['cx'] + cam['fx'] * x / z, cam['cy'] + cam['fy'] * y / z
        assert np.hypot(u - r.u, v - r.v) < 2.0, r.label
    assert not [t for level, t in said if level == 'err'], said


@needs_bags
def test_clicked_points_are_carried_into_the_report_frame(tmp_path, truth):
    """rviz's Publish Point in the camera frame: the point in chinook/base by the mount,
    projected to u v by the generator's intrinsics; one in an unknown frame: nothing."""
    said, log = logs()
    cam = truth['camera']
    camera_frame = truth['frames']['camera']
    T = np.array(cam['T_base_camera'])
    clock = FakeClock()
    run = CodingRun(params(tmp_path), StaticMount(T, camera_frame), clock,
                    lambda paused: None, log)
    feed(run, bag_pairs(0, 10 ** 19)[:6])
    run.session.select('cell_phone')
    stamp = run.frames.get().stamp_ns
    p_cam = (0.3, -0.2, 4.0)
    run.clicked_point(stamp, camera_frame, p_cam)
    run.clicked_point(stamp, 'nowhere', p_cam)
    (r,) = run.session.artifacts
    p_base = T[:3, :3].dot(p_cam) + T[:3, 3]
    assert (r.label, r.stamp_ns, r.report_frame, r.image_frame) == (
        'cell_phone', stamp, BASE, camera_frame)
    assert np.linalg.norm(np.subtract(r.point_report, p_base)) < 1e-9
    assert np.linalg.norm(np.subtract(r.point_image, p_cam)) < 1e-9
    u = cam['cx'] + cam['fx'] * p_cam[0] / p_cam[2]
    v = cam['cy'] + cam['fy'] * p_cam[1] / p_cam[2]
    assert np.hypot(r.u - u, r.v - v) < 1e-2
    assert any(level == 'warn' and '/clicked_point not coded' in t for level, t in said)


E = '/encodings'
#: coding_browser.test's pages on the encodings bag: colour, its info, depth, its info,
#: and the depth encoding (test/reference.py's DEPTH_BOUNDS)
PAGES = {
    'raw': ((E + '/colour/image', E + '/colour/camera_info', E + '/depth_m/image',
             E + '/depth_m/camera_info'), '32FC1'),
    'jpeg_cd32': ((E + '/colour/image/compressed', E + '/colour/camera_info',
                   E + '/depth_m/image/compressedDepth', E + '/depth_m/camera_info'),
                  'compressedDepth 32FC1'),
    'png_cd16': ((E + '/colour_png/image/compressed', E + '/colour_png/camera_info',
                  E + '/depth_mm/image/compressedDepth', E + '/depth_mm/camera_info'),
                 'compressedDepth 16UC1'),
    'png_mm16': ((E + '/colour_png/image/compressed', E + '/colour_png/camera_info',
                  E + '/depth_mm/image', E + '/depth_mm/camera_info'), '16UC1'),
}
#: the pages on streams to refuse: their topics, and (topic, what the reason names)
REFUSING = {
    'bad_format': ((E + '/bad_format/image/compressed', E + '/colour/camera_info',
                    E + '/bad_png/image/compressedDepth', E + '/depth_m/camera_info'),
                   [(E + '/bad_format/image/compressed', 'unknown compressed image format'),
                    (E + '/bad_png/image/compressedDepth', 'PNG does not decode')]),
    'bad_size': ((E + '/colour_png/image/compressed', E + '/colour_png/camera_info',
                  E + '/bad_size/image', E + '/depth_m/camera_info'),
                 [(E + '/bad_size/image', 'but its camera_info says 1024x544')]),
}
FORMAT_ROUNDING = 2e-6   # m: the file's %.6f on both lines compared


def page_run(tmp_path, name, topics, truth, log):
    cam = truth['camera']
    run = CodingRun(params(tmp_path / name, image_topic=topics[0], camera_info_topic=topics[1],
                           depth_topic=topics[2], depth_info_topic=topics[3]),
                    StaticMount(cam['T_base_camera'], truth['frames']['camera']), FakeClock(),
                    lambda paused: None, log)
    feed(run, bag_pairs(bag_path=ENCODINGS_BAG, topics=topics))
    run.session.select('cell_phone')
    return run


@pytest.mark.skipif(not os.path.exists(ENCODINGS_BAG), reason='made by make bags')
def test_every_encoding_codes_the_raw_point_within_its_quantisation(tmp_path, truth):
    """coding_browser.test's encoding pages: the click on the cell phone's pixel codes on
    each encoding the raw-image page's point within its depth quantisation carried along
    the pixel's ray, the raw page the true point; nothing is said about a good stream."""
    from reference import DEPTH_BOUNDS, point_bound
    cam = truth['camera']
    report = [e for e in truth['reports']['sample_sr.bag.artifacts']
              if e['label'] == 'cell_phone'][0]
    coded = {}
    for name, (topics, _) in PAGES.items():
        said, log = logs()
        run = page_run(tmp_path, name, topics, truth, log)
        (frame,) = [f for f in run.frames.held() if f.stamp_ns == report['stamp_ns']]
        run.click(frame, report['u'], report['v'])
        (coded[name],) = read_coded_artifacts(run.p.output)
        assert not [t for level, t in said if 'cannot use the' in t], (name, said)
    ref = coded['raw']
    assert np.linalg.norm(np.subtract(ref.point_report, report['point_report'])) < 0.2
    for name, (_, depth) in PAGES.items():
        a = coded[name]
        assert (a.label, a.stamp_ns, a.u, a.v, a.image_frame, a.report_frame) == (
            ref.label, ref.stamp_ns, ref.u, ref.v, ref.image_frame, ref.report_frame), name
        bound = point_bound(DEPTH_BOUNDS[depth](ref.point_image[2]), a.u, a.v, cam['fx'],
                            cam['fy'], cam['cx'], cam['cy']) + FORMAT_ROUNDING
        for got, want in ((a.point_report, ref.point_report), (a.point_image, ref.point_image)):
            assert np.linalg.norm(np.subtract(got, want)) <= bound, (name, got, want, bound)


@pytest.mark.skipif(not os.path.exists(ENCODINGS_BAG), reason='made by make bags')
def test_undecodable_streams_are_said_once_and_shown_and_nothing_is_written(tmp_path, truth):
    """coding_browser.test's refusing pages: one error line per stream (not one per
    frame) naming it and the reason, the page's state showing both, a click refused
    (depth of the wrong size: 'has no depth image', naming the stream), no file."""
    report = [e for e in truth['reports']['sample_sr.bag.artifacts']
              if e['label'] == 'cell_phone'][0]
    for name, (topics, streams) in REFUSING.items():
        said, log = logs()
        run = page_run(tmp_path, name, topics, truth, log)
        errors = [t for level, t in said if level == 'err']
        for topic, reason in streams:
            lines = [t for t in errors if topic in t]
            assert len(lines) == 1 and reason in lines[0], (name, topic, said)
        assert len(errors) == len(streams), (name, errors)
        shown = [s for s in run.status()['streams'] if s.get('error')]
        for topic, reason in streams:
            assert any(topic in json.dumps(s) and reason in json.dumps(s) for s in shown), shown
        frame = run.frames.get()
        if name == 'bad_size':
            with pytest.raises(CodingError) as e:
                run.click(frame, report['u'], report['v'])
            assert 'has no depth image' in str(e.value) and E + '/bad_size/image' in str(e.value)
        else:
            assert frame is None        # no colour frame decodes: nothing to click on
        assert not os.path.exists(run.p.output), name   # (while the run goes on)


def test_an_undecodable_stream_is_said_once_and_a_click_on_it_is_refused(tmp_path):
    said, log = logs()
    run = CodingRun(params(tmp_path), StaticMount(np.eye(4), 'cam'), FakeClock(),
                    lambda paused: None, log)
    import cv2
    ok, jpeg = cv2.imencode('.jpg', np.zeros((48, 64, 3), np.uint8))
    for k in range(5):
        run.received('colour', Picture(k * S, 'cam', jpeg.tobytes(), format='jpeg'),
                     Camera((50, 0, 32, 0, 50, 24, 0, 0, 1), 64, 48))
        run.received('depth', Picture(k * S, 'cam', b'\x00' * 10, format='32FC1; weird'),
                     Camera((50, 0, 32, 0, 50, 24, 0, 0, 1), 64, 48))
    while run.decode_next(0.0):
        pass
    errors = [t for level, t in said if level == 'err']
    assert len(errors) == 1 and DEPTH in errors[0], said
    run.session.select('cell_phone')
    with pytest.raises(CodingError, match='has no depth image.*cannot be used'):
        run.click(run.frames.get(), 10, 10)
    assert len(run.frames.held()) == 5 and not os.path.exists(run.p.output)


class Chain(StaticMount):
    """The mount, whose chain's samples reach `latest_ns` (moved by the test)."""


def sighting(run, stamp_ns, tag_id=4, margin=80.0):
    """A tag sighting waiting for its TF, as add_frame queues it."""
    from types import SimpleNamespace
    from subt_scoring.coding.server import Frame
    K = np.array([[600.0, 0, 512], [0, 600.0, 272], [0, 0, 1]])
    corners = np.array([[490.0, 250], [534, 250], [534, 294], [490, 294]])
    d = SimpleNamespace(tag_id=tag_id, margin=margin, center=corners.mean(axis=0),
                        corners=corners)
    frame = Frame(stamp_ns, 'cam', np.zeros((544, 1024, 3), np.uint8), [(tag_id, corners)],
                  payload=SimpleNamespace(K=K, detections=[d], depth_K=None, depth_scale=None,
                                          depth_frame=None))
    run.pending_fiducials.append([run.clock.wall(), None, frame, d])


def test_a_sighting_waits_while_its_chain_advances_and_gives_up_once_it_stops(tmp_path):
    """fiducial_tf_wait 3 s: the chain advances every 2 s for 60 s (a bag played slowly
    on a loaded machine): the sighting waits; then it stops: given up 5 x 2 s = 10 s
    after its last advance (the longest quiet gap seen, past the floor), not before."""
    said, log = logs()
    clock = FakeClock()
    tf = Chain(np.eye(4), 'cam', latest_ns=1 * S)
    run = CodingRun(params(tmp_path), tf, clock, lambda paused: None, log)
    sighting(run, 100 * S)
    for k in range(30):
        tf.latest_ns += S // 10
        for _ in range(20):            # placed every 0.1 s
            run.place_fiducials()
            assert run.pending_fiducials, (k, said)
            clock.wall_s += 0.1
    last_advance = clock.wall_s - 2.0
    while run.pending_fiducials:
        run.place_fiducials()
        clock.wall_s += 0.1
        assert clock.wall_s - last_advance < 10.0 + 0.25, 'not given up on after 10 s'
    assert clock.wall_s - last_advance >= 10.0 - 1e-9
    assert [t for level, t in said if level == 'warn' and 'not coded' in t]
    assert not run.session.fiducials


def test_a_sighting_is_coded_once_its_tf_comes(tmp_path):
    said, log = logs()
    clock = FakeClock()
    tf = Chain(np.eye(4), 'cam', latest_ns=1 * S)
    run = CodingRun(params(tmp_path, tag_size=0.2286), tf, clock, lambda paused: None, log)
    sighting(run, 5 * S)
    for _ in range(20):
        tf.latest_ns += S // 5         # 0.2 s of TF per 0.1 s of wall time
        run.place_fiducials()
        clock.wall_s += 0.1
    assert not run.pending_fiducials and list(run.session.fiducials) == [4], said


def frame_with_depth(run, stamp_ns):
    from types import SimpleNamespace
    from subt_scoring.coding.server import Frame
    K = np.array([[600.0, 0, 512], [0, 600.0, 272], [0, 0, 1]])
    frame = Frame(stamp_ns, 'cam', np.zeros((544, 1024, 3), np.uint8), [],
                  depth=np.full((544, 1024), 2.0, np.float32),
                  payload=SimpleNamespace(K=K, detections=[], depth_K=K, depth_scale=1.0,
                                          depth_frame='cam'))
    run.frames.add(frame)
    return frame


def clicking(tmp_path, latest_ns, on_sleep=None, tf_timeout=0.5):
    said, log = logs()
    clock = FakeClock()
    tf = Chain(np.eye(4), 'cam', latest_ns=latest_ns)
    run = CodingRun(params(tmp_path, tf_timeout=tf_timeout), tf, clock, lambda paused: None, log)
    run.session.select('cell_phone')
    clock.on_sleep = on_sleep and (lambda wall: on_sleep(tf, wall))
    return run, clock, frame_with_depth(run, 10 * S)


def test_a_click_while_paused_gives_up_after_tf_timeout(tmp_path):
    run, clock, frame = clicking(tmp_path, latest_ns=9 * S)
    start = clock.wall_s
    with pytest.raises(CodingError, match='no TF chinook/base <- cam at 10.000000'):
        run.click(frame, 512, 272)
    assert clock.wall_s - start == pytest.approx(0.5, abs=0.03)


def test_a_click_waits_while_tf_comes_towards_its_stamp(tmp_path):
    """TF 5 s behind the frame, coming at 1 s per 1.5 s of wall time (a quiet gap three
    times ~tf_timeout, between arrivals that did come): the click is coded."""
    def advance(tf, wall):
        if round(wall * 100) % 150 == 0:
            tf.latest_ns += S
    run, clock, frame = clicking(tmp_path, latest_ns=5 * S, on_sleep=advance)
    run.click_patience.arrived(0.0)
    run.click_patience.arrived(1.5)      # a run that has shown 1.5 s quiet gaps
    report = run.click(frame, 512, 272)
    assert report.point_report == pytest.approx((0.0, 0.0, 2.0))
    assert run.tf.latest_ns >= 10 * S


def test_a_click_waits_for_as_long_as_tf_keeps_coming(tmp_path):
    """TF 20 s behind the frame, coming at 0.1 s per 0.2 s of wall time (gaps under
    ~tf_timeout): waited for 40 s of wall time, far past ~tf_timeout, and coded."""
    def advance(tf, wall):
        if round(wall * 100) % 20 == 0:
            tf.latest_ns += S // 10
    run, clock, frame = clicking(tmp_path, latest_ns=-10 * S, on_sleep=advance)
    start = clock.wall_s
    report = run.click(frame, 512, 272)
    assert report.point_report == pytest.approx((0.0, 0.0, 2.0))
    assert clock.wall_s - start == pytest.approx(40.0, abs=0.3)


class PastEnd(Chain):
    """A chain whose samples are past the stamp asked and gives none at it (the buffer
    has dropped them): that transform will not come."""

    def __call__(self, target, source, stamp_ns):
        return None, 'Lookup would require extrapolation into the past'


def test_a_click_past_its_chains_end_gives_up_at_once(tmp_path):
    run, clock, frame = clicking(tmp_path, latest_ns=20 * S)
    run.tf = PastEnd(np.eye(4), 'cam', latest_ns=20 * S)
    start = clock.wall_s
    with pytest.raises(CodingError, match='extrapolation into the past'):
        run.click(frame, 512, 272)
    assert clock.wall_s - start <= 0.03


def test_parameters_are_checked_together(tmp_path):
    with pytest.raises(ConfigError) as e:
        coding_params(lambda n, d: dict(object_classes=CLASSES, output=str(tmp_path / 'o'),
                                        port=70000, tf_timeout=-1).get(n, d))
    assert '~port' in str(e.value) and '~tf_timeout' in str(e.value)
    p = params(tmp_path)
    assert p.compressed_image and not p.compressed_depth and 'cell_phone' in [
        c.label for c in p.classes]
