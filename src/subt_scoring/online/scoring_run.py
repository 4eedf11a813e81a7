"""The scoring node's run without ROS: events in, actions out (scoring_node is its shell).

`ScoringRun` holds everything `scoring_node` decides while a bag plays: when the player
starts and has ended (`TfDelivery`: the TF still arriving after it), the lockstep that
holds it (`Lockstep`), each robot's `ScoringSession` advanced with the clock, the live
reports, the reports given in darpa, the SLAM's input, the recording, the final map and
the end of the run at a jump back of time. It imports no ROS: what it needs from the graph
and gives to it goes through `RunPorts`, whose methods take and return plain data
(`subt_scoring.ros.scoring_node.RosPorts` is the ROS one; a unit test gives its own, with
a fake clock and the TF of `RunTf`).

Events in: `tf_taken` (the listener took TF samples), `history` (a robot's aligner
history), `slam_processed` / `slam_stamp` (the SLAM's progress), `darpa_report`,
`live_report` (the service and the topic), `tick` (one pass of the loop: the clock, the
player alive or gone, time jumped back), `on_shutdown`. Actions out: `RunPorts`'
`publish_*`, `log`, `print`, the player's unpause, and the results files (written
atomically by `core.results`).
"""

import threading
from typing import List, Optional, Sequence, Tuple

from ..atomic import write_text_atomic
from ..bags import RawMessage
from ..core.config import ScoringConfig, strip_frames
from ..core.geometry import apply_transform
from ..core.markers import course_outline, scoring_markers
from ..core.results import (TimeseriesWriter, format_table, path_rows, run_name, table_rows,
                            with_map_columns, write_json_atomic)
from ..core.scoring import GroundTruth
from ..core.team import (RobotScoring, build_team_results, robot_config, team_run_name,
                         team_score, team_timeseries_rows)
from ..core.tf_gaps import TfGaps, gap_checked
from ..core.tf_rules import invalid_text, repeat_text
from ..errors import SubtScoringError
from ..formats import (canonical_label, format_timeseries_row, read_coded_artifacts,
                       read_fiducials, read_ground_truth, timeseries_header)
from ..offline import provenance
from ..offline.darpa_reports import DarpaReportScoring, bags_span_ns, differences_text
from .live import NO_TRANSFORM, WAIT, LiveReports, Placement, place_point
from .lockstep import NEVER_HOLD_NS, Lockstep, in_window, played_window
from .recording import Recording
from .slam_input import bag_scan_times, bag_scans, dropped_text, slam_input_block
from .tf_delivery import TfDelivery, expected_samples, recording_line

#: The parameters of the run besides `ScoringConfig`'s, with their defaults: scoring_node
#: reads each as ~NAME (doc/nodes.md says what each does).
RUN_DEFAULTS = {
    'alignment_topic': 'frame_aligner/alignment_history',
    'player_node': '',
    'unpause_player': False,
    'wait_for_subscribers': [],
    'exit_when_done': True,
    'settle_time': 1.0,
    'course': '',
    'path_period': 1.0,
    # live reports (~report_artifact, ~reports): the Tunnel Circuit rules by default;
    # live_wait None: the config's tf_wall_timeout
    'live_mode': 'unique',
    'live_report_limit': 40,
    'live_threshold': 5.0,
    'live_wait': None,
    # several robots (~robots): each robot's aligner history topic
    'alignment_topic_pattern': '/{robot}/frame_aligner/alignment_history',
    # record:= (score.launch): the recording this node writes of what it scored
    # (online.recording), closed once all is decided; and the topics it subscribes to
    # only to write them there (a SLAM's own Path)
    'record': '',
    'record_topics': [],
    # the bag(s) being played (their TF tells what should reach this node; the run's
    # `bags`), the playback rate, and the longest wait for TF still arriving after the
    # player ends
    'bag': [],
    # the player's extra arguments (score.launch play_args): -s/-u play a part of the
    # bags, and only that part's TF is waited for and expected
    'play_args': '',
    'rate': 0.0,
    'backlog_wait': 60.0,
    # playback in lockstep with this node (score.launch: rosbag play --rate-control-topic
    # ~progress --rate-control-max-delay ~lockstep_lead): it publishes ~progress so that
    # the player never runs ahead of the TF it has taken
    'lockstep': False,
    'lockstep_lead': 10.0,
    # map_scoring's ~finish service (score.launch map_topic:=): its final numbers are the
    # results' "map" block; '' for none. How long to wait for it (s).
    'map_service': '',
    'map_wait': 300.0,
    # a LiDAR SLAM's input topic and its adapter's ~processed count (score.launch sets
    # both for the LiDAR adapters): the results' "slam_input"; '' for none. How long to
    # wait at the end for the SLAM to take the last scans (s, wall, without progress).
    'slam_scans_topic': '',
    'slam_processed_topic': '',
    # a SLAM without a count (a user's) says what it processed by what it publishes for
    # each scan, stamped as the scan: 'tf' (its TF, e.g. map -> odom) or a topic of
    # messages starting with a Header (nav_msgs/Odometry, a pose)
    'slam_output': '',
    'slam_input_wait': 20.0,
    # what supplies map -> odom_frame, checked for contradictions (the launch's arguments)
    'bag_map': False,
    'odom_only': False,
    'slam': 'none',
}


def run_params(cfg: ScoringConfig, given: dict) -> dict:
    """The run's parameters from `given` (`RUN_DEFAULTS`' names: what the node read; the
    defaults for those missing), typed and checked together with `cfg` (validated too);
    SubtScoringError names the first contradiction. ~bag is the run's `bags`."""
    extra = dict(RUN_DEFAULTS)
    extra.update(given)
    extra['bags'] = extra.pop('bag')
    for name in ('settle_time', 'path_period', 'live_threshold', 'backlog_wait',
                 'lockstep_lead', 'map_wait', 'slam_input_wait'):
        extra[name] = float(extra[name])
    extra['live_wait'] = float(cfg.tf_wall_timeout if extra['live_wait'] is None
                               else extra['live_wait'])
    extra['play_args'] = str(extra['play_args'])
    extra['rate'] = float(extra['rate'] or 0.0) or None
    extra['lockstep'] = bool(extra['lockstep'])
    extra['slam_output'] = str(extra['slam_output'] or '')
    extra['bag_map'], extra['odom_only'] = bool(extra['bag_map']), bool(extra['odom_only'])
    extra['slam'] = str(extra['slam'] or 'none')
    told = bool(extra['slam_processed_topic']) or bool(extra['slam_output'])
    if bool(extra['slam_scans_topic']) != told:
        raise SubtScoringError('slam_scans_topic (the SLAM\'s input topic) goes with '
                               'slam_processed_topic (its processed count) or slam_output '
                               '(what it publishes per scan), got %r, %r and %r'
                               % (extra['slam_scans_topic'], extra['slam_processed_topic'],
                                  extra['slam_output']))
    if extra['slam_processed_topic'] and extra['slam_output']:
        raise SubtScoringError('slam_processed_topic %s and slam_output %s: give one (the '
                               'count when the SLAM has one)' % (extra['slam_processed_topic'],
                                                                 extra['slam_output']))
    if isinstance(extra['bags'], str):
        extra['bags'] = extra['bags'].split()
    if isinstance(extra['record_topics'], str):
        extra['record_topics'] = extra['record_topics'].split()
    # what supplies map -> odom_frame, checked for contradictions (the launch's arguments)
    if extra['bag_map'] and extra['odom_only']:
        raise SubtScoringError('bag_map:=true scores the bag\'s own %s -> %s and odom_only:=true '
                               'stands an identity in for it: choose one'
                               % (cfg.map_frame, cfg.odom_frame))
    if extra['bag_map'] and extra['slam'] != 'none':
        raise SubtScoringError('bag_map:=true scores the bag\'s own %s -> %s: it contradicts '
                               'slam:=%s (a SLAM node supplying it)'
                               % (cfg.map_frame, cfg.odom_frame, extra['slam']))
    if extra['live_mode'] not in ('paper', 'unique'):
        raise SubtScoringError('live_mode: %r is not one of paper, unique' % extra['live_mode'])
    if not isinstance(extra['live_report_limit'], int) or extra['live_report_limit'] < 0:
        raise SubtScoringError('live_report_limit: must be an integer >= 0 (0: no limit), got %r'
                               % (extra['live_report_limit'],))
    if not extra['live_threshold'] > 0:
        raise SubtScoringError('live_threshold: must be > 0 m, got %r' % extra['live_threshold'])
    if extra['course']:
        from ..core.course import DRIFTS
        if extra['course'] not in DRIFTS:
            raise SubtScoringError('course %r has no outline (known: %s)'
                                   % (extra['course'], ', '.join(sorted(DRIFTS))))
    cfg.validate()
    if not extra['lockstep_lead'] > 0.0:
        raise SubtScoringError('lockstep_lead: the bag seconds playback may lead the TF this '
                               'node has taken, > 0, got %r' % extra['lockstep_lead'])
    if extra['unpause_player'] and not extra['player_node']:
        raise SubtScoringError('unpause_player needs player_node (the rosbag play node name)')
    if extra['record_topics'] and not extra['record']:
        raise SubtScoringError('record_topics %s: they are written into the recording, and '
                               'record (its path) is not set'
                               % ' '.join(extra['record_topics']))
    return extra


class RunPorts:
    """What the run needs from outside and gives to it, as plain data. This base is the
    no-op one; `ros.scoring_node.RosPorts` is the graph's, a test gives its own.

    `tf` is the run's TF (`RunTf`'s interface: lookups into a frame, the listener's
    counts, `latest_ns`, `last_new_wall`, `taken`, `jump`), made by `make_tf` once the
    run knows what to do with each sample."""

    def now_ns(self) -> int:
        """ROS time (ns)."""
        raise NotImplementedError

    def wall(self) -> float:
        raise NotImplementedError

    def sleep(self, seconds):
        raise NotImplementedError

    def is_shutdown(self) -> bool:
        return False

    def make_tf(self, cache_time_s, gaps, on_first_repeat, on_first_invalid, record, on_taken):
        raise NotImplementedError

    def log(self, level, text):
        """`level`: 'debug', 'info', 'warn', 'error'."""

    def print(self, text):
        print(text, flush=True)

    def recording_opened(self, recording):
        """The run's recording (`recording.Recording`) is open: what the ports publish
        goes into it too."""

    def open_writer(self, path):
        """The recording's writer (`recording.Recording`'s open_writer)."""
        raise NotImplementedError

    def publish_markers(self, specs, frame_id):
        """`core.markers.MarkerSpec`s in `frame_id` (~markers)."""

    def publish_path(self, robot, samples, frame_id):
        """A robot's path ('' for one robot): [(stamp_ns, position)] in `frame_id`."""

    def publish_progress(self, stamp_ns):
        """The lockstep's ~progress stamp."""

    def publish_status(self, state):
        """~status: the dict `ScoringRun.status_state` gives."""

    def publish_done(self):
        """~done."""

    def graph_waiting(self) -> List[str]:
        """What playback still waits for (listed topics' subscribers, the aligners'
        connections, TF publishers), [] when all is up."""
        return []

    def wait_player(self, service, timeout) -> bool:
        """True once the player's pause service is up, False after `timeout` s."""
        return True

    def unpause_player(self, service):
        pass

    def player_alive(self, node) -> Optional[bool]:
        """False when the player node is not registered; None when that cannot be told
        now (the last verdict stands)."""
        return True

    def final_map(self, service, wait) -> Tuple[Optional[dict], str]:
        """map_scoring's ~finish: (its results block, '') or (None, why not)."""
        return None, 'no map service'

    def read_back(self, path) -> TfGaps:
        """The TF of the recording at `path` (SubtScoringError when it cannot be read)."""
        from ..offline.tf_source import read_bags
        return read_bags([path], strip=()).gaps()


class RobotRun:
    """One robot of the run: its scoring core (`team.RobotScoring`), its TF lookups, its
    time series and its path for rviz."""

    def __init__(self, run, core: RobotScoring, alignment_topic):
        self.run = run
        self.core = core
        self.name = core.name
        self.alignment_topic = alignment_topic
        cfg = core.cfg
        tf = run.tf
        self.lookup_map = tf.lookup(cfg.map_frame)
        self.lookup_reports = gap_checked(self.lookup_map, run.gaps, cfg.map_frame,
                                          cfg.max_tf_gap)
        # the edge rule, tried once a report's TF is given up (tf_rules)
        self.lookup_edge = gap_checked(tf.lookup(cfg.map_frame, at_edge=True),
                                       run.gaps, cfg.map_frame, cfg.max_tf_gap)
        length_lookup = tf.lookup(cfg.length_frame)
        self.lookup_length = lambda stamp_ns: length_lookup(cfg.report_frame, stamp_ns)
        self.length_chain_end = lambda: length_lookup.latest(cfg.report_frame)
        self.timeseries = TimeseriesWriter(cfg.derived_rmse_file())
        self.path_map = []            # (stamp_ns, report frame position in map), for rviz
        self.path_next_ns = None
        self.path_published_wall = 0.0

    @property
    def session(self):
        return self.core.session

    def history(self, steps, total):
        """The aligner's history (its steps, `core.alignment.AlignmentStep`); False when
        it is not taken (a restart after a jump back)."""
        if self.run.tf.jump is not None:
            return False  # the run ended at a jump back: the aligner's restart is not this run's
        if len(steps) < len(self.session.steps):
            # Fewer steps than before: the aligner started over after a jump back in time,
            # possibly before the loop has seen the jump. The run ends at the jump
            # (time_jumped_back), so the first pass's alignment is kept.
            return False
        self.session.set_alignment_steps(steps, total)
        return True

    def sample_path(self, now_ns, wall_now, period_s, darpa_frame):
        """The robot's path for rviz: the report frame in the map frame every
        `period_s` of ROS time, drawn in darpa with the latest alignment."""
        period = int(period_s * 1e9)
        cfg = self.core.cfg
        if now_ns <= 0:
            return
        if self.path_next_ns is None:
            self.path_next_ns = now_ns
        while self.path_next_ns <= now_ns:
            T, _ = self.lookup_map(cfg.report_frame, self.path_next_ns)
            if T is None and now_ns - self.path_next_ns < cfg.tf_timeout * 1e9:
                break
            if T is not None:
                self.path_map.append((self.path_next_ns, T[:3, 3].copy()))
            self.path_next_ns += period
        alignment = self.session.latest_alignment()
        if alignment is not None and self.path_map and wall_now - self.path_published_wall > 1.0:
            self.path_published_wall = wall_now
            self.run.ports.publish_path(
                self.name, [(s, apply_transform(alignment.T_darpa_map, p))
                            for s, p in self.path_map], darpa_frame)

    def path_darpa(self):
        """The results' `path_darpa`: the path rviz shows, [[t, x, y, z], ...]."""
        alignment = self.session.latest_alignment()
        return path_rows(self.path_map, None if alignment is None else alignment.T_darpa_map)


class ScoringRun:
    """The run scoring_node scores (see the module's docstring); `spin()` is its loop."""

    def __init__(self, cfg: ScoringConfig, extra: dict, ports: RunPorts):
        self.cfg, self.extra, self.ports = cfg, extra, ports
        log = ports.log
        self.ground_truth = GroundTruth(read_ground_truth(cfg.ground_truth))
        self.surveyed_fiducials = read_fiducials(cfg.fiducials) if cfg.fiducials else []
        self.darpa = None         # ~reports_topic: the reports given in darpa
        self.darpa_span = None
        self.team = cfg.is_team
        self.finished = False
        # record:=: opened first, so it has everything the subscribers take
        self.recording = self.open_recording(extra['record']) if extra['record'] else None
        self.recording_failure_said = False
        self.map_block = None     # map_scoring's final numbers (map_service), at the end
        self.slam_input = None    # the LiDAR SLAM's scans in and processed, at the end
        self.slam_processed = None
        self.slam_scans = None    # the scans on its input in the played bags, once known
        self.map_placed = None    # map_scoring's messages placed (its ~placed), for ~status
        self.slam_output_said = False
        # reports are not placed across TF gaps wider than max_tf_gap (tf_gaps.py):
        # the listener notes where each transform has samples
        self.gaps = TfGaps()
        if self.team:
            self.run = team_run_name(cfg)
        elif cfg.reports_topic:
            self.run = cfg.run or 'run'
        else:
            self.run = cfg.run or run_name(cfg.artifacts)
        # the robots' scoring cores (their channels need the TF, made below)
        if self.team:
            # one session per robot, each on its own <robot>/map and aligner; the team's
            # row from all of them (subt_scoring.core.team)
            cores = [(RobotScoring(name, robot_config(cfg, name, path), self.ground_truth,
                                   read_coded_artifacts(path)),
                      extra['alignment_topic_pattern'].replace('{robot}', name))
                     for name, path in cfg.robot_artifacts()]
        elif cfg.reports_topic:
            cores = []
            self.darpa = DarpaReportScoring(self.ground_truth, cfg, cfg.reports_topic)
            self.darpa_span = bags_span_ns(extra['bags']) if extra['bags'] else None
        else:
            cores = [(RobotScoring('', cfg, self.ground_truth, read_coded_artifacts(cfg.artifacts)),
                      extra['alignment_topic'])]
        self.channels = []
        # the bag's own TF (read from it when ~bag names it): what should reach this node
        bag_tf = self.bag_tf(extra['bags'] if cores else [], [c.cfg for c, _ in cores])
        # what the player plays of it (play_args -s/-u): what is waited for and expected
        self.window = self.played_window(extra['bags'], extra['play_args']) if bag_tf else None
        schedule = in_window(bag_tf.schedule(), *self.window[:2]) if bag_tf else None
        self.delivery = TfDelivery(expected_samples(schedule) if schedule is not None else None,
                                   extra['rate'], cfg.tf_wall_timeout, extra['backlog_wait'])
        self.lockstep = None
        self.progress_lock = threading.Lock()
        self.progress_sent = (None, 0.0)    # (stamp ns, wall time) last published
        if extra['lockstep']:
            if bag_tf is not None:
                self.lockstep = Lockstep(schedule, extra['lockstep_lead'],
                                         scan_times=self.slam_scan_times(),
                                         slam_tf=extra['slam_output'] == 'tf')
            else:
                log('warn', 'lockstep: the played bag\'s TF is unknown (~bag): ~progress '
                    'never holds the player, and TF may be dropped at high rates')
        del bag_tf
        self.tf = ports.make_tf(cfg.tf_cache_time, self.gaps, self.on_first_repeat,
                                self.on_first_invalid,
                                self.recording.put if self.recording else None,
                                self.tf_taken if self.lockstep else None)
        self.channels = [RobotRun(self, core, topic) for core, topic in cores]
        if self.team:
            self.team_timeseries_path = cfg.derived_rmse_file()
            self.write_team_timeseries(None)
        self.outline = []
        if extra['course']:
            from ..core.course import DRIFTS
            self.outline = course_outline(DRIFTS[extra['course']])
        self.status_lock = threading.Lock()
        self.phase, self.phase_detail = 'starting', 'waiting for the nodes before playback'
        self.status_sent = (None, 0.0)      # (state, wall time) last published
        self.player_seen = False
        self.player_known = True
        self.player_checked_wall = 0.0
        self.player_gone_wall = None
        self.jump_wall = None
        # live reports are decided in service/subscriber threads: one lock for the state
        # the loop and they share (the scorers and the output files)
        self.lock = threading.RLock()
        self.live = LiveReports(self.ground_truth, extra['live_mode'],
                                extra['live_report_limit'], extra['live_threshold'])
        self.write_outputs()
        for c in self.channels:
            log('info', 'scoring %d reports%s of %s against %s (%s mode, %.1f m)'
                % (len(c.session.pending), ' of ' + c.name if c.name else '',
                   c.core.cfg.artifacts, cfg.ground_truth, cfg.mode, cfg.threshold))
        if self.team:
            log('info', 'team of %s: %s mode across the team, %s' % (', '.join(
                c.name for c in self.channels), cfg.team_mode,
                'a budget of %d reports' % cfg.report_limit if cfg.report_limit else 'no budget'))

    # ------------------------------------------------------------------ set-up

    def open_recording(self, path):
        """The run's recording (record:=PATH: recording.Recording, a queue and a writer
        thread, PATH.active until closed); `on_shutdown` closes it too, so an
        interrupted run's recording is whole up to the interruption."""
        recording = Recording(path, self.ports.open_writer, clock=self.ports.now_ns)
        self.ports.recording_opened(recording)
        self.ports.log('info', 'recording what is scored into %s' % path)
        return recording

    def record(self, topic, msg):
        """Put `msg` (as the graph gave it) into the recording at the ROS time now."""
        if self.recording is not None:
            self.recording.put(topic, msg)

    def bag_tf(self, bags, robot_cfgs):
        """The TF the played bags hold after tf_filter's strip rule (a tf_source.BagTf:
        its samples and their record times), read with the offline reader; None when no
        bag is named or it cannot be read."""
        if not bags:
            return None
        from ..offline.tf_source import read_bags
        odom = [c.odom_frame for c in robot_cfgs] if self.team else self.cfg.odom_frame
        try:
            return read_bags(bags, strip=strip_frames(
                'map' if self.team else self.cfg.map_frame, odom, self.extra['bag_map']))
        except SubtScoringError as e:
            self.ports.log('warn', 'cannot read the TF of %s (%s): lost TF will not be detected'
                           % (' '.join(bags), e))
            return None

    def played_window(self, bags, play_args):
        """(start_ns, end_ns or None, loops): what rosbag play with `play_args` plays of
        the bags (lockstep.played_window); the whole bags when that cannot be told."""
        from ..bags import open_bag
        try:
            start = min(open_bag(path, need_tf=None).start_ns for path in bags)
            return played_window(play_args, start)
        except (SubtScoringError, ValueError) as e:
            self.ports.log('warn', 'play_args %r: %s: what the player plays is taken as the '
                           'whole bag' % (play_args, e))
            return None, None, False

    def slam_scan_times(self):
        """The record times of the SLAM's input scans that the player plays (the lockstep
        waits for the SLAM too), or None: no SLAM in the lockstep, or a bag that does not
        say."""
        if not self.extra['slam_scans_topic']:
            return None
        try:
            times = bag_scan_times(self.extra['bags'], self.extra['slam_scans_topic'])
        except SubtScoringError as e:
            times, why = None, str(e)
        else:
            why = 'its bag does not index them'
        if times is None:
            self.ports.log('warn', 'lockstep: the scans of %s are unknown (%s): playback does '
                           'not wait for the SLAM' % (self.extra['slam_scans_topic'], why))
            return None
        start, end, _ = self.window
        times = [t for t in times if (start is None or t >= start) and (end is None or t <= end)]
        self.slam_scans = len(times)
        return times

    # ------------------------------------------------------------------ events

    def on_first_repeat(self, link, stamp):
        self.ports.log('warn', repeat_text(link, None, stamp))

    def on_first_invalid(self, link, stamp, values):
        self.ports.log('warn', invalid_text(link, None, stamp, values))

    def history(self, robot_index, steps, total, topic=None, msg=None):
        """Robot `robot_index`'s aligner history (its `AlignmentStep`s); `msg`, as
        received on `topic`, goes into the recording when taken. Only hands it over:
        decisions happen in the loop."""
        if self.channels[robot_index].history(steps, total) and msg is not None:
            self.record(topic, msg)

    def tf_taken(self, samples):
        """The listener took `samples` ([(child, stamp_ns)], lockstep): publish the
        progress when it has moved a fifth of the lead (the player must hear of it well
        before it would hold)."""
        self.lockstep.received(samples, self.ports.wall())
        if self.finished:
            return          # (the run is over: the player is no longer held, finish())
        if self.extra['slam_output'] == 'tf':
            self.slam_processed = self.lockstep.processed_count
        self.publish_progress_if_moved()

    def slam_processed_count(self, count):
        """The SLAM adapter's ~processed count."""
        self.slam_processed = int(count)
        lockstep = getattr(self, 'lockstep', None)   # (the count may come before it exists)
        if lockstep is not None and not self.finished:
            lockstep.processed(self.slam_processed, self.ports.wall())
            self.publish_progress_if_moved()

    def slam_stamp(self, stamp_ns, type_name='?'):
        """A message the SLAM published for a scan (slam_output): its Header's stamp
        (None: its type has no Header) says which scans it has processed."""
        if stamp_ns is None:
            if not self.slam_output_said:
                self.slam_output_said = True
                self.ports.log('error', 'slam_output %s: its messages (%s) do not start with a '
                               'Header, so they cannot say which scan the SLAM has processed; '
                               'give a count (slam_processed) or slam_output:=tf'
                               % (self.extra['slam_output'], type_name))
            return
        lockstep = getattr(self, 'lockstep', None)
        if lockstep is not None and not self.finished:
            lockstep.processed_stamp(stamp_ns, self.ports.wall())
            self.slam_processed = lockstep.processed_count
            self.publish_progress_if_moved()

    def set_map_placed(self, count):
        self.map_placed = int(count)

    def darpa_report(self, raw: RawMessage):
        """A report given in darpa (~reports_topic, as published: its bytes and the
        publisher's definition of its type), decided at once."""
        with self.lock:
            try:
                result, entry = self.darpa.add_raw(raw)
            except SubtScoringError as e:
                self.ports.log('error', 'a report left out: %s' % e)
                return
            write_text_atomic(self.cfg.derived_rmse_file(), self.darpa.timeseries_text())
            self.write_outputs()
        self.ports.log('info', self.darpa.describe(result, entry))

    def channel_for(self, robot, frame):
        """The robot channel a live report belongs to: its `robot`, else its frame's
        `<robot>/` prefix; None when no robot fits (a darpa point needs none)."""
        if not self.team:
            return self.channels[0]
        for c in self.channels:
            if robot == c.name:
                return c
        for c in self.channels:
            if frame.startswith(c.name + '/'):
                return c
        return None

    def live_report(self, label, stamp_ns, frame, point, robot=''):
        """Decide one live report (service or topic; `stamp_ns` 0: now; `point` (x, y, z)
        in `frame`): place it in darpa, waiting up to `live_wait` wall seconds for its TF
        and its alignment step, then score it. Returns its `live.LiveEntry`."""
        ports = self.ports
        label = canonical_label(label.strip().replace(' ', '_'))
        stamp_ns = stamp_ns or ports.now_ns()
        frame = frame.lstrip('/')
        placement = None
        if not self.ground_truth.has_label(label):
            pass
        elif not frame:
            placement = Placement(NO_TRANSFORM, reason='the point has no frame_id')
        elif self.channel_for(robot, frame) is None and frame != self.cfg.darpa_frame:
            placement = Placement(NO_TRANSFORM, reason='robot %r is none of the team (%s) and '
                                  'frame %s is none of theirs' % (robot, ', '.join(
                                      c.name for c in self.channels), frame))
        else:
            # a darpa point is placed as it is, whoever sent it
            c = self.channel_for(robot, frame) or self.channels[0]
            deadline = ports.wall() + self.extra['live_wait']
            while True:
                expired = ports.wall() >= deadline or ports.is_shutdown()
                placement = place_point(frame, point, stamp_ns, c.session, c.lookup_map,
                                        c.core.cfg.map_frame, self.cfg.darpa_frame, expired)
                if placement.status != WAIT:
                    break
                ports.sleep(0.02)
        with self.lock:
            entry = self.live.add(label, stamp_ns, robot, frame, placement)
            self.write_outputs()
        r = entry.result
        ports.log('info', 'live report %s%s at t=%.6f (%s): %s%s, %s left' % (
            label, ' from ' + robot if robot else '', stamp_ns / 1e9, frame or '-', r.status,
            ', error %.3f m to surveyed #%d' % (r.error, r.gt_index) if r.matched
            else ': ' + (r.reason or ''), self.live.answer(entry)['reports_left']))
        return entry

    def on_shutdown(self):
        """The graph shuts down (SIGINT, or the end): close the recording, said as
        interrupted when the run had not finished."""
        self.close_recording(interrupted=not self.finished)

    # ------------------------------------------------------------------ the lockstep

    def publish_progress_if_moved(self):
        stamp = self.lockstep.progress_ns()
        last = self.progress_sent[0]
        if last is None or stamp - last >= self.lockstep.lead_ns // 5:
            self.publish_progress(stamp)

    def publish_progress(self, stamp_ns):
        with self.progress_lock:
            self.ports.publish_progress(stamp_ns)
            self.progress_sent = (stamp_ns, self.ports.wall())

    def lockstep_tick(self, wall_now):
        """The loop's part of the lockstep: the progress again every 50 ms (a player that
        started after the last one hears it), and the player let go when a sample it waits
        for does not come (Lockstep.check_held)."""
        if self.lockstep is None:
            if wall_now - self.progress_sent[1] >= 0.05:
                self.publish_progress(NEVER_HOLD_NS)
            return
        silent = self.lockstep.slam_silent
        released = self.lockstep.check_held(self.ports.now_ns(), wall_now)
        if released and self.lockstep.slam_silent > silent:
            self.ports.log('warn', 'lockstep: the SLAM has processed nothing for %.0f s while '
                           'playback waited for it (%s of %s scans): playback goes on without it'
                           % (self.lockstep.silence_s, self.slam_processed, self.slam_scans))
        elif released:
            self.ports.log('debug', 'lockstep: playback was held by TF that has not come; '
                           'it goes on')
        if released or wall_now - self.progress_sent[1] >= 0.05:
            self.publish_progress(self.lockstep.progress_ns())

    # ------------------------------------------------------------------ status

    def set_phase(self, phase, detail=''):
        changed = (phase, detail) != (self.phase, self.phase_detail)
        self.phase, self.phase_detail = phase, detail
        self.update_status(self.ports.wall(), force=changed)

    def status_state(self):
        return {'phase': self.phase, 'detail': self.phase_detail,
                'reports_decided': sum(c.session.lines_decided for c in self.channels)
                + (len(self.darpa.entries) if self.darpa is not None else 0),
                'reports_total': sum(c.session.lines for c in self.channels),
                'tf_samples': self.tf.taken, 'slam_processed': self.slam_processed,
                'slam_scans': self.slam_scans, 'map_placed': self.map_placed}

    def update_status(self, wall_now, force=False):
        """Publish ~status when it changed (at most every 0.25 s) and every second."""
        with self.status_lock:
            state = self.status_state()
            last, last_wall = self.status_sent
            if not (force or wall_now - last_wall >= 1.0
                    or (state != last and wall_now - last_wall >= 0.25)):
                return
            self.ports.publish_status(state)
            self.status_sent = (state, wall_now)

    def heartbeat(self):
        """~status once a second, from a thread of the shell's own: the loop blocks in
        the waits at the end (the SLAM's last scans, map_scoring's numbers)."""
        while not self.ports.is_shutdown():
            self.ports.sleep(0.5)
            self.update_status(self.ports.wall())

    # ------------------------------------------------------------------ the player

    def start_player(self):
        """Unpause rosbag play once everything that must see the bag from its start listens.

        At 50x a connection made 0.2 s late misses 10 s of the bag, fiducial sightings
        included, so this waits for what `ports.graph_waiting` lists (the listed topics'
        subscribers, the aligner, this node's own TF connection, the aligner's TF
        publisher), then `settle_time` more for the other nodes' connections to form.
        """
        # (no deadline: on a slow machine the nodes take longer to come up, and starting
        # without one would score another run; what is missing is said every 10 s)
        ports = self.ports
        said = ports.wall()
        while not ports.is_shutdown():
            waiting = ports.graph_waiting()
            if not waiting:
                break
            self.set_phase('starting', 'playback waits for: %s' % ', '.join(waiting))
            if ports.wall() - said > 10.0:
                said = ports.wall()
                ports.log('warn', 'playback waits for these to be up: %s' % ', '.join(waiting))
            ports.sleep(0.1)
        ports.sleep(self.extra['settle_time'])
        service = self.extra['player_node'].rstrip('/') + '/pause_playback'
        self.set_phase('starting', 'waiting for the player (%s)' % service)
        while not ports.is_shutdown():
            if ports.wait_player(service, 10.0):
                break
            ports.log('warn', 'playback waits for the player: %s is not up' % service)
        # the paused player's clock is the bag's start: the run's duration and length
        # count from there, not from this loop's first pass (at 500x, 10 ms later is 5 s)
        start_ns = ports.now_ns()
        if start_ns > 0:
            for c in self.channels:
                c.core.meter.advance(start_ns, c.lookup_length, self.tf.latest_ns)
        ports.unpause_player(service)
        ports.log('info', 'playback started (%s)' % service)

    def player_alive(self):
        """False only when the player node is not registered; a graph that does not
        answer (a loaded machine) leaves the last verdict standing."""
        alive = self.ports.player_alive(self.extra['player_node'])
        if alive is not None:
            self.player_known = alive
        return self.player_known

    def bag_ended(self, wall_now):
        """True a moment after the player has gone (so the last TF and alignment land)
        and TF has stopped arriving: TF still coming after the player (a backlog at a
        rate faster than the graph carries) is waited for (`tf_delivery.TfDelivery`).

        The player is looked for twice a second, not on every pass of the loop.
        """
        if not self.extra['player_node']:
            return False
        if wall_now - self.player_checked_wall >= 0.5:
            self.player_checked_wall = wall_now
            if self.player_alive():
                self.player_seen, self.player_gone_wall = True, None
            elif self.player_gone_wall is None:
                self.player_gone_wall = wall_now
        gone = self.player_gone_wall if self.player_seen else None
        ended = self.delivery.ended(gone, self.tf.last_new_wall, wall_now)
        if (not ended and gone is not None and not self.delivery.backlog_noted
                and self.delivery.backlog_s(self.tf.last_new_wall) > 0.5):
            self.delivery.backlog_noted = True
            self.ports.log('warn', 'the player has ended but TF is still arriving (playback at '
                           '%s is faster than the graph carries it): waiting for the backlog'
                           % ('%gx' % self.extra['rate'] if self.extra['rate'] else 'this rate'))
        if gone is not None and not ended and self.phase == 'playing':
            self.set_phase('backlog', 'the player has ended; waiting for the TF still arriving')
        return ended

    def time_jumped_back(self):
        """True once ROS time has gone back more than 1 s (a looped bag, `rosbag play -l`;
        the listener tells, `TfListener.jump`). The run is then over: scoring a second
        pass on top of the first would mix two runs in one result."""
        jump = self.tf.check_jump()
        if jump is None:
            return False
        self.ports.log('error', 'ROS time jumped back from %.3f to %.3f (the bag looped?): the '
                       'run ends here; the results hold the first pass (reports still waiting '
                       'are decided as at the end of a bag) and the rest of the playback is not '
                       'scored' % (jump[0] / 1e9, jump[1] / 1e9))
        return True

    # ------------------------------------------------------------------ the loop

    def spin(self):
        """The run, from the player's start to `finish()` (at the end, or at shutdown)."""
        if self.extra['unpause_player']:
            self.start_player()
        self.set_phase('playing')
        while not self.ports.is_shutdown():
            if self.tick(self.ports.wall()):
                break
            self.ports.sleep(0.01)
        self.finish()

    def tick(self, wall_now):
        """One pass of the loop; True when the run is over."""
        if self.jump_wall is None and self.time_jumped_back():
            # the pass that ended may still be on its way (TF comes through tf_filter,
            # the clock straight from the player): taken until it stops coming
            self.jump_wall = wall_now
            self.set_phase('backlog', 'the rest of the pass before the jump back')
        if self.extra['lockstep']:
            self.lockstep_tick(wall_now)
        if self.jump_wall is not None:
            ended = self.delivery.ended(self.jump_wall, self.tf.last_new_wall, wall_now)
        else:
            ended = self.bag_ended(wall_now)
        self.step(final=ended)
        self.check_recording_writer()
        self.update_status(wall_now)
        if ended and self.jump_wall is not None:
            return True
        return (all(c.session.done for c in self.channels)
                and (ended or not self.extra['player_node']))

    def step(self, final=False):
        # after a jump back (a looped bag) the run's time stays where the pass ended
        jump = self.tf.jump
        now_ns = jump[0] if jump is not None else self.ports.now_ns()
        wall_now = self.ports.wall()
        tf_now_ns = self.tf.latest_ns  # TF's own time: it may lag the clock
        decided = False
        for c in self.channels:
            c.core.meter.advance(now_ns, c.lookup_length, tf_now_ns)
            if final:
                # the run lasts as long as its odometry: at a high rate the player's last
                # /clock can be seconds of bag short of its last message (it publishes
                # the clock at most every 10 ms of wall time: 5 s at 500x)
                end_ns = c.length_chain_end()
                if end_ns is not None and end_ns > now_ns:
                    c.core.meter.advance(end_ns, c.lookup_length, end_ns)
            c.sample_path(now_ns, wall_now, self.extra['path_period'], self.cfg.darpa_frame)
            decisions = c.session.advance(now_ns, wall_now, c.lookup_reports, final=final,
                                          tf_now_ns=tf_now_ns, edge_lookup=c.lookup_edge,
                                          chain_time=c.lookup_map.latest,
                                          tf_coming=self.slam_pending)
            for d in decisions:
                if d.result is not None:
                    self.log_decision(c, d)
                elif d.reason:
                    self.ports.log('warn', 'fiducial %s%s not placed: %s' % (
                        d.report.label, ' of ' + c.name if c.name else '', d.reason))
                row = c.core.record(d)
                if row is not None:
                    c.timeseries.append(row)
            decided = decided or bool(decisions)
        if decided:
            if self.team:
                self.write_team_timeseries(self.team_score())
            self.write_outputs()

    def slam_pending(self, stamp_ns):
        """True while the SLAM in the lockstep has yet to process the scan after
        `stamp_ns`: a report there waits for it, however slow the SLAM (no wall timeout)."""
        return (self.lockstep is not None and self.lockstep.has_slam
                and self.lockstep.slam_pending(stamp_ns))

    def log_decision(self, c, d):
        r = d.result
        who = c.name + ': ' if c.name else ''
        if r.matched:
            self.ports.log('info', '%s%s at t=%.6f: %s, error %.3f m (2D %.3f m) to surveyed #%d'
                           % (who, r.label, r.stamp_ns / 1e9, r.status, r.error, r.error_2d,
                              r.gt_index))
        else:
            self.ports.log('warn', '%s%s at t=%.6f: %s: %s' % (who, r.label, r.stamp_ns / 1e9,
                                                              r.status, r.reason))

    # ------------------------------------------------------------------ the results

    def team_score(self):
        return team_score([(c.name, c.core.scorer.results) for c in self.channels],
                          self.ground_truth, self.cfg.threshold, self.cfg.team_mode,
                          self.cfg.report_limit, self.cfg.thresholds)

    def write_team_timeseries(self, team):
        """The team's time series, rewritten whole: a report decided late (its robot's TF
        came late) may come before rows already written."""
        rows = team_timeseries_rows(team) if team is not None else []
        write_text_atomic(self.team_timeseries_path, timeseries_header() + '\n' + ''.join(
            format_timeseries_row(r) + '\n' for r in rows))

    def tf_keys(self, final=False):
        """The results' keys on the TF received: `tf_repeated`, `tf_invalid`, and at the
        end `tf_dropped` and `tf_delivery` (null while the run goes on)."""
        repeated, invalid = self.tf.counts(final)
        out = {'tf_repeated': repeated, 'tf_invalid': invalid, 'tf_dropped': None,
               'tf_delivery': None}
        if final:
            out['tf_dropped'], out['tf_delivery'], _ = self.delivery.report(
                self.gaps, self.tf.last_new_wall)
            out['tf_delivery']['lockstep'] = (self.lockstep.summary() if self.lockstep
                                              else None)
        return out

    def results(self):
        tf = self.tf_keys(final=self.finished)
        if self.team:
            results = build_team_results(self.run, [c.core for c in self.channels],
                                         self.cfg.threshold, self.cfg.team_mode,
                                         self.cfg.report_limit, self.cfg.thresholds, tf=tf)
            for c in self.channels:
                results['robots'][c.name]['path_darpa'] = c.path_darpa()
        elif self.darpa is not None:
            # the run's duration: the played bag's span (~bag), else its reports'
            first, last = self.darpa_span or self.darpa.stamps_span_ns()
            results = self.darpa.results(self.run, (last - first) / 1e9, tf=tf)
        else:
            results = self.channels[0].core.results(self.run, tf=tf)
            results['path_darpa'] = self.channels[0].path_darpa()
        if self.map_block is not None:
            results['map'] = self.map_block
        if self.slam_input is not None:
            results['slam_input'] = self.slam_input
        results['provenance'] = provenance.of_run(self.cfg, results)
        return self.live.add_to_results(results)

    def markers(self):
        """One robot: its reports; a team: each robot's reports under its name, with the
        team's verdict (a second report of an artifact already found is red)."""
        specs = []
        team = self.team_score() if self.team else None
        if self.darpa is not None:
            specs += scoring_markers(self.ground_truth, [], self.darpa.scorer.results)
        for i, c in enumerate(self.channels):
            alignment = c.session.latest_alignment()
            results = team.results_of(c.name) if team is not None else c.core.scorer.results
            specs += scoring_markers(self.ground_truth, self.surveyed_fiducials, results,
                                     c.session.fiducials_map,
                                     None if alignment is None else alignment.T_darpa_map,
                                     robot=c.name, surveyed=i == 0)
        return specs

    def write_outputs(self):
        with self.lock:
            write_json_atomic(self.cfg.results, self.results())
            specs = self.markers()
            specs += self.live.markers()
            self.ports.publish_markers(self.outline + specs, self.cfg.darpa_frame)

    # ------------------------------------------------------------------ the end

    def finish(self):
        ports = self.ports
        for c in self.channels:
            if c.core.meter.length_m is None:
                ports.log('warn', '%srun length unknown: %s' % (
                    c.name + ': ' if c.name else '', c.core.meter.length_reason))
        repeated, invalid = self.tf.counts(final=True)
        for link, count in repeated.items():
            ports.log('warn', repeat_text(link, count))
        for link, count in invalid.items():
            ports.log('warn', invalid_text(link, count))
        dropped, _, line = self.delivery.report(self.gaps, self.tf.last_new_wall)
        if line:
            ports.log('error', line)
        if self.extra['map_service']:
            self.map_block = self.final_map()
        if self.extra['slam_scans_topic']:
            self.slam_input = self.final_slam_input()
        self.finished = True
        self.phase, self.phase_detail = 'done', ''
        if self.extra['lockstep']:
            self.publish_progress(NEVER_HOLD_NS)   # a player still going is not held
        self.write_outputs()
        results = self.results()
        table = format_table(with_map_columns([(results, table_rows(results, self.cfg.algorithm))]))
        ports.print('\nTable I (%s): results in %s\n%s\n' % (self.run, self.cfg.results, table))
        for line in differences_text(results) if self.darpa is not None else ():
            ports.print(line)   # (reports given in darpa: ours beside DARPA's)
        if self.recording is not None:
            self.close_recording()
        ports.publish_done()
        self.update_status(ports.wall(), force=True)

    def final_map(self):
        """map_scoring's final numbers (its ~finish: every map message taken, the newest
        alignment), or None, said, when it cannot give them."""
        service = self.extra['map_service']
        self.set_phase('map', 'waiting for the map\'s numbers (%s)' % service)
        block, why = self.ports.final_map(service, self.extra['map_wait'])
        if block is None:
            self.ports.log('error', 'no map numbers in the results: %s' % why)
        return block

    def final_slam_input(self):
        """The "slam_input" block: the bags' scans on the SLAM's input topic and the count
        the SLAM processed, once it has caught up (or stopped progressing)."""
        ports = self.ports
        topic = self.extra['slam_scans_topic']
        try:
            # (the scans the player played, when known: play_args -u plays a part)
            scans = (self.slam_scans if self.slam_scans is not None else
                     bag_scans(self.extra['bags'], topic) if self.extra['bags'] else None)
        except SubtScoringError as e:
            ports.log('error', 'slam_input: cannot count the scans of %s: %s'
                      % (' '.join(self.extra['bags']), e))
            scans = None
        if scans is not None:
            self.slam_scans = scans
        self.set_phase('slam', 'waiting for the SLAM to process the last scans of %s' % topic)
        last, since = self.slam_processed, ports.wall()
        while not ports.is_shutdown() and ports.wall() - since < self.extra['slam_input_wait']:
            if scans is not None and self.slam_processed is not None and self.slam_processed >= scans:
                break
            ports.sleep(0.1)
            if self.slam_processed != last:
                last, since = self.slam_processed, ports.wall()
        block = slam_input_block(topic, scans, self.slam_processed)
        line = dropped_text(block, self.extra['slam_processed_topic'].rsplit('/', 1)[0]
                            or 'the SLAM')
        if line:
            ports.log('warn', line)
        return block

    def check_recording_writer(self):
        """Say at once, not only at the end, when the recording's writer failed (a full
        disk): the scoring goes on, the recording stays PATH.active."""
        if (self.recording is not None and self.recording.error is not None
                and not self.recording_failure_said):
            self.recording_failure_said = True
            self.ports.log('error', 'the recording %s stopped (%s): the scoring goes on, the '
                           'results file is whole, the recording will not be'
                           % (self.recording.active_path, self.recording.error))

    def close_recording(self, interrupted=False, stall_s=120.0):
        """Write what is still queued, close the recording and rename it from .active,
        so it is whole when `done` says so; then read it back (`check_recording`).
        `interrupted`: at a shutdown before the end, said as such (it holds the run up
        to there, as the results file does)."""
        recording, ports = self.recording, self.ports
        if recording is None or recording.closed:
            return
        pending = recording.pending()
        started = ports.wall()
        recording.close(stall_s)
        if recording.error is not None:
            ports.log('error', 'the recording is incomplete: %s' % recording.summary())
            return
        ports.log('info', 'recorded the run in %s (closed in %.1f s, %d messages were queued): '
                  'rescore it with subt_score score --bag BAG --slam-bag %s'
                  % (recording.summary(), ports.wall() - started, pending, recording.path))
        if interrupted:
            ports.log('warn', 'the run was interrupted: %s holds it up to the interruption, as '
                      'the results do' % recording.path)
        else:
            self.check_recording(recording.path)

    def check_recording(self, path):
        """Say so when the recording lacks TF this node took (tf_delivery): the proof
        that it holds what was scored (it never fires unless the writer is broken)."""
        try:
            recorded = self.ports.read_back(path)
        except SubtScoringError as e:
            self.ports.log('error', 'cannot read back the recording %s: %s' % (path, e))
            return
        line = recording_line(self.gaps, recorded, path, self.extra['rate'])
        if line:
            self.ports.log('error', line)
