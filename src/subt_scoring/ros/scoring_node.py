"""scoring_node's ROS side: the graph's `RunPorts` for `online.scoring_run.ScoringRun`,
and the subscriptions and services that forward the graph's events to it.

Conversions only: TF goes through tf2 (`TfListener`, `TfLookup`), messages become the
core's plain data here and the core's publications become messages here; every decision
is the run's.
"""

import json
import threading
import time

import rosgraph
import rospy
import tf2_ros
from geometry_msgs.msg import Point
from nav_msgs.msg import Path
from std_msgs.msg import Bool, UInt32
from std_srvs.srv import SetBool
from visualization_msgs.msg import MarkerArray

from ..bags import RawMessage
from ..online.scoring_run import RunPorts, ScoringRun
from .ros_conversions import (BagWriter, TfListener, TfLookup, alignment_steps, header_stamp_ns,
                              marker_array, path_message, progress_message, run_status_message,
                              time_to_ns)

_LOG = {'debug': rospy.logdebug, 'info': rospy.loginfo, 'warn': rospy.logwarn,
        'error': rospy.logerr}


def subscribed(entry, subs):
    """True when the master's `subs` (topic -> subscriber nodes) has what a
    ~wait_for_subscribers entry asks: TOPIC (any subscriber) or TOPIC@NODE (that node)."""
    topic, _, node = entry.partition('@')
    return node in subs.get(topic, []) if node else bool(subs.get(topic))


class RunTfListener(TfListener):
    """The run's TF (`RunPorts.tf`): the listener into a tf2 buffer, and lookups in it."""

    def lookup(self, target_frame, at_edge=False):
        return TfLookup(self.buffer, target_frame, at_edge=at_edge)


class RosPorts(RunPorts):
    """The run's ports on the ROS graph: rospy's clock, publishers, the master, the
    player's services and map_scoring's ~finish."""

    def __init__(self, extra):
        from subt_scoring.msg import PlaybackProgress, RunStatus
        self.extra = extra
        self.recording = None     # the run's, once open: what is published goes into it too
        self.tf = None
        self.markers_pub = rospy.Publisher('~markers', MarkerArray, queue_size=1, latch=True)
        self.done_pub = rospy.Publisher('~done', Bool, queue_size=1, latch=True)
        # ~status: where the run is, for those who wait for ~done (run_watch.RunWatch)
        self.status_pub = rospy.Publisher('~status', RunStatus, queue_size=10, latch=True)
        self.progress_pub = (rospy.Publisher('~progress', PlaybackProgress, queue_size=10)
                             if extra['lockstep'] else None)
        self.path_pubs = {}
        self.history_subs = []

    def now_ns(self):
        return time_to_ns(rospy.Time.now())

    def wall(self):
        return time.time()

    def sleep(self, seconds):
        time.sleep(seconds)

    def is_shutdown(self):
        return rospy.is_shutdown()

    def make_tf(self, cache_time_s, gaps, on_first_repeat, on_first_invalid, record, on_taken):
        buffer = tf2_ros.Buffer(cache_time=rospy.Duration(cache_time_s))
        self.tf = RunTfListener(buffer, gaps, on_first_repeat, on_first_invalid, record=record,
                                on_taken=on_taken)
        return self.tf

    def log(self, level, text):
        _LOG[level]('%s', text)

    def open_writer(self, path):
        return BagWriter(path)

    def _publish(self, pub, msg):
        """Publish `msg`, and record it as published (the markers, the paths)."""
        pub.publish(msg)
        if self.recording is not None:
            self.recording.put(pub.resolved_name, msg)

    def recording_opened(self, recording):
        self.recording = recording

    def path_pub(self, robot):
        if robot not in self.path_pubs:
            self.path_pubs[robot] = rospy.Publisher('~%s/path' % robot if robot else '~path',
                                                    Path, queue_size=1, latch=True)
        return self.path_pubs[robot]

    def publish_markers(self, specs, frame_id):
        self._publish(self.markers_pub, marker_array(specs, frame_id))

    def publish_path(self, robot, samples, frame_id):
        self._publish(self.path_pub(robot), path_message(samples, frame_id))

    def publish_progress(self, stamp_ns):
        self.progress_pub.publish(progress_message(stamp_ns, self.now_ns()))

    def publish_status(self, state):
        self.status_pub.publish(run_status_message(state, self.now_ns()))

    def publish_done(self):
        self.done_pub.publish(Bool(True))

    def graph_waiting(self):
        state = rosgraph.Master(rospy.get_name()).getSystemState()
        pubs, subs = dict(state[0]), dict(state[1])
        waiting = [t for t in self.extra['wait_for_subscribers'] if not subscribed(t, subs)]
        for topic, sub in self.history_subs:
            if sub.get_num_connections() == 0:
                waiting.append(topic + ' (frame_aligner)')
        if self.history_subs and (not pubs.get('/tf')
                                  or self.tf.tf_sub.get_num_connections() == 0):
            waiting.append('/tf (a TF publisher, e.g. tf_filter)')
        return waiting

    def wait_player(self, service, timeout):
        try:
            rospy.wait_for_service(service, timeout=timeout)
            return True
        except rospy.ROSException:
            return False

    def unpause_player(self, service):
        rospy.ServiceProxy(service, SetBool)(False)

    def player_alive(self, node):
        try:
            rosgraph.Master(rospy.get_name()).lookupNode(node)
            return True
        except rosgraph.MasterError:
            return False
        except OSError as e:
            rospy.logwarn_throttle(10.0, 'cannot ask the master about %s: %s', node, e)
            return None

    def final_map(self, service, wait):
        from subt_scoring.srv import FinishMap
        try:
            rospy.wait_for_service(service, timeout=wait)
            resp = rospy.ServiceProxy(service, FinishMap)()
        except (rospy.ROSException, rospy.ServiceException) as e:
            return None, '%s did not answer (%s)' % (service, e)
        if not resp.ok:
            return None, resp.message
        return json.loads(resp.results_json), ''


def subscribe(run: ScoringRun, ports: RosPorts):
    """Subscribe to what the run takes and serve its services, forwarding each to it."""
    from subt_scoring.msg import AlignmentHistory, ArtifactReport
    from subt_scoring.srv import ReportArtifact, ReportArtifactResponse
    cfg, extra = run.cfg, run.extra
    if run.recording is not None:
        rospy.on_shutdown(run.on_shutdown)
    subs = []
    if extra['map_service']:
        subs.append(rospy.Subscriber(extra['map_service'].rsplit('/', 1)[0] + '/placed', UInt32,
                                     lambda msg: run.set_map_placed(msg.data)))
    if extra['slam_processed_topic']:
        subs.append(rospy.Subscriber(extra['slam_processed_topic'], UInt32,
                                     lambda msg: run.slam_processed_count(msg.data),
                                     queue_size=10))
    elif extra['slam_output'] not in ('', 'tf'):
        subs.append(rospy.Subscriber(
            extra['slam_output'], rospy.AnyMsg, lambda msg: run.slam_stamp(
                header_stamp_ns(msg), msg._connection_header.get('type', '?')), queue_size=100))
    for i, c in enumerate(run.channels):
        ports.path_pub(c.name)

        def on_history(msg, i=i, topic=rospy.names.resolve_name(c.alignment_topic)):
            steps, total = alignment_steps(msg)
            run.history(i, steps, total, topic, msg)
        sub = rospy.Subscriber(c.alignment_topic, AlignmentHistory, on_history, queue_size=10)
        ports.history_subs.append((c.alignment_topic, sub))
    if run.darpa is not None:
        def on_darpa_report(msg):
            header = msg._connection_header
            run.darpa_report(RawMessage(header.get('callerid', '?'), cfg.reports_topic,
                                        header.get('type', ''), header.get('message_definition', ''),
                                        'msg', 'ros1', ports.now_ns(), bytes(msg._buff),
                                        len(run.darpa.entries)))
        subs.append(rospy.Subscriber(cfg.reports_topic, rospy.AnyMsg, on_darpa_report,
                                     queue_size=1000))
    if run.recording is not None:
        subs += subscribe_record_topics(run, ports, extra['record_topics'])
    if run.channels:  # (live reports are placed with a robot's TF and aligner)
        def live(label, position, robot):
            return run.live_report(label, time_to_ns(position.header.stamp),
                                   position.header.frame_id,
                                   (position.point.x, position.point.y, position.point.z), robot)

        def on_service(req):
            a = run.live.answer(live(req.type, req.position, req.robot))
            return ReportArtifactResponse(a['scored'], a['status'], a['reason'], a['error'],
                                          a['gt_index'], a['score'], a['reports_left'],
                                          Point(*a['position_darpa']))
        ports.report_service = rospy.Service('~report_artifact', ReportArtifact, on_service)
        subs.append(rospy.Subscriber('~reports', ArtifactReport,
                                     lambda msg: live(msg.type, msg.position, msg.robot),
                                     queue_size=100))
    ports.subs = subs


def subscribe_record_topics(run, ports, topics):
    """Subscribe to the user's record_topics (any type, as received) only to write
    them into the recording; those the node records anyway are left out."""
    own = {'/tf', '/tf_static', ports.markers_pub.resolved_name} | {
        sub.resolved_name for _, sub in ports.history_subs} | {
        pub.resolved_name for pub in ports.path_pubs.values()}
    subs = []
    for topic in topics:
        resolved = rospy.names.resolve_name(topic)
        if resolved in own:
            rospy.loginfo('record_topics: %s is in the recording anyway', resolved)
            continue
        own.add(resolved)
        subs.append(rospy.Subscriber(resolved, rospy.AnyMsg,
                                     lambda msg, topic: run.recording.put(topic, msg),
                                     callback_args=resolved, queue_size=None))
    return subs


def build(cfg, extra):
    """The run on the graph, subscribed: (ScoringRun, RosPorts). SubtScoringError when its
    files cannot be read."""
    ports = RosPorts(extra)
    run = ScoringRun(cfg, extra, ports)
    subscribe(run, ports)
    return run, ports


def run_node(run: ScoringRun):
    """Run it to its end (or shutdown), then leave or stay up (~exit_when_done)."""
    threading.Thread(target=run.heartbeat, name='status', daemon=True).start()
    run.spin()
    if run.extra['exit_when_done']:
        time.sleep(0.5)  # let the latched "done" reach its subscribers
        rospy.signal_shutdown('all reports scored')
    else:
        rospy.spin()
