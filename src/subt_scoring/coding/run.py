"""The coding_node's run with no ROS: camera frames, clicks and TF in; coded lines and log
lines out.

The node (scripts/coding_node) reads its parameters with `coding_params`, builds a
`CodingRun` and forwards to it what ROS gives: each matched pair of a camera stream's
image and camera_info as plain data (`Picture`, `Camera`) to `received` (queued: one
worker calls `decode_next`, so a busy moment delays frames instead of losing them,
streams.Backlog), /clicked_point to `clicked_point`, and its wall-clock ticks to
`place_fiducials`; the page's server (coding.server) calls `click`, `set_paused` and
`status`, and `session` and `frames`. TF comes through a lookup object the node makes:
`tf(target, source, stamp_ns) -> (4x4 or None, why)` and `tf.latest(target, source)`, the
newest stamp (ns) of the chain, or None. The clocks, the player's pause service and the
log are callables too (`Clock`, `player(paused)`, `log(level, text)`).

TF at a stamp is waited for while its chain advances (core.patience.Patience): a tag
sighting while the chain report_frame <- camera gets newer TF, then ~fiducial_tf_wait or
five times the longest quiet stretch seen on such a wait; a click likewise, from
~tf_timeout, and only while the chain has not yet reached the click's stamp (past it the
transform will not come: the coder is told at once). While the bag is paused nothing
advances, so a click gives up after ~tf_timeout as it always did; while it plays on a
loaded machine, a click on a frame whose TF lags is coded once that TF comes.
"""

import os
import threading
import time
import traceback
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Callable, Optional, Sequence

import numpy as np

from ..core.patience import Patience, wait_while_advancing
from ..errors import ConfigError, FormatError, SubtScoringError
from ..formats import CodedReport, read_object_classes
from . import image_codecs
from .depth import point_from_depth
from .detector import detect_tags, tag_pose
from .server import Frame, FrameStore
from .session import CodingError, CodingSession, fiducial_label
from .streams import Backlog, StreamHealth

DEFAULTS = {
    'image_topic': '/chinook/multisense/left/image_rect_color/compressed',
    'camera_info_topic': '/chinook/multisense/left/image_rect_color/camera_info',
    'depth_topic': '/chinook/multisense/depth/image',
    'depth_info_topic': '/chinook/multisense/depth/camera_info',
    'report_frame': 'chinook/base',
    'depth_scale': 0.0,          # 0: from the encoding (32FC1 metres, 16UC1 millimetres)
    'depth_radius': 8,           # px: how far from a click to look for valid depth
    'object_classes': '',        # required
    'output': '',                # required
    'port': 8088,
    'bind': '127.0.0.1',
    'min_margin': 45.0,
    'max_hamming': 0,
    'tag_family': 'tag16h5',
    'tag_size': 0.2286,          # m, black square edge (Tunnel Circuit rules)
    'player_service': '/player/pause_playback',
    'start_paused': True,        # the player starts paused (code.launch: rosbag play --pause)
    'sync_slop': 0.02,           # s, approximate-time matching of image/info and depth
    'frames_held': 60,           # frames the page can step back through
    'backlog_mb': 256,           # MB of images received and not yet decoded, at most
    'tf_timeout': 0.5,           # wall s a click waits for TF at its stamp (see above)
    'fiducial_tf_wait': 3.0,     # wall s a fiducial sighting waits for its TF
    'disagreement_warn': 0.10,   # m: stereo vs tag pose difference logged as a warning
}


def coding_params(get):
    """Every parameter, `get(name, default)` each (the node: rospy's ~name), validated
    together; ConfigError naming every problem. Makes ~output's directory."""
    p = SimpleNamespace(**{k: get(k, v) for k, v in DEFAULTS.items()})
    problems = []
    for name in ('image_topic', 'camera_info_topic', 'depth_topic', 'report_frame', 'bind',
                 'object_classes', 'output', 'player_service', 'tag_family'):
        if not isinstance(getattr(p, name), str) or not getattr(p, name).strip():
            problems.append('~%s must be a non-empty string' % name)
    numbers = {'depth_scale': 0.0, 'min_margin': 0.0, 'tag_size': 1e-6, 'sync_slop': 1e-6,
               'tf_timeout': 0.0, 'fiducial_tf_wait': 0.0, 'disagreement_warn': 0.0}
    for name, lo in numbers.items():
        v = getattr(p, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v:
            problems.append('~%s must be a number >= %g, got %r' % (name, lo, v))
    integers = {'port': (0, 65535), 'max_hamming': (0, 1), 'depth_radius': (0, 100),
                'frames_held': (1, 10000), 'backlog_mb': (1, 100000)}
    for name, (lo, hi) in integers.items():
        v = getattr(p, name)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            problems.append('~%s must be an integer %d-%d, got %r' % (name, lo, hi, v))
    if p.output and p.object_classes and \
            os.path.abspath(p.output) == os.path.abspath(p.object_classes):
        problems.append('~output is the object classes file')
    if p.output and os.path.isdir(p.output):
        problems.append('~output %s is a directory' % p.output)
    if p.output and not problems:
        directory = os.path.dirname(os.path.abspath(p.output))
        try:
            os.makedirs(directory, exist_ok=True)
        except OSError as e:
            problems.append('~output: cannot make the directory %s: %s' % (directory, e.strerror))
        else:
            if not os.access(directory, os.W_OK):
                problems.append('~output: the directory %s is not writable' % directory)
    if problems:
        raise ConfigError('; '.join(problems))
    try:
        p.classes = read_object_classes(p.object_classes)
    except FormatError as e:  # it names the file, the line and the expected columns
        raise ConfigError('~object_classes: %s' % e) from None
    if not p.classes:
        raise ConfigError('~object_classes %s has no classes' % p.object_classes)
    p.compressed_image = p.image_topic.endswith('/compressed')
    p.compressed_depth = p.depth_topic.endswith('/compressedDepth')
    return p


@dataclass(frozen=True)
class Picture:
    """An image message's fields (sensor_msgs/Image, or CompressedImage's format and data)."""
    stamp_ns: int
    frame_id: str
    data: bytes
    format: str = ''
    encoding: str = ''
    height: int = 0
    width: int = 0
    step: int = 0
    is_bigendian: bool = False


@dataclass(frozen=True)
class Camera:
    """A camera_info's intrinsics K (9, row-major) and image size (0 x 0: not given)."""
    K: Sequence[float]
    width: int = 0
    height: int = 0


class Clock:
    """The wall clock (s), ROS time (ns), a sleep and whether the node is shutting down:
    the node's are time.time, rospy's, time.sleep and rospy.is_shutdown."""

    def __init__(self, ros_ns, wall=time.time, sleep=time.sleep, shutdown=lambda: False):
        self.ros_ns, self.wall, self.sleep, self.shutdown = ros_ns, wall, sleep, shutdown


def check_size(array, camera, what):
    """The image must be the size its camera_info says (when the camera_info says one)."""
    h, w = array.shape[:2]
    if camera.width and camera.height and (w, h) != (camera.width, camera.height):
        raise CodingError('%s image is %dx%d but its camera_info says %dx%d'
                          % (what, w, h, camera.width, camera.height))


def intrinsics(camera):
    return np.array(camera.K, dtype=float).reshape(3, 3)


def transform_point(T, p):
    return tuple(float(x) for x in T[:3, :3].dot(p) + T[:3, 3])


def fmt(p):
    return '(%.3f, %.3f, %.3f)' % tuple(p)


class CodingRun:
    """The server's backend: frames in, clicks and fiducials out to the session. `p`:
    `coding_params`; `tf`, `clock`, `player`, `log`: see the module's docstring;
    `topic_types`: the colour and depth messages' type names (for the page)."""

    def __init__(self, p, tf, clock: Clock, player: Callable[[bool], None],
                 log: Callable[[str, str], None], topic_types=('', '')):
        self.p = p
        self.tf = tf
        self.clock = clock
        self.player = player
        self.log = log
        self.session = CodingSession(p.classes, p.output)
        self.frames = FrameStore(p.frames_held)
        self.paused = bool(p.start_paused)
        self.depths = []              # recent (stamp_ns, depth, scale, K, frame_id)
        # sightings waiting for TF at their stamp: [wall time their chain last advanced,
        # the chain's latest TF then, frame, detection]
        self.pending_fiducials = []
        self.fiducial_patience = Patience(p.fiducial_tf_wait)
        self.click_patience = Patience(p.tf_timeout)
        self.lock = threading.Lock()
        self.detector_lock = threading.Lock()
        self.streams = {'colour': StreamHealth('colour', p.image_topic, topic_types[0]),
                        'depth': StreamHealth('depth', p.depth_topic, topic_types[1])}
        self.backlog = Backlog(p.backlog_mb * 1e6)
        self.colour_size = None       # (width, height) of the last decoded colour frame
        self._detection_failed_at = None

    # -- camera ----------------------------------------------------------------------
    def received(self, role, picture: Picture, camera: Camera):
        """A matched pair of the 'colour' or 'depth' stream (any thread): queued."""
        for old_role, old, _ in self.backlog.put((role, picture, camera), len(picture.data)):
            stream = self.streams[old_role]
            if stream.dropped():
                self.log('warn', 'coding_node: the %s comes faster than this machine decodes '
                         'it: the oldest messages waiting (over ~backlog_mb %g MB) are dropped '
                         '(first at %.6f; the page counts them): play the bag slower'
                         % (stream.describe(), self.p.backlog_mb, old.stamp_ns / 1e9))

    def decode_next(self, timeout=0.5):
        """Decode the oldest queued pair (waiting up to `timeout` s for one); False if none."""
        item = self.backlog.get(timeout)
        if item is None:
            return False
        role, picture, camera = item
        try:  # the worker must outlive a bug in one message
            (self.add_frame if role == 'colour' else self.add_depth)(picture, camera)
        except Exception:
            self.log('err', 'coding_node: %s at %.6f dropped:\n%s'
                     % ('frame' if role == 'colour' else 'depth', picture.stamp_ns / 1e9,
                        traceback.format_exc()))
        finally:
            self.backlog.done()
        return True

    def decoded(self, role, decode, *args):
        """decode(*args), or None after saying once per stream and cause why it failed."""
        stream = self.streams[role]
        try:
            out = decode(*args)
        except CodingError as e:
            if stream.failed(e):
                self.log('err', 'coding_node: cannot use the %s: %s; its messages are dropped '
                         'until one decodes' % (stream.describe(), e))
            return None
        if stream.ok():
            self.log('info', 'coding_node: the %s decodes again' % stream.describe())
        return out

    def colour_of(self, picture, camera):
        if self.p.compressed_image:
            bgr = image_codecs.decode_compressed_colour(picture.format, picture.data)
        else:
            bgr = image_codecs.decode_raw_colour(picture.encoding, picture.height, picture.width,
                                                 picture.step, picture.data)
        check_size(bgr, camera, 'the colour')
        self.colour_size = (bgr.shape[1], bgr.shape[0])
        return bgr

    def depth_of(self, picture, camera):
        if self.p.compressed_depth:
            depth, scale = image_codecs.decode_compressed_depth(picture.format, picture.data)
        else:
            depth, scale = image_codecs.decode_raw_depth(picture.encoding, picture.height,
                                                         picture.width, picture.step,
                                                         picture.is_bigendian, picture.data)
        check_size(depth, camera, 'the depth')
        h, w = depth.shape[:2]
        if self.colour_size and abs(w * self.colour_size[1] - h * self.colour_size[0]) > \
                0.01 * w * self.colour_size[1]:
            raise CodingError('the depth image is %dx%d, not the shape of the %dx%d colour '
                              'image: its pixels cannot be matched' % ((w, h) + self.colour_size))
        return depth, scale

    def detect(self, bgr):
        import cv2
        gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
        try:
            with self.detector_lock:  # the apriltag detector is not thread-safe
                return detect_tags(gray, family=self.p.tag_family, min_margin=self.p.min_margin,
                                   max_hamming=self.p.max_hamming)
        except (RuntimeError, ValueError) as e:
            now = self.clock.wall()
            if self._detection_failed_at is None or now - self._detection_failed_at >= 5.0:
                self._detection_failed_at = now
                self.log('warn', 'coding_node: tag detection failed: %s' % e)
            return []

    def add_frame(self, picture, camera):
        bgr = self.decoded('colour', self.colour_of, picture, camera)
        if bgr is None:
            return
        detections = self.detect(bgr)
        stamp = picture.stamp_ns
        frame = Frame(stamp, picture.frame_id, bgr, [(d.tag_id, d.corners) for d in detections],
                      payload=SimpleNamespace(K=intrinsics(camera), detections=detections,
                                              depth_K=None, depth_scale=None, depth_frame=None))
        with self.lock:
            for d in self.depths:
                if abs(d[0] - stamp) <= self.p.sync_slop * 1e9:
                    self.attach_depth(frame, d)
            self.frames.add(frame)
        for d in detections:
            if self.session.improves(d.tag_id, d.margin):
                with self.lock:
                    self.pending_fiducials.append([self.clock.wall(), None, frame, d])

    def add_depth(self, picture, camera):
        decoded = self.decoded('depth', self.depth_of, picture, camera)
        if decoded is None:
            return
        depth, scale = decoded
        if self.p.depth_scale:
            scale = self.p.depth_scale
        entry = (picture.stamp_ns, depth, scale, intrinsics(camera), picture.frame_id)
        with self.lock:
            self.depths = [d for d in self.depths[-9:]]
            self.depths.append(entry)
            for frame in self.frames.held():
                if frame.depth is None and abs(frame.stamp_ns - entry[0]) <= self.p.sync_slop * 1e9:
                    self.attach_depth(frame, entry)

    @staticmethod
    def attach_depth(frame, entry):
        _, depth, scale, K, frame_id = entry
        frame.payload.depth_K, frame.payload.depth_scale = K, scale
        frame.payload.depth_frame = frame_id
        frame.depth = depth

    def depth_point(self, frame, u, v):
        """The optical-frame point of the nearest valid depth at image pixel (u, v), or None."""
        if frame.depth is None:
            return None
        pl = frame.payload
        h, w = frame.depth.shape[:2]
        ud, vd = u * w / frame.width, v * h / frame.height  # a depth image of another size
        p = point_from_depth(frame.depth, ud, vd, pl.depth_K, scale=pl.depth_scale,
                             max_radius=self.p.depth_radius)
        if p is None:
            return None
        p = tuple(float(x) for x in p)
        if pl.depth_frame and pl.depth_frame != frame.frame_id:
            p = transform_point(self.lookup(frame.frame_id, pl.depth_frame, frame.stamp_ns), p)
        return p

    # -- TF ----------------------------------------------------------------------------
    def lookup(self, target, source, stamp, patience: Optional[Patience] = None):
        """T_target_source at `stamp` (ns); CodingError saying why TF has none. With
        `patience`, waited for while the chain target <- source advances and has not
        reached the stamp, until it has been quiet for `patience.silence_s` wall s.
        (tf2_ros's own timeout counts ROS time, which stands still while the bag is
        paused: it would wait for ever.)"""
        T, why = self.tf(target, source, stamp)
        if T is not None:
            return T
        if patience is not None:
            last_why = [why]

            def attempt():
                T, last_why[0] = self.tf(target, source, stamp)
                return T
            T = wait_while_advancing(attempt, lambda: self.tf.latest(target, source), stamp,
                                     patience, self.clock.wall, self.clock.sleep,
                                     self.clock.shutdown)
            if T is not None:
                return T
            why = last_why[0]
        raise CodingError('no TF %s <- %s at %.6f: %s' % (target, source, stamp / 1e9, why))

    # -- fiducials ---------------------------------------------------------------------
    def place_fiducials(self):
        """Turn waiting tag sightings into fiducial lines once TF covers their stamps (the
        node calls it every 0.1 s of wall time, and at shutdown)."""
        with self.lock:
            pending, self.pending_fiducials = self.pending_fiducials, []
        keep = []
        for item in pending:
            _since, _chain, frame, d = item
            if not self.session.improves(d.tag_id, d.margin):
                continue
            try:
                report = self.fiducial_report(frame, d)
            except CodingError as e:
                # waits while the chain to its camera still gets newer TF (playback slowed
                # by a loaded machine), then ~fiducial_tf_wait or five times the longest
                # quiet stretch seen on such a wait (core.patience.Patience)
                now = self.clock.wall()
                chain = self.tf.latest(self.p.report_frame, frame.frame_id)
                if chain != item[1]:
                    if item[1] is not None:
                        item[0] = now
                        self.fiducial_patience.arrived(now)
                    else:
                        self.fiducial_patience.restart(now)
                    item[1] = chain
                if not self.fiducial_patience.exhausted(item[0], now):
                    keep.append(item)
                else:
                    self.log('warn', 'tag %d at %.6f not coded: %s'
                             % (d.tag_id, frame.stamp_ns / 1e9, e))
                continue
            if report is not None and self.session.offer_fiducial(d.tag_id, d.margin, report):
                self.log('info', 'fiducial_%d: best sighting now at %.6f, margin %.1f'
                         % (d.tag_id, frame.stamp_ns / 1e9, d.margin))
        with self.lock:
            self.pending_fiducials = keep + self.pending_fiducials

    def fiducial_report(self, frame, d):
        """The tag's line: stereo depth at its centre, else the tag's own pose."""
        u, v = float(d.center[0]), float(d.center[1])
        stereo = self.depth_point(frame, u, v)
        pose = None
        try:
            pose = tuple(float(x) for x in tag_pose(d.corners, frame.payload.K,
                                                    self.p.tag_size).position)
        except (SubtScoringError, ValueError) as e:
            self.log('debug', 'tag %d: no pose: %s' % (d.tag_id, e))
        if stereo is not None and pose is not None:
            gap = float(np.linalg.norm(np.subtract(stereo, pose)))
            self.log('warn' if gap > self.p.disagreement_warn else 'info',
                     'tag %d at %.6f: stereo and tag pose disagree by %.3f m (stereo %s, tag %s)'
                     % (d.tag_id, frame.stamp_ns / 1e9, gap, fmt(stereo), fmt(pose)))
        elif stereo is None and pose is not None:
            self.log('info', 'tag %d at %.6f: no depth at its centre, using the tag pose %s'
                     % (d.tag_id, frame.stamp_ns / 1e9, fmt(pose)))
        p_img = stereo if stereo is not None else pose
        if p_img is None:
            return None
        T = self.lookup(self.p.report_frame, frame.frame_id, frame.stamp_ns)
        return CodedReport(fiducial_label(d.tag_id), frame.stamp_ns, round(u, 6), round(v, 6),
                           frame.frame_id, p_img, self.p.report_frame, transform_point(T, p_img))

    # -- the server's backend ----------------------------------------------------------
    def click(self, frame, u, v):
        label = self.session.selected_label()
        if frame.depth is None:
            why = self.streams['depth'].error
            raise CodingError('frame %s at %.6f has no depth image: %s'
                              % (frame.seq, frame.stamp_ns / 1e9,
                                 'step to a frame with depth' if why is None else
                                 'the %s cannot be used: %s' % (self.streams['depth'].describe(),
                                                                why)))
        p_img = self.depth_point(frame, u, v)
        if p_img is None:
            raise CodingError('no valid depth within %d px of (%s, %s): click on the object'
                              % (self.p.depth_radius, u, v))
        T = self.lookup(self.p.report_frame, frame.frame_id, frame.stamp_ns, self.click_patience)
        report = self.session.code(CodedReport(label, frame.stamp_ns, u, v, frame.frame_id, p_img,
                                               self.p.report_frame, transform_point(T, p_img)))
        self.log('info', 'coded %s at %.6f (%s, %s): %s in %s'
                 % (label, frame.stamp_ns / 1e9, u, v, fmt(report.point_report),
                    self.p.report_frame))
        return report

    def clicked_point(self, stamp, frame_id, point):
        """rviz Publish Point (stamp ns, its frame, x y z): code the selected class there."""
        try:
            label = self.session.selected_label()
            frame = self.frames.get()
            if stamp == 0:
                if frame is None:
                    raise CodingError('no camera frame to take a stamp from')
                stamp = frame.stamp_ns
            image_frame = frame.frame_id if frame is not None else self.p.report_frame
            p_img = transform_point(self.lookup(image_frame, frame_id, stamp,
                                                self.click_patience), point)
            p_rep = transform_point(self.lookup(self.p.report_frame, frame_id, stamp,
                                                self.click_patience), point)
            u = v = -1.0
            if frame is not None and p_img[2] > 0:
                uvw = frame.payload.K.dot(p_img)
                u, v = round(uvw[0] / uvw[2], 3), round(uvw[1] / uvw[2], 3)
            self.session.code(CodedReport(label, stamp, u, v, image_frame, p_img,
                                          self.p.report_frame, p_rep))
            self.log('info', 'coded %s from /clicked_point at %.6f: %s in %s'
                     % (label, stamp / 1e9, fmt(p_rep), self.p.report_frame))
        except CodingError as e:
            self.log('warn', '/clicked_point not coded: %s' % e)

    def set_paused(self, paused):
        self.player(bool(paused))   # CodingError when the player cannot be reached
        self.paused = bool(paused)

    def status(self):
        now = self.clock.ros_ns()
        return {'paused': self.paused,
                'ros_time': '%d.%09d' % (now // 1000000000, now % 1000000000),
                'report_frame': self.p.report_frame,
                'streams': [self.streams[r].state() for r in ('colour', 'depth')]}

    # -- lifetime ----------------------------------------------------------------------
    def finish(self, decoded_wait_s=10.0):
        """At shutdown: what is queued decoded (its frames may hold a tag's best
        sighting), the waiting sightings placed, the file's fiducial lines written."""
        if not self.backlog.wait_empty(decoded_wait_s):
            self.log('warn', 'coding_node: %d images not decoded at shutdown' % len(self.backlog))
        self.place_fiducials()
        self.session.finish()
        self.log('info', 'coded %d artifacts and %d fiducials in %s'
                 % (len(self.session.artifacts), len(self.session.fiducials), self.p.output))
