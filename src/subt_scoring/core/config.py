"""The scoring configuration, validated as a whole before anything runs.

The node reads its ROS parameters into a `ScoringConfig` and the offline command
its arguments; both call `validate()`, which raises ConfigError naming every
problem at once.
"""

import dataclasses
import os
import re
from dataclasses import dataclass, field
from typing import List

from ..errors import ConfigError
from .scoring import MODES, Scorer


def frame_problem(name, frame):
    """Why `frame` cannot be a tf2 frame id, or None. tf2 refuses an empty id and one
    starting with '/' only at lookup time, printing a line per lookup; whitespace and
    control characters make ids no one can type back."""
    if not isinstance(frame, str) or not frame:
        return '%s: a frame id is required, got %r' % (name, frame)
    if frame.startswith('/'):
        return '%s: %r: tf2 frame ids cannot start with /' % (name, frame)
    if any(c.isspace() or not c.isprintable() for c in frame):
        return '%s: %r: a frame id has no whitespace or control characters' % (name, frame)
    return None


@dataclass
class ScoringConfig:
    ground_truth: str = ''            # label x y z, darpa frame
    fiducials: str = ''               # fiducial_<id> x y z, darpa frame
    artifacts: str = ''               # coded artifacts, 12 columns
    results: str = ''                 # results JSON written after every report
    rmse_file: str = ''               # time series; '' = results path with .rmse.txt
    run: str = ''                     # run name; '' = from the artifacts file name
    algorithm: str = 'SLAM'           # Table I's Algorithm column
    map_frame: str = 'map'
    darpa_frame: str = 'darpa'
    # the robot's own frames (any robot's: `odom`, `base_link`): odometry and body
    odom_frame: str = 'chinook/odom'      # odometry: odom_only's identity map -> odom_frame
    base_frame: str = 'chinook/base'      # body: its travelled distance is the run length
    report_frame: str = ''                # whose travelled distance is the run length ('': base_frame)
    length_frame: str = ''                # frame the distance is measured in ('': odom_frame)
    length_sample_period: float = 0.1     # s of ROS time between length samples
    threshold: float = 5.0            # m
    thresholds: List[float] = field(default_factory=list)  # extra thresholds counted beside it, m
    mode: str = 'paper'               # paper | unique
    report_limit: int = 0             # report budget (40 in the Tunnel Circuit); 0: none
    use_optical_frame_report: bool = False
    tf_timeout: float = 5.0           # ROS s past a stamp before giving up on TF
    tf_wall_timeout: float = 2.0      # and wall s since it fell due
    tf_cache_time: float = 7200.0     # s of TF history kept (lookups are at report stamps)
    max_tf_gap: float = 2.0           # s: a report whose TF samples around it are further
                                      # apart is not interpolated across (0: no check)
    # several robots in one run (see subt_scoring.core.team): two or more `NAME` or
    # `NAME:ARTIFACTS` (a list or one whitespace-separated string); `NAME` alone takes its
    # coded artifacts from `artifacts_pattern` with {robot} replaced by the name
    robots: List[str] = field(default_factory=list)
    artifacts_pattern: str = ''
    team_mode: str = 'unique'         # the team row's mode (DARPA: each artifact once)
    # SubT Challenge data: artifact reports already in darpa, DARPA's scoring message
    # (subt_scoring.offline.darpa_reports), on this topic instead of coded artifacts: no
    # fiducials, no aligner ('': coded artifacts)
    reports_topic: str = ''
    problems: List[str] = field(default_factory=list, repr=False)

    def __post_init__(self):
        self.report_frame = self.report_frame or self.base_frame
        self.length_frame = self.length_frame or self.odom_frame

    @classmethod
    def defaults(cls):
        """{field: its declared default} (`report_frame` and `length_frame` are '':
        they follow `base_frame` and `odom_frame` unless set)."""
        out = {}
        for f in dataclasses.fields(cls):
            if f.name != 'problems':
                out[f.name] = f.default_factory() if f.default_factory is not dataclasses.MISSING \
                    else f.default
        return out

    def derived_rmse_file(self):
        if self.rmse_file:
            return self.rmse_file
        base = self.results[:-5] if self.results.endswith('.json') else self.results
        return base + '.rmse.txt'

    def scorer(self, ground_truth):
        """A Scorer with this configuration's threshold(s), mode and report budget."""
        return Scorer(ground_truth, self.threshold, self.mode, self.report_limit, self.thresholds)

    @property
    def is_team(self):
        return bool(robot_names(self.robots))

    def robot_artifacts(self):
        """[(robot name, coded-artifacts path)] of a team run, in the given order."""
        out = []
        for spec in split_robots(self.robots):
            name, sep, path = spec.partition(':')
            if not sep:
                path = self.artifacts_pattern.replace('{robot}', name) if self.artifacts_pattern else ''
            out.append((name, path))
        return out

    def validate(self, given_reports=None):
        """Raise ConfigError listing every contradiction or missing input.
        `given_reports` (default: a `reports_topic` is set): the reports are given in
        darpa, so only the ground truth is needed."""
        problems = []
        given = bool(self.reports_topic) if given_reports is None else given_reports
        files = ('ground_truth', 'fiducials') if self.is_team else ('ground_truth', 'fiducials',
                                                                     'artifacts')
        if given:
            files = ('ground_truth',)
            if self.is_team or self.artifacts:
                problems.append('reports_topic: the reports are given in darpa (SubT Challenge '
                                'data), so no coded artifacts (artifacts, robots) go with them')
        elif self.is_team:
            problems += self._team_problems()
        for name in files:
            path = getattr(self, name)
            if not path:
                problems.append('%s: a file is required' % name)
            elif not os.path.isfile(path):
                problems.append('%s: no such file (the %s file)' % (path, name))
        if not self.results:
            problems.append('results: an output path is required')
        if self.mode not in MODES:
            problems.append('mode: %r is not one of %s' % (self.mode, ', '.join(MODES)))
        if not self.threshold > 0:
            problems.append('threshold: must be > 0 m, got %r' % self.threshold)
        if not all(isinstance(t, (int, float)) and t > 0 for t in self.thresholds):
            problems.append('thresholds: must be numbers > 0 m, got %r' % (self.thresholds,))
        if not isinstance(self.report_limit, int) or self.report_limit < 0:
            problems.append('report_limit: must be an integer >= 0 (0: no limit), got %r'
                            % (self.report_limit,))
        for name in ('tf_timeout', 'tf_wall_timeout', 'length_sample_period', 'tf_cache_time'):
            if not getattr(self, name) > 0:
                problems.append('%s: must be > 0, got %r' % (name, getattr(self, name)))
        if not (isinstance(self.max_tf_gap, (int, float)) and self.max_tf_gap >= 0):
            problems.append('max_tf_gap: must be >= 0 s (0: no check), got %r' % (self.max_tf_gap,))
        for name in ('map_frame', 'darpa_frame', 'odom_frame', 'base_frame', 'report_frame',
                     'length_frame'):
            problem = frame_problem(name, getattr(self, name))
            if problem:
                problems.append(problem)
        if self.map_frame == self.darpa_frame:
            problems.append('map_frame and darpa_frame are both %r' % self.map_frame)
        if self.map_frame == self.odom_frame:
            problems.append('map_frame and odom_frame are both %r (the map frame is the one '
                            'aligned to darpa, above the odometry)' % self.map_frame)
        if problems:
            raise ConfigError('invalid scoring configuration: ' + '; '.join(problems))
        return self

    def _team_problems(self):
        problems = []
        robots = self.robot_artifacts()
        names = [n for n, _ in robots]
        if len(robots) < 2:
            problems.append('robots: a team needs two or more robots, got %r (one robot: '
                            'give robot and artifacts instead)' % (self.robots,))
        for name, path in robots:
            if not _ROBOT_NAME.match(name):
                problems.append('robots: %r is not a robot name (a frame prefix: letters, '
                                'digits, _)' % name)
            elif names.count(name) > 1:
                problems.append('robots: %s is given more than once' % name)
            elif not path:
                problems.append('robots: %s has no coded-artifacts file (give %s:PATH or '
                                'artifacts_pattern with {robot})' % (name, name))
            elif not os.path.isfile(path):
                problems.append('%s: no such file (the coded artifacts of robot %s)'
                                % (path, name))
        if self.team_mode not in MODES:
            problems.append('team_mode: %r is not one of %s' % (self.team_mode, ', '.join(MODES)))
        if self.artifacts:
            problems.append('artifacts: a team run takes one coded-artifacts file per robot '
                            '(robots NAME:PATH), not artifacts %r' % self.artifacts)
        return sorted(set(problems), key=problems.index)


_ROBOT_NAME = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*$')


def default_strip_frames(map_frame='map', odom_frames='chinook/odom'):
    """The frames whose transforms are stripped from a recorded run's TF (by tf_filter
    online, by the offline reader from `--bag` bags): the map frame, whose transform the
    system under test supplies, and for each robot's odometry frame `<prefix>/odom` the
    robot's own `<prefix>/map` (the SubT bags' recording team's map). A robot with
    unprefixed frames (`odom`) strips the map frame only. `odom_frames`: one frame or a
    list (a team). With `bag_map` (the bag's own map is the system under test) nothing
    is stripped: see `strip_frames`."""
    frames = [map_frame]
    for odom in [odom_frames] if isinstance(odom_frames, str) else odom_frames:
        prefix = odom.rpartition('/')[0]
        if prefix and prefix + '/map' not in frames:
            frames.append(prefix + '/map')
    return frames


def strip_frames(map_frame, odom_frames, bag_map=False):
    """`default_strip_frames`, or none with `bag_map`."""
    return [] if bag_map else default_strip_frames(map_frame, odom_frames)


def split_robots(robots):
    """The robot specs of a `robots` parameter: a list, or one whitespace-separated string."""
    if isinstance(robots, str):
        return robots.split()
    out = []
    for item in robots or ():
        out += str(item).split()
    return out


def robot_names(robots):
    """The robot names of a `robots` parameter (`NAME` or `NAME:ARTIFACTS` each)."""
    return [spec.partition(':')[0] for spec in split_robots(robots)]
