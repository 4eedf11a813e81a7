"""The map_scoring node's run with no ROS: events in, actions out.

The node (scripts/map_scoring) reads its parameters with `map_params`, builds a `MapRun`
and forwards to it what ROS gives: a map message as plain data (`MapMessage`: frame,
stamp, a decoder of its points), the aligner's newest alignment (`alignment`), and the
calls of its two threads: `place_next` (the placer: messages in arrival order, each once
its TF at its stamp is there) and `compare` (the comparer: the newest map state with the
newest alignment, `maps.live.LiveMap`), and `finish` at ~finish. TF comes through a
lookup object the node makes (`tf(frame, stamp_ns) -> (4x4 or None, why)` and
`tf.latest(frame)`: the newest stamp of the chain map <- frame, or None; the shape of
`ros.ros_conversions.TfLookup`), the clocks through two callables (ROS time in ns, wall
time in s). Every call returns actions: `Publish(topic, data)` for the node's
publishers (`placed`: the count; `metrics`: the keyword arguments of
`ros_conversions.map_metrics_message`; `ground_truth`, `inliers`, `outliers`: those of
`cloud_message`) and `Log(level, text)`.

A message whose TF has not come is waited for while its chain map <- frame advances: it
is left out once ROS time is ~tf_timeout past its stamp and the chain has got nothing
newer for ~tf_wall_timeout wall s, or five times the longest quiet stretch seen on that
chain when that is longer (core.patience.Patience).
"""

import json
import math
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Any, Callable, List

import numpy as np

from ..core.cloud import Cloud
from ..core.patience import Patience
from ..errors import SubtScoringError
from .cloud_io import read_point_cloud, write_point_cloud
from .evaluation import (DEFAULT_TOLERANCE, DEFAULT_VOXEL, MapOptions, comparison_top_view,
                         map_block)
from .live import AS_IT_IS, LEFT_OUT, LiveMap, placement
from .metrics import GroundTruthIndex, voxel_filter
from .sources import apply


@dataclass(frozen=True)
class MapMessage:
    """A PointCloud2 as the core sees it: `decode()` gives its finite x, y, z (N x 3, in
    `frame`) or raises SubtScoringError for a layout it cannot read."""
    frame: str
    stamp_ns: int
    decode: Callable[[], np.ndarray]


@dataclass(frozen=True)
class Publish:
    topic: str
    data: Any


@dataclass(frozen=True)
class Log:
    level: str    # debug, info, warn, err, fatal (rospy.log<level>)
    text: str


@dataclass
class FinishResult:
    """~finish's response: `metrics` the map_metrics_message arguments (ok only)."""
    ok: bool
    message: str = ''
    metrics: Any = None
    results_json: str = ''


#: (name, default) of every parameter; the comments are doc/nodes.md's
PARAMETERS = (
    ('ground_truth_cloud', ''), ('map_topic', ''), ('last', False),
    ('tolerance', DEFAULT_TOLERANCE), ('voxel', DEFAULT_VOXEL), ('crop', ''),
    ('map_frame', 'map'), ('darpa_frame', 'darpa'),
    ('alignment_topic', 'frame_aligner/alignment_history'),
    # a message's TF is given up on once ROS time is tf_timeout past its stamp and its
    # chain has got nothing newer for tf_wall_timeout wall s (a lagging SLAM is waited for)
    ('tf_timeout', 5.0), ('tf_wall_timeout', 5.0),
    # wall s at least between two comparisons (0: back to back), and the comparing
    # thread's niceness (it yields the CPU to the SLAM and the scoring it measures)
    ('min_period', 0.0), ('niceness', 10),
    # the clouds for rviz: a voxel (m) they are thinned to (0: every point)
    ('display_voxel', 0.2),
    # the final map in darpa, written at ~finish (PCD or PLY; '': not written)
    ('export', ''),
)


def map_params(get):
    """Every parameter, `get(name, default)` each (the node: rospy's ~name), validated
    together; SubtScoringError naming every problem."""
    raw = {name: get(name, default) for name, default in PARAMETERS}
    crop = raw['crop']
    if isinstance(crop, str):
        crop = [float(v) for v in crop.replace(',', ' ').split()] if crop.strip() else None
    p = dict(raw, crop=crop, last=bool(raw['last']), niceness=int(raw['niceness']))
    for name in ('tolerance', 'voxel', 'tf_timeout', 'tf_wall_timeout', 'min_period',
                 'display_voxel'):
        p[name] = float(raw[name])
    if not p['map_topic']:
        raise SubtScoringError('~map_topic: the sensor_msgs/PointCloud2 topic of the map (or of '
                               'the scans) is required')
    opts = MapOptions(ground_truth_cloud=p['ground_truth_cloud'], cloud_bags=['(live)'],
                      cloud_topic=p['map_topic'], last=p['last'], tolerance=p['tolerance'],
                      voxel=p['voxel'], crop=p['crop'])
    problems = [q.replace('--ground-truth-cloud', '~ground_truth_cloud')
                 .replace('--tolerance', '~tolerance').replace('--voxel', '~voxel')
                 .replace('--crop', '~crop') for q in opts.problems()]
    for name in ('tf_timeout', 'tf_wall_timeout', 'min_period', 'display_voxel'):
        if not (math.isfinite(p[name]) and p[name] >= 0):
            problems.append('~%s: a number >= 0, got %r' % (name, p[name]))
    if problems:
        raise SubtScoringError('; '.join(problems))
    return p


class MapRun:
    """The live map scorer's run. `p`: `map_params`; `tf`: the lookup into ~map_frame
    (see the module's docstring); `ros_now_ns`, `wall`: the clocks. `start()` gives the
    first actions (the surveyed cloud for rviz, the index's log lines)."""

    def __init__(self, p, tf, ros_now_ns: Callable[[], int], wall: Callable[[], float] = time.time):
        self.p = p
        self.tf = tf
        self.ros_now_ns = ros_now_ns
        self.wall = wall
        self.index = None
        self.live = None
        self.pending = deque()          # map messages waiting for their TF, in arrival order
        self.skipped_causes = {}        # cause -> messages left out
        # frame -> [latest TF of map <- frame, wall time it came, Patience of the chain]
        self.chain_progress = {}
        self.busy_said = False
        self._lock = threading.Lock()

    def start(self) -> List:
        p, out = self.p, []
        gt = read_point_cloud(p['ground_truth_cloud'])
        if gt.dropped:
            out.append(Log('warn', '%s: %d points with a NaN or infinite coordinate left out'
                           % (p['ground_truth_cloud'], gt.dropped)))
        t0 = self.wall()
        self.index = GroundTruthIndex(gt.points, p['voxel'], p['crop'])
        out.append(Log('info', 'map_scoring: %d ground-truth points (%s, %g m voxels) indexed '
                       'in %.1f s' % (len(self.index.points), p['ground_truth_cloud'], p['voxel'],
                                      self.wall() - t0)))
        source = '%s (%s)' % (p['map_topic'], 'last message' if p['last'] else 'accumulated')
        self.live = LiveMap(self.index, p['tolerance'], p['voxel'], p['last'], source,
                            given=not p['alignment_topic'])
        out.append(Publish('ground_truth', dict(points=self.thin(self.index.points),
                                                frame_id=p['darpa_frame'])))
        return out

    def thin(self, points):
        return voxel_filter(points, self.p['display_voxel']) if self.p['display_voxel'] else points

    # ---------------------------------------------------------------- events
    def received(self, msg: MapMessage):
        """A map message (any thread): placed in arrival order by `place_next`."""
        with self._lock:
            self.pending.append(msg)

    def alignment(self, T_darpa_map, final):
        """The aligner's newest alignment (4x4); `final`: it has processed every fiducial
        line of the run."""
        self.live.set_alignment(T_darpa_map, final=final)

    @property
    def waiting(self):
        with self._lock:
            return len(self.pending)

    # ---------------------------------------------------------------- placing, in order
    def skip(self, cause, out):
        n = self.skipped_causes.get(cause, 0)
        self.skipped_causes[cause] = n + 1
        if n == 0:  # per cause, not per message
            out.append(Log('warn', 'map_scoring: a map message left out: %s (further ones for '
                           'the same cause are counted, not printed)' % cause))

    def tf_stopped(self, frame, stamp_ns):
        """True once a message's TF is given up on: ROS time is ~tf_timeout past its stamp
        and the chain map <- frame has got nothing newer for ~tf_wall_timeout of wall time,
        or for five times the longest quiet stretch seen on that chain when that is longer
        (core.patience.Patience: on a loaded machine a SLAM can be starved for seconds).
        A SLAM lagging the bag (its TF still coming, however late) is waited for, as the
        scoring node waits for it: a map does not depend on how fast the SLAM kept up."""
        if (self.ros_now_ns() - stamp_ns) / 1e9 <= self.p['tf_timeout']:
            return False
        latest = self.tf.latest(frame)
        now = self.wall()
        seen = self.chain_progress.get(frame)
        if seen is None:
            seen = self.chain_progress[frame] = [latest, now,
                                                 Patience(self.p['tf_wall_timeout'])]
        if seen[0] != latest:
            seen[0], seen[1] = latest, now
            seen[2].arrived(now)
            return False
        return seen[2].exhausted(seen[1], now)

    def place_one(self, msg: MapMessage, final, out):
        """True when `msg` was decided (gathered or left out); False: wait for its TF."""
        p = self.p
        frame = msg.frame.lstrip('/')
        how, why = placement(frame, p['map_frame'], p['darpa_frame'], bool(p['alignment_topic']))
        if how == LEFT_OUT:
            self.skip(why, out)
            return True
        T = None  # a message in darpa is taken as it is
        if how != AS_IT_IS:
            T, error = self.tf(frame, msg.stamp_ns)
            if T is None:
                if final or self.tf_stopped(frame, msg.stamp_ns):
                    self.skip('no transform from %s to %s at its stamp%s' % (
                        frame, p['map_frame'], ' by the end of the run' if final else
                        ', its TF stopped coming (~tf_timeout %g s past the stamp, nothing newer '
                        'for ~tf_wall_timeout %g s)' % (p['tf_timeout'], p['tf_wall_timeout'])),
                        out)
                    out.append(Log('debug', 'map message at %.3f: %s' % (msg.stamp_ns / 1e9,
                                                                         error)))
                    return True
                return False
        try:
            points = msg.decode()
        except SubtScoringError as e:
            self.skip(str(e).split(' at t=')[0] + ': ' + str(e).split(': expected ', 1)[-1], out)
            return True
        self.live.add(points if T is None else apply(T, points), msg.stamp_ns,
                      in_darpa=T is None)
        out.append(Publish('placed', self.live.updates))
        return True

    def place_next(self, final=False):
        """(what happened: 'idle' nothing waits, 'placed' the oldest message was decided,
        'waiting' its TF is not there yet; actions). `final`: the run is over, what has no
        TF is left out."""
        out = []
        with self._lock:
            if not self.pending:
                return 'idle', out
            msg = self.pending[0]
        if not self.place_one(msg, final, out):
            return 'waiting', out
        with self._lock:
            self.pending.popleft()
        return 'placed', out

    # ---------------------------------------------------------------- comparing
    @property
    def due(self):
        return self.live.due

    def publications(self, comparison, out):
        m = comparison.metrics
        updates, scored, skipped = self.live.counts()
        frame, stamp = self.p['darpa_frame'], self.live.newest_ns
        out.append(Publish('metrics', dict(metrics=m, frame_id=frame, stamp_ns=stamp,
                                           updates=updates, scored=scored, skipped=skipped)))
        tol, d = self.p['tolerance'], comparison.map_distances
        for topic, points in (('inliers', comparison.map_points[d <= tol]),
                              ('outliers', comparison.map_points[d > tol])):
            out.append(Publish(topic, dict(points=self.thin(points), frame_id=frame,
                                           stamp_ns=stamp)))
        if skipped and not self.busy_said:
            self.busy_said = True
            out.append(Log('warn', 'map_scoring: comparisons cannot keep up with the map: newer '
                           'map states replace the ones not yet compared (~metrics counts them; '
                           'the final numbers use every message)'))

    def compare(self, publish=lambda: True):
        """Compare the newest state (when due); its publications, unless `publish()` says
        no by the time it is done (the run is finishing)."""
        out = []
        comparison = self.live.compare()
        if comparison is not None and publish():
            self.publications(comparison, out)
        return out

    def finish(self):
        """(FinishResult, actions): every message received placed (what has no TF left
        out), the newest alignment final, the map compared, the results' "map" block. Call
        it once the placer has stopped."""
        out = []
        while True:
            state, actions = self.place_next(final=True)
            out += actions
            if state == 'idle':
                break
        self.live.finish()  # the run is over: the newest alignment is final
        comparison = self.live.compare()
        if comparison is None:
            message = 'no map scored: %s' % ('no alignment to darpa from frame_aligner'
                                             if self.live.T_darpa_map is None else
                                             'no map message was placed')
            out.append(Log('err', 'map_scoring: %s' % message))
            return FinishResult(False, message), out
        self.publications(comparison, out)
        p = self.p
        updates, scored, skipped = self.live.counts()
        metrics = dict(metrics=comparison.metrics, frame_id=p['darpa_frame'],
                       stamp_ns=self.live.newest_ns, updates=updates, scored=scored,
                       skipped=skipped)
        block = map_block(comparison.metrics, p['ground_truth_cloud'],
                          updates + sum(self.skipped_causes.values()), updates,
                          ['%d clouds left out: %s' % (n, c)
                           for c, n in self.skipped_causes.items()],
                          self.live.alignment_given, comparisons=scored, skipped_states=skipped,
                          top_view=comparison_top_view(comparison, self.index.points))
        if self.live.thinned:
            block['thinned'] = ('more than %d points came before the alignment was final: they '
                                'were thinned in the map frame first' % self.live.keep_limit)
        if p['export']:
            try:
                write_point_cloud(p['export'], Cloud(comparison.map_points, p['darpa_frame']))
                block['export'] = p['export']
            except (SubtScoringError, OSError) as e:
                out.append(Log('err', 'map_scoring: cannot write %s: %s' % (p['export'], e)))
        m = comparison.metrics
        out.append(Log('info', 'map_scoring: coverage %.1f %%, deviation %s at %g m (%d map '
                       'points)' % (m.coverage or 0.0, '-' if m.deviation is None else
                                    '%.1f %%' % m.deviation, m.tolerance_m, m.points)))
        return FinishResult(True, '', metrics, json.dumps(block)), out
