"""The one module of the core that touches ROS messages: conversions both ways, and
tf2's rospy listener and lookups with the package's TF rules (`tf_rules`)."""

import threading
import time

import numpy as np
import rospy
from geometry_msgs.msg import Point, PoseStamped, Transform
from nav_msgs.msg import Path
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ..core.alignment import Alignment, AlignmentStep
from ..core.geometry import matrix_to_quaternion, transform_matrix
from ..core.tf_rules import (FIRST_INVALID, FIRST_REPEAT, TIME_JUMP_NS, VALID, PassEnd, TfInvalid,
                             TfRepeats, edge_stamp, tf2_stamp_ns)

_KINDS = {'sphere': Marker.SPHERE, 'cube': Marker.CUBE, 'text': Marker.TEXT_VIEW_FACING,
          'lines': Marker.LINE_LIST}


def ns_to_time(stamp_ns):
    """Integer nanoseconds -> rospy.Time, exactly."""
    return rospy.Time(int(stamp_ns // 1000000000), int(stamp_ns % 1000000000))


def time_to_ns(t):
    return int(t.secs) * 1000000000 + int(t.nsecs)


def progress_message(stamp_ns, clock_ns):
    """scoring_node's ~progress (lockstep.Lockstep): a subt_scoring/PlaybackProgress."""
    from subt_scoring.msg import PlaybackProgress
    out = PlaybackProgress()
    out.header.stamp = ns_to_time(stamp_ns)
    out.clock = ns_to_time(clock_ns)
    return out


def header_stamp_ns(msg):
    """The Header stamp (ns) of a `rospy.AnyMsg` whose type starts with a Header (as
    rosbag play's --rate-control-topic reads it), or None when its definition does not
    start with one."""
    import struct
    definition = msg._connection_header.get('message_definition', '')
    first = next((line.strip() for line in definition.splitlines()
                  if line.strip() and not line.strip().startswith('#')), '')
    if not first.startswith('Header ') or len(msg._buff) < 12:
        return None
    secs, nsecs = struct.unpack_from('<II', msg._buff, 4)
    return secs * 1000000000 + nsecs


def run_status_message(state, clock_ns):
    """scoring_node's ~status (run_watch.RunWatch reads it): a subt_scoring/RunStatus from
    the dict `state` (phase, reports_decided, reports_total, tf_samples, slam_processed,
    slam_scans, map_placed, detail; a missing count is -1)."""
    from subt_scoring.msg import RunStatus
    out = RunStatus()
    out.header.stamp = ns_to_time(max(0, clock_ns))
    out.phase = state.get('phase', '')
    out.reports_decided = int(state.get('reports_decided', 0))
    out.reports_total = int(state.get('reports_total', 0))
    out.tf_samples = int(state.get('tf_samples', 0))
    for key in ('slam_processed', 'slam_scans', 'map_placed'):
        value = state.get(key)
        setattr(out, key, -1 if value is None else int(value))
    out.detail = state.get('detail', '')
    return out


def run_status_state(msg):
    """The dict a RunWatch observes from a subt_scoring/RunStatus."""
    return {'phase': msg.phase, 'stamp_ns': time_to_ns(msg.header.stamp),
            'reports_decided': msg.reports_decided, 'reports_total': msg.reports_total,
            'tf_samples': msg.tf_samples, 'slam_processed': msg.slam_processed,
            'slam_scans': msg.slam_scans, 'map_placed': msg.map_placed, 'detail': msg.detail}


class RunStatusListener:
    """Follows a scoring node's `~status` and `~done` (latched both) to wait for the end
    of its run for as long as the run advances (run_watch.RunWatch): what the rostest
    checkers and score_gate wait with, instead of a fixed timeout.

    `wait_done()` returns True once the node said it is done, or None when the run made
    no progress for `stall_s` wall seconds (`why()` then says where it stood);
    `wait_for(predicate, what, progress)` waits the same way for anything else, with
    `progress()` a dict of the waiter's own counters (e.g. {'path_poses': 1180})."""

    def __init__(self, node='/scoring_node', stall_s=None):
        from std_msgs.msg import Bool
        from subt_scoring.msg import RunStatus
        from ..online.run_watch import DEFAULT_STALL_S, RunWatch
        node = node.rstrip('/')
        self.done = None
        self._lock = threading.Lock()
        self.watch = RunWatch(DEFAULT_STALL_S if stall_s is None else stall_s,
                              start_wall=time.time(), source=node + '/status')
        self._status_sub = rospy.Subscriber(node + '/status', RunStatus, self._on_status)
        self._done_sub = rospy.Subscriber(node + '/done', Bool, self._on_done)

    def _on_status(self, msg):
        with self._lock:
            self.watch.observe(run_status_state(msg), time.time())

    def _on_done(self, msg):
        self.done = msg.data

    def wait_for(self, predicate, progress=None, period=0.1):
        """True once `predicate()` holds; False when neither the run nor `progress()`
        moved for `stall_s` (or at shutdown)."""
        while not rospy.is_shutdown():
            if predicate():
                return True
            with self._lock:
                if progress is not None:
                    self.watch.observe(progress(), time.time())
                if self.watch.stalled(time.time()):
                    return False
            time.sleep(period)
        return bool(predicate())

    def wait_done(self):
        """True once the node said it is done; None when its run stopped advancing (or
        this process is shutting down: `why()` says which)."""
        if self.wait_for(lambda: self.done is not None):
            return self.done
        return None

    def why(self):
        """Why a wait ended without its answer: the run's last state, and whether it had
        stalled or this process was stopped first (a rostest's time-limit)."""
        with self._lock:
            now = time.time()
            line = self.watch.describe(now)
            if self.watch.stalled(now):
                return 'no progress for %.0f s, %s' % (self.watch.stall_s, line)
            return ('stopped while the run still advanced (a time-limit?) after %.0f s, %s'
                    % (now - self.watch.started_wall, line))


def transform_to_matrix(t: Transform):
    return transform_matrix((t.translation.x, t.translation.y, t.translation.z),
                            (t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w))


def matrix_to_transform(T) -> Transform:
    out = Transform()
    out.translation.x, out.translation.y, out.translation.z = (float(v) for v in T[:3, 3])
    q = matrix_to_quaternion(np.asarray(T)[:3, :3])
    out.rotation.x, out.rotation.y, out.rotation.z, out.rotation.w = (float(v) for v in q)
    return out


def alignment_steps(history):
    """subt_scoring/AlignmentHistory -> ([AlignmentStep], observations_total)."""
    steps = []
    for s in history.steps:
        alignment = None
        if s.valid:
            loo = [None if not np.isfinite(v) else float(v) for v in s.leave_one_out]
            alignment = Alignment(list(s.fiducials), transform_to_matrix(s.transform),
                                  list(s.residuals), s.rms_residual, loo, list(s.rejected),
                                  list(s.rejected_residuals), s.collinearity, s.planarity,
                                  s.model or 'full')
        steps.append(AlignmentStep(s.step, time_to_ns(s.header.stamp), s.observation,
                                   s.observation_used, s.observation_reason, alignment, s.reason))
    return steps, history.observations_total


def marker_array(specs, frame_id, stamp=None):
    """MarkerSpecs -> MarkerArray, led by a DELETEALL so stale markers vanish."""
    stamp = stamp or rospy.Time(0)
    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id = frame_id
    out = MarkerArray(markers=[clear])
    for s in specs:
        m = Marker()
        m.header.frame_id = frame_id
        m.header.stamp = stamp
        m.ns, m.id, m.type, m.action = s.ns, s.id, _KINDS[s.kind], Marker.ADD
        m.pose.position.x, m.pose.position.y, m.pose.position.z = s.position
        m.pose.orientation.w = 1.0
        m.scale.x, m.scale.y, m.scale.z = s.scale
        m.color = ColorRGBA(*s.rgba)
        m.text = s.text
        m.points = [Point(*p) for p in s.points]
        out.markers.append(m)
    return out


def strip_frames(tf_message, frames):
    """The TFMessage's transforms whose parent and child are both outside `frames`."""
    drop = {f.lstrip('/') for f in frames}
    return [t for t in tf_message.transforms
            if t.header.frame_id.lstrip('/') not in drop and t.child_frame_id.lstrip('/') not in drop]


class TfLookup:
    """`lookup(frame, stamp_ns)` into a target frame from a tf2_ros.Buffer, exactly at the
    stamp; `at_edge`: with the edge rule (`tf_rules.edge_stamp`: at most 1 us outside the
    chain's samples is at their end)."""

    def __init__(self, buffer, target_frame, at_edge=False):
        self.buffer = buffer
        self.target_frame = target_frame
        self.at_edge = at_edge

    def __call__(self, frame, stamp_ns):
        import tf2_ros
        t = ns_to_time(stamp_ns)
        ok, error = self.buffer.can_transform(self.target_frame, frame, t, return_debug_tuple=True)
        if not ok:
            at = edge_stamp(lambda ns: self.buffer.can_transform(self.target_frame, frame,
                                                                 ns_to_time(ns)),
                            stamp_ns) if self.at_edge else None
            if at is None:
                return None, error.strip()
            t = ns_to_time(at)
        try:
            msg = self.buffer.lookup_transform(self.target_frame, frame, t)
        except tf2_ros.TransformException as e:
            return None, str(e)
        return transform_to_matrix(msg.transform), ''

    def latest(self, frame):
        """The latest stamp (ns) TF can place `frame` at in the target frame, or None (no
        chain yet): how far a chain's TF has come."""
        import tf2_ros
        try:
            return time_to_ns(self.buffer.get_latest_common_time(self.target_frame, frame))
        except tf2_ros.TransformException:
            return None


def path_message(samples, frame_id):
    """[(stamp_ns, position (3) or pose (4x4))] -> nav_msgs/Path in `frame_id` (a bare
    position has the identity orientation)."""
    out = Path()
    out.header.frame_id = frame_id
    out.header.stamp = ns_to_time(samples[-1][0]) if samples else rospy.Time(0)
    for stamp_ns, p in samples:
        pose = PoseStamped()
        pose.header.frame_id = frame_id
        pose.header.stamp = ns_to_time(stamp_ns)
        p = np.asarray(p, dtype=float)
        o = pose.pose.orientation
        if p.shape == (4, 4):
            o.x, o.y, o.z, o.w = (float(v) for v in matrix_to_quaternion(p[:3, :3]))
            p = p[:3, 3]
        else:
            o.w = 1.0
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (float(c) for c in p)
        out.poses.append(pose)
    return out


# a dynamic TF sample stamped further than this past ROS time is not "TF still coming"
AHEAD_OF_CLOCK_NS = 10 * 1000000000
# (ROS time going back further than tf_rules.TIME_JUMP_NS is a jump: the run ends there)
# how long a repeat stamped more than TIME_JUMP_NS behind the clock waits to be counted
LATE_REPEAT_WALL_S = 1.0


class TfListener:
    """tf2_ros.TransformListener's job with the package's TF rules, for the scoring node's
    buffer.

    Every transform of /tf and /tf_static goes to the buffer once: a sample whose child
    already has one at that stamp is counted per link and skipped, where tf2 would print
    two lines for it; `on_first_repeat(link, stamp_text)` is called the first time a link
    repeats (the node says so once). A sample tf2 would refuse for its frame ids or its
    values (`tf_rules.TfInvalid`: a NaN, a quaternion not normalized), static or not, is
    counted per link and skipped, where tf2 would print a line for it;
    `on_first_invalid(link, stamp_text, values)` is called the first time for a link.
    `counts()` gives both counts. Before the buffer gets a sample, `gaps` (a
    tf_gaps.TfGaps, optional) notes its stamp, so a lookup that succeeds is checked
    against the samples it used. The listener also keeps what the node needs to tell TF
    that lags or stops from TF that ended: `latest_ns`, the newest stamp of a dynamic
    transform received, and `last_new_wall`, the wall time of the last dynamic sample
    that was not a repeat and not stamped more than `AHEAD_OF_CLOCK_NS` past the clock.

    A jump back of ROS time by more than `TIME_JUMP_NS` (a looped bag, `rosbag play -l`)
    ends the run: `jump` becomes (the clock before, the clock after); the buffer keeps
    the pass that ended (tf2_ros's listener would clear it, and the reports still
    waiting would lose their TF). /clock and /tf come on separate connections, so the
    next pass's first TF can come before its clock: a repeat stamped more than
    `TIME_JUMP_NS` behind the clock is counted only once `LATE_REPEAT_WALL_S` have
    passed without a jump (or at the end), never if the clock then jumps. And the pass
    that ended can still be on its way after the jump: the player publishes /clock
    directly and TF through tf_filter, so its last samples (52 of them at 20x on a slow
    machine) came after the clock had jumped. After the jump a transform's samples are
    still taken as long as they continue its pass (not repeats, not stamped more than
    `TIME_JUMP_NS` before its newest); its first sample from the next pass closes it.
    """

    def __init__(self, buffer, gaps=None, on_first_repeat=None, on_first_invalid=None,
                 record=None, on_taken=None):
        from tf2_msgs.msg import TFMessage
        self._message_type = TFMessage
        self.buffer = buffer
        # on_taken([(child, stamp_ns)]): the dynamic samples of each message that went
        # into the buffer, after the lock is released (the node's lockstep.Lockstep)
        self.on_taken = on_taken
        # record(topic, TFMessage, clock_ns): what went into the buffer, per message
        # received (the node's recording, recording.Recording.put)
        self.record = record
        self.gaps = gaps
        self.on_first_repeat = on_first_repeat
        self.on_first_invalid = on_first_invalid
        self.repeats = TfRepeats()
        self.invalid = TfInvalid()
        self.latest_ns = 0
        self.last_new_wall = None
        self.jump = None                  # (from_ns, to_ns) once ROS time jumped back
        self.taken = 0                    # dynamic samples put into the buffer
        self._pass = PassEnd()            # after a jump: the samples of the pass that ended
        self._peak_clock_ns = 0
        self._held = []                   # late repeats: (wall, parent, child, stamp_text)
        self._lock = threading.Lock()
        self.tf_sub = rospy.Subscriber('/tf', TFMessage, self.callback, queue_size=None)
        self.tf_static_sub = rospy.Subscriber('/tf_static', TFMessage, self.static_callback,
                                              queue_size=None)

    def check_jump(self):
        """Read the clock; the `jump` (None while ROS time has not gone back)."""
        with self._lock:
            self._clock_ns()
            return self.jump

    def counts(self, final=False):
        """Copies of ({link: repeated samples}, {link: refused samples}); `final` (the run
        is over) counts the late repeats still held."""
        with self._lock:
            self._release_held(None if final else time.time() - LATE_REPEAT_WALL_S)
            return dict(self.repeats.counts), dict(self.invalid.counts)

    def _clock_ns(self):
        """The clock, read once a message; notes a jump back (the caller holds the lock)."""
        now_ns = time_to_ns(rospy.Time.now())
        if self.jump is None and now_ns + TIME_JUMP_NS < self._peak_clock_ns:
            self.jump = (self._peak_clock_ns, now_ns)
            self._held = []          # the next pass's, come before its clock
        self._peak_clock_ns = max(self._peak_clock_ns, now_ns)
        return now_ns

    def _release_held(self, before_wall):
        """Count the late repeats held since before `before_wall` (None: all of them)."""
        keep = []
        for item in self._held:
            if before_wall is not None and item[0] > before_wall:
                keep.append(item)
            else:
                self._count_repeat(*item[1:])
        self._held = keep

    def _count_repeat(self, parent, child, stamp_text):
        if self.repeats.count(parent, child) == FIRST_REPEAT and self.on_first_repeat:
            self.on_first_repeat('%s -> %s' % (parent, child), stamp_text)

    def callback(self, data):
        self._add(data, static=False)

    def static_callback(self, data):
        self._add(data, static=True)

    def _add(self, data, static):
        samples = self._take(data, static)
        if samples and self.on_taken is not None:
            self.on_taken(samples)

    def _take(self, data, static):
        """Put `data`'s transforms into the buffer by the rules; returns the (child,
        stamp_ns) of the dynamic samples taken."""
        who = data._connection_header.get('callerid', 'default_authority')
        samples = []
        with self._lock:
            clock_ns = self._clock_ns()
            jumped = self.jump is not None
            if jumped and static:
                return samples  # the next pass's statics: the pass that ended had them
            wall = time.time()
            if self._held:
                self._release_held(wall - LATE_REPEAT_WALL_S)
            # (after a jump, the pass that ended is judged by its own clock)
            horizon_ns = (self.jump[0] if jumped else clock_ns) + AHEAD_OF_CLOCK_NS
            taken = []
            for t in data.transforms:
                parent, child = t.header.frame_id.lstrip('/'), t.child_frame_id.lstrip('/')
                stamp = t.header.stamp
                v, q = t.transform.translation, t.transform.rotation
                values = (v.x, v.y, v.z, q.x, q.y, q.z, q.w)
                validity = self.invalid.check(parent, child, values)
                if validity != VALID:
                    if validity == FIRST_INVALID and self.on_first_invalid is not None:
                        self.on_first_invalid('%s -> %s' % TfInvalid.shown(parent, child),
                                              '%d.%09d' % (stamp.secs, stamp.nsecs), values)
                    continue
                if not static:
                    stamp_ns = time_to_ns(stamp)
                    if jumped and not self._pass.continues(child, stamp_ns):
                        continue    # the next pass (the run ended at the jump)
                    if self.repeats.seen(child, tf2_stamp_ns(stamp.secs, stamp.nsecs)):
                        if jumped:
                            continue    # (a repeat after the jump is the next pass's)
                        stamp_text = '%d.%09d' % (stamp.secs, stamp.nsecs)
                        if stamp_ns + TIME_JUMP_NS < clock_ns:
                            self._held.append((wall, parent, child, stamp_text))
                        else:
                            self._count_repeat(parent, child, stamp_text)
                        continue
                    self.latest_ns = max(self.latest_ns, stamp_ns)
                    self._pass.taken(child, stamp_ns)
                    self.taken += 1
                    if stamp_ns <= horizon_ns:
                        # TF still coming keeps the run from ending, but not TF stamped
                        # with the wall clock instead of sim time (decades ahead of it)
                        self.last_new_wall = wall
                if self.gaps is not None:
                    self.gaps.add(parent, child, 0 if static else stamp_ns, static=static)
                if static:
                    self.buffer.set_transform_static(t, who)
                else:
                    self.buffer.set_transform(t, who)
                    samples.append((child, stamp_ns))
                taken.append(t)
            if taken and self.record is not None:
                # (under the lock: the recording has the buffer's order and clock)
                self.record((self.tf_static_sub if static else self.tf_sub).resolved_name,
                            self._message_type(transforms=taken), clock_ns)
        return samples


# ---------------------------------------------------------------------- the recording

class BagWriter:
    """The scoring node's recording writer (`recording.Recording`'s `open_writer`): a
    ROS 1 bag written with rosbag's own Python API, LZ4 chunks as `rosbag record --lz4`.
    A message is a genpy message, or a `rospy.AnyMsg` (a topic the node subscribes to
    only for the recording), written as received with its publisher's connection header
    (type, md5sum, definition, latching), as rosbag record writes it."""

    def __init__(self, path):
        import rosbag
        self.path = path
        self.bag = rosbag.Bag(path, 'w', compression=rosbag.Compression.LZ4)

    def write(self, topic, msg, t_ns):
        t = ns_to_time(t_ns)
        if isinstance(msg, rospy.AnyMsg):
            header = dict(msg._connection_header)
            kind = type('Raw', (), {'_type': header['type'], '_md5sum': header['md5sum'],
                                    '_full_text': header.get('message_definition', '')})
            header['topic'] = topic
            self.bag.write(topic, (header['type'], bytes(msg._buff), header['md5sum'], kind),
                           t, raw=True, connection_header=header)
        else:
            self.bag.write(topic, msg, t)

    def close(self):
        self.bag.close()


# ---------------------------------------------------------------------- point clouds

def cloud_from_message(msg, where=''):
    """sensor_msgs/PointCloud2 -> core.cloud.Cloud (finite x, y, z in its frame, metres).
    FormatError for a layout without x, y and z."""
    from ..core.cloud import Cloud
    from ..bags.pointcloud2 import xyz_points
    stamp_ns = time_to_ns(msg.header.stamp)
    where = where or '%s at t=%d.%09d' % (msg.header.frame_id or 'PointCloud2',
                                          stamp_ns // 1000000000, stamp_ns % 1000000000)
    points, dropped = xyz_points([(f.name, f.offset, f.datatype, f.count) for f in msg.fields],
                                 msg.data, msg.width, msg.height, msg.point_step, msg.row_step,
                                 msg.is_bigendian, where)
    return Cloud(points, msg.header.frame_id.lstrip('/'), stamp_ns, dropped, where)


def cloud_message(points, frame_id, stamp_ns=None):
    """(N, 3) points -> sensor_msgs/PointCloud2, float32 x y z, unorganised, for rviz."""
    from sensor_msgs.msg import PointCloud2, PointField
    a = np.ascontiguousarray(np.asarray(points, dtype='<f4').reshape(-1, 3))
    msg = PointCloud2()
    msg.header.frame_id = frame_id
    msg.header.stamp = ns_to_time(stamp_ns) if stamp_ns is not None else rospy.Time(0)
    msg.height, msg.width = 1, len(a)
    msg.fields = [PointField('x', 0, PointField.FLOAT32, 1),
                  PointField('y', 4, PointField.FLOAT32, 1),
                  PointField('z', 8, PointField.FLOAT32, 1)]
    msg.is_bigendian = False
    msg.point_step, msg.row_step = 12, 12 * len(a)
    msg.is_dense = True
    msg.data = a.tobytes()
    return msg


def _nan(value):
    return float('nan') if value is None else float(value)


def map_metrics_message(metrics, frame_id, stamp_ns, updates=0, scored=0, skipped=0):
    """maps.metrics.MapMetrics -> subt_scoring/MapMetrics (None -> NaN)."""
    from subt_scoring.msg import MapMetrics
    out = MapMetrics()
    out.header.frame_id = frame_id
    out.header.stamp = ns_to_time(stamp_ns) if stamp_ns else rospy.Time(0)
    out.coverage, out.deviation = _nan(metrics.coverage), _nan(metrics.deviation)
    out.tolerance = float(metrics.tolerance_m)
    out.points, out.ground_truth_points = int(metrics.points), int(metrics.ground_truth_points)
    out.curve_tolerances = [float(c['tolerance_m']) for c in metrics.curve]
    out.curve_coverage = [_nan(c['coverage']) for c in metrics.curve]
    out.curve_deviation = [_nan(c['deviation']) for c in metrics.curve]
    out.mean, out.median, out.p95 = _nan(metrics.mean_m), _nan(metrics.median_m), _nan(metrics.p95_m)
    out.voxel = float(metrics.voxel_m or 0.0)
    out.updates, out.scored_updates, out.skipped_updates = int(updates), int(scored), int(skipped)
    out.source = metrics.source or ''
    return out
