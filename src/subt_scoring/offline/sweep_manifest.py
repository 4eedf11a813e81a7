"""The manifest of a sweep (`subt_score sweep MANIFEST.yaml`): runs x systems.

```
playback: true                   # false: no cell is played (odom_only is scored offline
                                 # from the run's bag); default true
runs:                            # every run: a bag played in real time (at `rate`)
  - bag: ../artifacts/sr_lidar.bag   # paths relative to the manifest's directory
    name: sr_lidar               # default: the bag's name
    course: sr                   # sr | ex | alpha | beta (default sr)
    config: B                    # A | B | 1 | 2 (default B)
    artifacts: ...               # default: <bag>.artifacts beside the bag
    ground_truth: ...            # default: the package's gt_<course>_<config>.txt
    fiducials: ...               # default: the package's fiducials_<course>.txt
    rate: 3                      # rosbag play -r (default 1)
    args: {play_args: -u 60}     # more score.launch arguments
    map: {topic: /chinook/ouster/points}  # score every system's map on this run (as below)
systems:                         # every system: a row of Table I on every run it takes
  - name: KISS-ICP               # Table I's Algorithm column
    system: kiss_icp             # odom_only | replay | kiss_icp | genz_icp | kiss_slam | launch
    params: {voxel_size: 0.5}    # the adapter's parameters (lidar_odometry.<System>.PARAMETERS)
    runs: [sr_lidar]             # the runs it takes (default: all)
    args: {yaw_only: true}       # more score.launch arguments
  - name: My SLAM
    system: launch
    launch: my_slam.launch       # your launch file, started beside score.launch
    launch_args: {config: x}     # its arguments
    wait_for: [/chinook/ouster/points]  # topics it subscribes to: playback waits for them
    record_topics: [/my_slam/path]      # more topics to record (its Path)
    map:                         # score its map on every run it takes (map_scoring: Table I's
                                 # Coverage and Deviation); it wins over a run's map:
      topic: /chinook/ouster/points  # a PointCloud2 map topic, or the scans (placed by TF)
      last: false                # each message is the whole map (default false: accumulate)
      ground_truth_cloud: ...    # default: the package's artifacts/<course>_course_cloud.pcd
      tolerance: 1.0             # m (default 1.0)
      voxel: 0.05                # m (default 0.05)
      crop: [x0, y0, z0, x1, y1, z1]  # darpa box (default none)
  - name: Cartographer           # a system already run: its recorded outputs, scored
    system: recorded             # offline (`subt_score score`), no playback, no ROS
    outputs:                     # run name -> what the system recorded on it
      sr_lidar: cart/sr_lidar.bag    # a SLAM bag (ROS 1 or 2): --bag RUN --slam-bag FILE
      sample_sr: cart/sample_sr.tum  # a TUM file of the report frame in map: --trajectory
    args: {yaw_only: true}       # offline options, by score.launch's names (OFFLINE_ARGS)
```

A cell of a `recorded` system, and with `playback: false` an `odom_only` cell, is one
`subt_score score` (the command is the cell's cell.sh); every other cell is a
score.launch playback. A manifest with no played cell needs no ROS at all: not
rospkg (the ground truth is the installed package's), not score.launch, not roscore.

Everything is checked before anything runs: an unknown key, a missing file, a system
without a launch file, a system on a run whose bag lacks what it listens to (replay:
/sim_slam/map_odom; a LiDAR odometry: /<robot>/ouster/points), an argument an offline
cell has no option for, is refused with the manifest's line.
"""

import os
import re
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

from ..errors import FormatError, SubtScoringError
from ..core.lidar_odometry import ESTIMATORS
from ..package_data import ground_truth_dir

BUILTIN_SYSTEMS = ('odom_only', 'replay') + tuple(sorted(ESTIMATORS))
SYSTEMS = BUILTIN_SYSTEMS + ('launch', 'recorded')
RUN_KEYS = ('name', 'bag', 'course', 'config', 'artifacts', 'ground_truth', 'fiducials',
            'rate', 'args', 'map')
SYSTEM_KEYS = ('name', 'system', 'params', 'runs', 'args', 'launch', 'launch_args',
               'wait_for', 'record_topics', 'map', 'outputs')
MAP_KEYS = ('topic', 'last', 'ground_truth_cloud', 'tolerance', 'voxel', 'crop')
#: score.launch arguments the sweep sets itself, from the run's and system's keys
SET_BY_SWEEP = ('bag', 'rate', 'course', 'config', 'artifacts', 'ground_truth', 'fiducials',
                'results', 'rmse_file', 'record', 'record_topics', 'wait_for', 'slam', 'odom_only',
                'algorithm', 'exit_when_done', 'scoring_required', 'rviz')
#: score.launch arguments an offline cell takes (`args:` of its run and system), and the
#: `subt_score score` option each one is: (option, is a flag)
OFFLINE_ARGS = {'robot': ('--robot', False), 'map_frame': ('--map-frame', False),
                'odom_frame': ('--odom-frame', False), 'base_frame': ('--base-frame', False),
                'report_frame': ('--report-frame', False), 'mode': ('--mode', False),
                'threshold': ('--threshold', False), 'thresholds': ('--thresholds', False),
                'report_limit': ('--report-limit', False), 'max_tf_gap': ('--max-tf-gap', False),
                'initialize_flat': ('--initialize-flat', True), 'yaw_only': ('--yaw-only', True),
                'reject_outliers': ('--reject-outliers', False),
                'use_optical_frame_report': ('--use-optical-frame-report', True)}
COURSES = {'sr': ('A', 'B'), 'ex': ('A', 'B'), 'alpha': ('1', '2'), 'beta': ('1', '2')}


@dataclass
class Run:
    name: str
    bag: str
    course: str
    config: str
    artifacts: str
    ground_truth: str
    fiducials: str
    rate: float
    args: Dict[str, str]
    line: int
    duration_s: float = 0.0
    topics: Tuple[str, ...] = ()


@dataclass
class System:
    name: str
    system: str
    line: int
    params: Dict[str, object] = field(default_factory=dict)
    runs: Optional[List[str]] = None
    args: Dict[str, str] = field(default_factory=dict)
    launch: str = ''
    launch_args: Dict[str, str] = field(default_factory=dict)
    wait_for: List[str] = field(default_factory=list)
    record_topics: List[str] = field(default_factory=list)
    outputs: Dict[str, str] = field(default_factory=dict)  # recorded: run name -> file

    @property
    def slug(self):
        """The system's name as a directory name."""
        return re.sub(r'[^A-Za-z0-9._-]+', '_', self.name).strip('_') or 'system'


@dataclass
class Manifest:
    path: str
    runs: List[Run]
    systems: List[System]
    playback: bool = True

    def cells(self) -> List[Tuple[Run, System]]:
        """(run, system) of every cell, run by run (Table I's order)."""
        return [(r, s) for r in self.runs for s in self.systems
                if s.runs is None or r.name in s.runs]

    def played(self, system: System) -> bool:
        """Whether the system's cells are playbacks (else `subt_score score`s)."""
        return played(system.system, self.playback)


def played(kind, playback=True):
    """Whether a cell of a system of `kind` is a playback (score.launch)."""
    return kind != 'recorded' and (playback or kind != 'odom_only')


# ---------------------------------------------------------------------- YAML with lines

def _yaml():
    import yaml
    return yaml


class _Node:
    """A YAML node with its line, for errors that name it."""

    def __init__(self, path, node):
        self.path, self.node = path, node
        self.line = node.start_mark.line + 1

    def error(self, what, detail=None):
        return FormatError(self.path, self.line, what, detail=detail)

    def value(self):
        yaml = _yaml()
        return yaml.SafeLoader('').construct_object(self.node, deep=True)

    def mapping(self, what, keys):
        yaml = _yaml()
        if not isinstance(self.node, yaml.MappingNode):
            raise self.error('%s as a mapping' % what, 'got %s' % self._kind())
        out = {}
        for k, v in self.node.value:
            key = _Node(self.path, k)
            name = key.value()
            if name not in keys:
                raise key.error('one of the keys of a %s (%s)' % (what, ', '.join(keys)),
                                'got %r' % (name,))
            if name in out:
                raise key.error('each key of a %s once' % what, '%r is given twice' % name)
            out[name] = _Node(self.path, v)
        return out

    def sequence(self, what):
        yaml = _yaml()
        if not isinstance(self.node, yaml.SequenceNode):
            raise self.error('%s as a list' % what, 'got %s' % self._kind())
        return [_Node(self.path, n) for n in self.node.value]

    def text(self, what):
        v = self.value()
        if isinstance(v, (dict, list)) or v is None or v == '':
            raise self.error('%s as a string' % what, 'got %r' % (v,))
        return str(v)

    def number(self, what):
        v = self.value()
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < float('inf'):
            raise self.error('%s as a number > 0' % what, 'got %r' % (v,))
        return float(v)

    def strings(self, what):
        return [n.text(what) for n in self.sequence(what)]

    def arguments(self, what):
        """A mapping of launch arguments, their values as roslaunch reads them."""
        yaml = _yaml()
        if not isinstance(self.node, yaml.MappingNode):
            raise self.error('%s as a mapping NAME: VALUE' % what, 'got %s' % self._kind())
        out = {}
        for k, v in self.node.value:
            name = _Node(self.path, k).text('an argument name')
            value = _Node(self.path, v).value()
            if isinstance(value, (dict, list)) or value is None:
                raise _Node(self.path, v).error('a plain value for argument %s' % name,
                                                'got %r' % (value,))
            out[name] = ('true' if value else 'false') if isinstance(value, bool) else str(value)
        return out

    def _kind(self):
        yaml = _yaml()
        return {yaml.MappingNode: 'a mapping', yaml.SequenceNode: 'a list'}.get(
            type(self.node), repr(self.value()))


# ---------------------------------------------------------------------- reading

def package_path():
    """The subt_scoring package directory (ground truth, launch files): a playback
    sweep's (rospkg, imported here only)."""
    try:
        import rospkg
    except ImportError:
        raise SubtScoringError('this manifest plays its cells (score.launch), which needs ROS '
                               '(rospkg, roslaunch: the catkin build, sourced); with no ROS, a '
                               'sweep scores recorded outputs only (system: recorded, and '
                               'playback: false for odom_only; doc/sweep.md)') from None
    try:
        return rospkg.RosPack().get_path('subt_scoring')
    except rospkg.ResourceNotFound:
        raise SubtScoringError('the subt_scoring package is not on ROS_PACKAGE_PATH (source '
                               'the workspace: source .ws/devel/setup.bash)') from None


def launch_arguments(path):
    """The arguments a launch file declares for its users (those with no fixed value)."""
    try:
        root = ElementTree.parse(path).getroot()
    except (OSError, ElementTree.ParseError) as e:
        raise SubtScoringError('%s: not a launch file (%s)' % (path, e)) from None
    return {a.get('name') for a in root.iter('arg') if a.get('value') is None}


def _file(node: _Node, base, what):
    path = node.text(what)
    path = os.path.normpath(os.path.join(base, os.path.expanduser(path)))
    if not os.path.isfile(path):
        raise node.error('%s that exists' % what, 'no such file %s' % path)
    return path


def read_manifest(path) -> Manifest:
    """Read and check a manifest; raises FormatError naming the line of a problem."""
    from ..bags import open_bag
    from ..bags.ros1 import Ros1Bag
    yaml = _yaml()
    path = os.fspath(path)
    try:
        with open(path, encoding='utf-8') as f:
            text = f.read()
    except FileNotFoundError:
        raise SubtScoringError('%s: no such file' % path) from None
    except (OSError, UnicodeDecodeError) as e:
        raise SubtScoringError('%s: cannot read it (%s)' % (path, e)) from None
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as e:
        mark = getattr(e, 'problem_mark', None)
        raise FormatError(path, mark.line + 1 if mark else 0, 'a YAML manifest',
                          detail=getattr(e, 'problem', None) or str(e)) from None
    if root is None:
        raise FormatError(path, 0, 'a manifest with runs and systems', detail='it is empty')
    top = _Node(path, root).mapping('manifest', ('playback', 'runs', 'systems'))
    for key in ('runs', 'systems'):
        if key not in top:
            raise _Node(path, root).error('a manifest with runs and systems',
                                          'it has no %s' % key)
    playback = True
    if 'playback' in top:
        playback = top['playback'].value()
        if not isinstance(playback, bool):
            raise top['playback'].error('playback: true or false', 'got %r' % (playback,))
    base = os.path.dirname(os.path.abspath(path))
    system_nodes = top['systems'].sequence('systems')
    any_played = any(played(_kind(n), playback) for n in system_nodes)
    if any_played:
        package = package_path()
        ground_truth = os.path.join(package, 'ground_truth')
        score_args = launch_arguments(os.path.join(package, 'launch', 'score.launch'))
    else:  # nothing played: no ROS, the installed package's ground truth
        ground_truth, score_args = ground_truth_dir(), set(OFFLINE_ARGS)
    runs = [_read_run(n, base, ground_truth, score_args) for n in top['runs'].sequence('runs')]
    systems = [_read_system(n, base, score_args, playback) for n in system_nodes]
    if not runs or not systems:
        raise _Node(path, root).error('at least one run and one system')
    _unique(path, [(r.name, r.line) for r in runs], 'run')
    _unique(path, [(s.name, s.line) for s in systems], 'system')
    _unique(path, [(s.slug, s.line) for s in systems], 'system directory name')
    names = [r.name for r in runs]
    for s in systems:
        for name in s.runs or ():
            if name not in names:
                raise FormatError(path, s.line, '%s: names of the manifest\'s runs (%s)'
                                  % ('outputs' if s.outputs else 'runs', ', '.join(names)),
                                  detail='system %s names %r' % (s.name, name))
    played_runs = {r.name for r in runs for s in systems
                   if played(s.system, playback) and (s.runs is None or r.name in s.runs)}
    for r in runs:
        info = open_bag(r.bag, need_tf=True)
        if r.name in played_runs and not isinstance(info, Ros1Bag):
            # (a ROS 2 bag scores offline, not in a played cell)
            raise FormatError(r.bag, 0, 'a ROS 1 bag (each cell plays it with rosbag play)',
                              detail='its container is %s' % info.container)
        r.duration_s = max(0.0, (info.end_ns - info.start_ns) / 1e9)
        r.topics = tuple(info.topics)
    manifest = Manifest(path, runs, systems, playback)
    for r, s in manifest.cells():
        if not manifest.played(s):
            offline = sorted(set(r.args) - set(OFFLINE_ARGS))
            if offline:
                raise FormatError(path, r.line, 'args of run %s that an offline cell takes (%s)'
                                  % (r.name, ', '.join(sorted(OFFLINE_ARGS))),
                                  detail='system %s scores it offline; it has no %s'
                                  % (s.name, ', '.join(offline)))
        need = needed_topic(r, s)
        if need and need not in r.topics:
            raise FormatError(path, s.line, 'system %s (%s) on runs whose bag has %s'
                              % (s.name, s.system, need),
                              detail='%s (%s) has none: restrict the system with runs:'
                              % (r.name, r.bag))
    return manifest


def _kind(node: _Node):
    """The `system:` of a system's node, before it is read ('' if it has none)."""
    yaml = _yaml()
    if isinstance(node.node, yaml.MappingNode):
        for k, v in node.node.value:
            if _Node(node.path, k).value() == 'system':
                return str(_Node(node.path, v).value())
    return ''


def is_bag(path):
    """Whether a recorded output is a bag (a rosbag2 directory or a file with a bag's
    magic bytes), else a TUM file."""
    from ..bags import MCAP_MAGIC, ROS1_MAGIC, SQLITE_MAGIC
    if os.path.isdir(path):
        return True
    with open(path, 'rb') as f:
        head = f.read(16)
    return head.startswith((ROS1_MAGIC, MCAP_MAGIC, SQLITE_MAGIC))


def needed_topic(run: Run, system: System):
    """The bag topic a built-in system listens to ('' for none)."""
    if system.system == 'replay':
        return '/sim_slam/map_odom'
    if system.system in ESTIMATORS:
        return '/%s/ouster/points' % system.args.get('robot', run.args.get('robot', 'chinook'))
    return ''


def _unique(path, named, what):
    seen = {}
    for name, line in named:
        if name in seen:
            raise FormatError(path, line, 'each %s name once' % what,
                              detail='%r is also on line %d' % (name, seen[name]))
        seen[name] = line


def _check_args(node: _Node, args, score_args, what):
    for name in args:
        if name in SET_BY_SWEEP:
            raise node.error('%s: score.launch arguments the sweep does not set itself' % what,
                             detail='%s is set from the manifest\'s own keys' % name)
        if name not in score_args:
            raise node.error('%s: score.launch arguments (%s)' % (what, ', '.join(
                sorted(score_args - set(SET_BY_SWEEP)))), detail='got %r' % name)


def _read_run(node: _Node, base, ground_truth, score_args) -> Run:
    keys = node.mapping('run', RUN_KEYS)
    if 'bag' not in keys:
        raise node.error('a run with a bag')
    bag = _file(keys['bag'], base, 'bag')
    course = keys['course'].text('course') if 'course' in keys else 'sr'
    config = keys['config'].text('config') if 'config' in keys else (
        'B' if course in ('sr', 'ex') else '1')
    if 'ground_truth' not in keys and (course not in COURSES or config not in COURSES[course]):
        raise (keys.get('config') or keys.get('course') or node).error(
            'a course and configuration the package surveys (%s), or ground_truth:'
            % ', '.join('%s %s' % (c, '|'.join(v)) for c, v in COURSES.items()),
            detail='got %s %s' % (course, config))
    name = keys['name'].text('name') if 'name' in keys else \
        os.path.basename(bag).rsplit('.bag', 1)[0]
    if 'artifacts' in keys:
        artifacts = _file(keys['artifacts'], base, 'artifacts')
    else:
        artifacts = bag + '.artifacts'
        if not os.path.isfile(artifacts):
            raise node.error('artifacts: the coded artifacts of the run',
                             detail='none given and no %s' % artifacts)
    gt = os.path.join(ground_truth, 'gt_%s_%s.txt' % (course, config))
    fiducials = os.path.join(ground_truth, 'fiducials_%s.txt' % course)
    if 'ground_truth' in keys:
        gt = _file(keys['ground_truth'], base, 'ground_truth')
    if 'fiducials' in keys:
        fiducials = _file(keys['fiducials'], base, 'fiducials')
    elif not os.path.isfile(fiducials):
        raise node.error('fiducials: the surveyed fiducials of course %s' % course)
    args = keys['args'].arguments('args') if 'args' in keys else {}
    if 'args' in keys:
        _check_args(keys['args'], args, score_args, 'args')
    if 'map' in keys:
        args.update(_map_args(keys['map'], base))
    rate = keys['rate'].number('rate') if 'rate' in keys else 1.0
    return Run(name, bag, course, config, artifacts, gt, fiducials, rate, args, node.line)


def _read_system(node: _Node, base, score_args, playback=True) -> System:
    keys = node.mapping('system', SYSTEM_KEYS)
    for key in ('name', 'system'):
        if key not in keys:
            raise node.error('a system with a %s' % key)
    kind = keys['system'].text('system')
    if kind not in SYSTEMS:
        raise keys['system'].error('system: one of %s' % ', '.join(SYSTEMS),
                                   detail='got %r' % kind)
    s = System(keys['name'].text('name'), kind, node.line)
    if not played(kind, playback):
        score_args = set(OFFLINE_ARGS)  # (its cells are `subt_score score`s)
    elif not playback:
        raise keys['system'].error('with playback: false, systems odom_only or recorded',
                                   detail='system %s is %s, which plays the bag' % (s.name, kind))
    if kind == 'recorded':
        if 'outputs' not in keys:
            raise node.error('outputs: RUN: FILE, the recorded SLAM outputs of system %s'
                             % s.name)
        for key in ('runs', 'map', 'record_topics'):
            if key in keys:
                raise keys[key].error('%s not with system: recorded' % key,
                                      detail='its runs are its outputs\' keys; it is scored '
                                      'offline from them')
        outputs = keys['outputs']
        yaml = _yaml()
        if not isinstance(outputs.node, yaml.MappingNode) or not outputs.node.value:
            raise outputs.error('outputs: RUN: FILE (a SLAM bag or a TUM file), one a run')
        for k, v in outputs.node.value:
            run_name = _Node(node.path, k).text('a run name')
            if run_name in s.outputs:
                raise _Node(node.path, k).error('each run in outputs once',
                                                '%r is given twice' % run_name)
            s.outputs[run_name] = _output(_Node(node.path, v), base)
        s.runs = list(s.outputs)
    elif 'outputs' in keys:
        raise keys['outputs'].error('outputs only with system: recorded',
                                    detail='system %s is %s' % (s.name, kind))
    if kind == 'launch':
        if 'launch' not in keys:
            raise node.error('launch: PATH, the launch file that starts system %s' % s.name)
        s.launch = _file(keys['launch'], base, 'launch')
        declared = launch_arguments(s.launch)
        if 'launch_args' in keys:
            s.launch_args = keys['launch_args'].arguments('launch_args')
            unknown = sorted(set(s.launch_args) - declared)
            if unknown:
                raise keys['launch_args'].error('launch_args: arguments of %s (%s)' % (
                    s.launch, ', '.join(sorted(declared)) or 'it declares none'),
                    detail='got %s' % ', '.join(unknown))
        if 'wait_for' in keys:
            s.wait_for = keys['wait_for'].strings('wait_for')
    else:
        for key in ('launch', 'launch_args', 'wait_for'):
            if key in keys:
                raise keys[key].error('%s only with system: launch' % key,
                                      detail='system %s is %s' % (s.name, kind))
    if 'params' in keys:
        if kind not in ESTIMATORS:
            raise keys['params'].error('params only for %s' % ', '.join(sorted(ESTIMATORS)),
                                       detail='system %s is %s' % (s.name, kind))
        s.params = keys['params'].value()
        if not isinstance(s.params, dict):
            raise keys['params'].error('params as a mapping NAME: VALUE')
        known = ESTIMATORS[kind].PARAMETERS
        for name in s.params:
            if name not in known:
                raise keys['params'].error('params of %s (%s)' % (kind, ', '.join(sorted(known))),
                                           detail='got %r' % name)
    if 'runs' in keys:
        s.runs = keys['runs'].strings('runs')
    if 'args' in keys:
        s.args = keys['args'].arguments('args')
        _check_args(keys['args'], s.args, score_args, 'args')
    if 'record_topics' in keys:
        s.record_topics = keys['record_topics'].strings('record_topics')
    if 'map' in keys:
        s.args.update(_map_args(keys['map'], base))
    return s


def _output(node: _Node, base):
    """A recorded output: a bag file, a rosbag2 directory or a TUM file."""
    path = os.path.normpath(os.path.join(base, os.path.expanduser(node.text('an output'))))
    if not os.path.exists(path):
        raise node.error('an output that exists (a SLAM bag or a TUM file)',
                         'no such file %s' % path)
    return path


def _map_args(node: _Node, base):
    """A system's `map:` as score.launch's map_* arguments."""
    keys = node.mapping('map', MAP_KEYS)
    if 'topic' not in keys:
        raise node.error('map: a topic (the map\'s or the scans\' sensor_msgs/PointCloud2)')
    out = {'map_topic': keys['topic'].text('map: topic')}
    if 'last' in keys:
        last = keys['last'].value()
        if not isinstance(last, bool):
            raise keys['last'].error('map: last as true or false', 'got %r' % (last,))
        out['map_last'] = 'true' if last else 'false'
    if 'ground_truth_cloud' in keys:
        out['ground_truth_cloud'] = _file(keys['ground_truth_cloud'], base, 'map: ground_truth_cloud')
    for key in ('tolerance', 'voxel'):
        if key in keys:
            out['map_' + key] = repr(keys[key].number('map: ' + key))
    if 'crop' in keys:
        values = keys['crop'].sequence('map: crop')
        box = [v.value() for v in values]
        if len(box) != 6 or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                    for v in box) or any(box[i] > box[i + 3] for i in range(3)):
            raise keys['crop'].error('map: crop as [xmin, ymin, zmin, xmax, ymax, zmax], each '
                                     'min at most its max', 'got %r' % (box,))
        out['map_crop'] = ' '.join(repr(float(v)) for v in box)
    return out
