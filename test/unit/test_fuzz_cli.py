"""Property-based tests of the `subt_score` command line as a whole.

Generated and mutated arguments and input files (ground truth, fiducials, coded
artifacts, TUM trajectories, bags, results files; missing files, directories, garbage
and truncated bags, wrong option values, thresholds like "2.5,,x", negative report
limits, unknown options...) are given to the CLI's own `main(argv)`, in process. Every
invocation must either succeed (exit 0, its outputs written and valid) or exit 1 with
one line `subt_score: ...` naming a file or an option it was given and the problem:
never a traceback, never another exit code, never a hang (an alarm stops one after
HANG_S seconds of CPU time, not of wall time: a busy machine is not a hang). Log lines (`WARNING: ...`) may come before that line, as in a real
run. When every input and option is a good one the run must succeed, with the errors
the generator's exact geometry implies.

A smaller number of the same generated command lines runs as real subprocesses,
which also sees what only a process shows (what tf2's C++ prints, the exit status
of the interpreter itself).

Counts: `make test` runs SUBT_FUZZ_EXAMPLES (default 300) command lines each of
`score`, `export-tum`, `table` and arbitrary argument lists, a tenth of that of `plot`
(each success draws a PNG, ~0.3 s) and a thirtieth as subprocesses (~0.3 s each, the
interpreter and rospy starting); `make fuzz` sets it to 10,000. Two in three command
lines have no fault and must succeed; the others carry one to three.
"""

import progress  # (test/progress.py: no deadline, a stall)
import contextlib
import importlib.machinery
import importlib.util
import io
import json
import logging
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile

import numpy as np
import pytest
import rosbag
import rospy
from geometry_msgs.msg import TransformStamped
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(REPO, 'scripts', 'subt_score')
EXAMPLES = int(os.environ.get('SUBT_FUZZ_EXAMPLES', '300'))
HANG_S = 30


def settings_for(n):
    return settings(max_examples=max(1, n), deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture,
                                           HealthCheck.filter_too_much])


# ------------------------------------------------------------------ the run's files

T0 = 1600000000
ODOM_HZ = 20
DURATION_S = 30
YAW = math.radians(20.0)            # darpa <- odom of the generated course
SHIFT = np.array([5.0, -2.0, 0.3])
CAMERA_OFFSET = np.array([0.2, 0.0, 0.5])  # chinook/base -> chinook/camera, no rotation


def rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def base_pose(t):
    """(yaw, position) of chinook/base in chinook/odom, t s after the start."""
    yaw = 0.2 * math.sin(0.1 * t)
    return yaw, np.array([1.0 * t, 2.0 * math.sin(0.05 * t), 0.05 * t])


def to_darpa(p_odom):
    return rz(YAW).dot(p_odom) + SHIFT


def stamp_text(t):
    us = int(round(t * 1e6))
    return '%d.%06d' % (T0 + us // 1000000, us % 1000000)


def tf_message(t, parent, child, yaw, p):
    ts = TransformStamped()
    ns = int(round(t * 1e9))
    ts.header.stamp = rospy.Time(T0 + ns // 1000000000, ns % 1000000000)
    ts.header.frame_id, ts.child_frame_id = parent, child
    ts.transform.translation.x, ts.transform.translation.y, ts.transform.translation.z = p
    ts.transform.rotation.z, ts.transform.rotation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return TFMessage([ts])


def write_run(directory):
    """A 30 s run with exact geometry: bag, TUM trajectory, survey, coded reports."""
    paths = {k: os.path.join(directory, v) for k, v in (
        ('bag', 'run.bag'), ('bag_a', 'run_a.bag'), ('bag_b', 'run_b.bag'),
        ('no_tf_bag', 'chatter.bag'), ('tum', 'run.tum'),
        ('gt', 'gt.txt'), ('fiducials', 'fiducials.txt'), ('artifacts', 'run.bag.artifacts'))}
    # the whole run, and the same run split in two bags at 15 s (a run recorded in parts)
    with rosbag.Bag(paths['bag'], 'w') as bag, rosbag.Bag(paths['bag_a'], 'w') as bag_a, \
            rosbag.Bag(paths['bag_b'], 'w') as bag_b:
        static = tf_message(0.0, 'chinook/base', 'chinook/camera', 0.0, CAMERA_OFFSET)
        bag.write('/tf_static', static, rospy.Time(T0))
        bag_a.write('/tf_static', static, rospy.Time(T0))
        for k in range(DURATION_S * ODOM_HZ + 1):
            t = k / ODOM_HZ
            when = rospy.Time(T0) + rospy.Duration(t)
            odom = tf_message(t, 'chinook/odom', 'chinook/base', *base_pose(t))
            for b in (bag, bag_a if t <= 15 else bag_b):
                b.write('/tf', odom, when)
                if k % 2 == 0:  # the recording team's own map, stripped by the scoring
                    b.write('/tf', tf_message(t, 'map', 'chinook/odom', 0.3, (9.0, 9.0, 0.0)),
                            when)
    with rosbag.Bag(paths['no_tf_bag'], 'w') as bag:
        bag.write('/chatter', String('no TF here'), rospy.Time(T0))
    with open(paths['tum'], 'w') as f:
        for k in range(DURATION_S * ODOM_HZ + 1):
            t = k / ODOM_HZ
            yaw, p = base_pose(t)
            f.write('%s %.9f %.9f %.9f 0 0 %.12f %.12f\n' % (
                stamp_text(t), p[0], p[1], p[2], math.sin(yaw / 2), math.cos(yaw / 2)))
    fiducials, gt, lines = [], [], []
    for i, t in enumerate((1.0, 2.0, 3.0, 4.0)):
        yaw, p = base_pose(t)
        p_odom = p + rz(yaw).dot([4.0, (-1) ** i * 1.5, 0.5 + 0.4 * i])
        fiducials.append('fiducial_%d %s' % (i + 1, ' '.join('%.9f' % v for v in to_darpa(p_odom))))
        lines.append(('fiducial_%d' % (i + 1), t, p_odom))
    for j, (label, t) in enumerate((('backpack', 8.0), ('survivor', 14.0), ('drill', 20.0),
                                    ('fire_extinguisher', 26.0))):
        yaw, p = base_pose(t)
        p_odom = p + rz(yaw).dot([5.0, 2.0 * (-1) ** j, 0.4])
        gt.append('%s %s' % (label, ' '.join('%.9f' % v for v in to_darpa(p_odom))))
        lines.append((label, t, p_odom))
    gt.append('cell_phone 100 100 0')  # surveyed, never reported
    with open(paths['gt'], 'w') as f:
        f.write('# label x y z (darpa)\n' + '\n'.join(gt) + '\n')
    with open(paths['fiducials'], 'w') as f:
        f.write('\n'.join(fiducials) + '\n')
    with open(paths['artifacts'], 'w') as f:
        for label, t, p_odom in lines:
            yaw, p = base_pose(t)
            pb = rz(yaw).T.dot(p_odom - p)
            pc = pb - CAMERA_OFFSET
            f.write('%s %s 320 240 chinook/camera %s chinook/base %s\n' % (
                label, stamp_text(t), ' '.join('%.9f' % v for v in pc),
                ' '.join('%.9f' % v for v in pb)))
    return paths


N_ARTIFACT_REPORTS = 4


class RunFiles(dict):
    """The generated run's paths (and the bag's bytes), shown short in hypothesis' reports."""

    def __repr__(self):
        return 'run_files(%s)' % os.path.dirname(self['bag'])


@pytest.fixture(scope='module')
def run_files():
    directory = tempfile.mkdtemp(prefix='fuzz_cli_run_')
    paths = RunFiles(write_run(directory))
    with open(paths['bag'], 'rb') as f:
        paths['bag_bytes'] = f.read()
    # a results file scored from the run, for `table` and `plot`
    paths['results'] = os.path.join(directory, 'scored.json')
    rc, out, err = run_cli(['score', '--bag', paths['bag'], '--odom-only', '--ground-truth',
                            paths['gt'], '--fiducials', paths['fiducials'], '--artifacts',
                            paths['artifacts'], '--json', paths['results']], directory)
    assert rc == 0, err
    with open(paths['results']) as f:
        paths['results_text'] = f.read()
    yield paths
    shutil.rmtree(directory, ignore_errors=True)


# ------------------------------------------------------------------ running the CLI

_loader = importlib.machinery.SourceFileLoader('subt_score_cli', SCRIPT)
_spec = importlib.util.spec_from_loader('subt_score_cli', _loader)
cli = importlib.util.module_from_spec(_spec)
_loader.exec_module(cli)


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang('subt_score used %d s of CPU time and did not finish' % HANG_S)


def run_cli(argv, cwd):
    """(exit code, stdout, stderr) of `subt_score argv` run in process, in cwd."""
    out, err = io.StringIO(), io.StringIO()
    handler = logging.StreamHandler(err)  # what basicConfig gives a real run
    handler.setFormatter(logging.Formatter('%(levelname)s: %(message)s'))
    handler.setLevel(logging.WARNING)
    root = logging.getLogger()
    root.addHandler(handler)
    old_cwd = os.getcwd()
    # a hang is a loop that does not end: counted in this process's CPU time
    # (ITIMER_PROF), not in wall time, so a busy machine cannot make a run "hang"
    old_alarm = signal.signal(signal.SIGPROF, _alarm)
    os.chdir(cwd)
    signal.setitimer(signal.ITIMER_PROF, HANG_S)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = cli.main(list(argv))
            except SystemExit as e:  # argparse (--help, usage errors)
                rc = e.code
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGPROF, old_alarm)
        os.chdir(old_cwd)
        root.removeHandler(handler)
    return rc, out.getvalue(), err.getvalue()


def error_line(rc, stderr, argv):
    """The one error line of a failed run; asserts the contract."""
    assert rc == 1, 'exit code %r, stderr %r' % (rc, stderr)
    assert 'Traceback' not in stderr, stderr
    lines = [l for l in stderr.splitlines() if l.strip()]
    problems = [l for l in lines if not l.startswith(('WARNING: ', 'INFO: '))]
    assert len(problems) == 1, stderr
    line = problems[0]
    event('exit 1: %s' % outcome_kind(line))
    assert line.startswith('subt_score: '), stderr
    if '-v' not in argv:  # -v logs at INFO, rospy's exit too
        assert line == lines[-1], stderr
    assert len(line) > len('subt_score: ') + 5, line
    # it names something it was given: a file, an option or an option's value
    names = set()
    for a in argv:
        if a.startswith('-'):
            option = a.lstrip('-').split('=')[0]
            names |= {a, option, option.replace('-', '_')}
        elif a:
            names.add(a)
            names.add(os.path.basename(a))
            names.add(a.partition('=')[0])
    if '' in argv or any(a.partition('=')[0] == '' for a in argv):
        names.add("''")
    names |= {cli.one_line(n) for n in names}  # control characters shown escaped
    names |= {'TF source'} | KNOWN_OPTIONS  # `no TF source`; a required option left out
    assert any(n and n in line for n in names), (line, argv)
    return line


# every option the CLI defines or names in a message (subt_scoring.cli, a module per subcommand)
CLI_SOURCES = os.path.join(REPO, 'src', 'subt_scoring', 'cli')
KNOWN_OPTIONS = {'command'}
for _name in sorted(os.listdir(CLI_SOURCES)):
    if _name.endswith('.py'):
        with open(os.path.join(CLI_SOURCES, _name), encoding='utf-8') as _f:
            KNOWN_OPTIONS |= set(re.findall(r"'(--[a-z][a-z-]+)'", _f.read()))

def outcome_kind(line):
    """A coarse class of an error line, for hypothesis' statistics."""
    for word in ('see subt_score', 'invalid scoring configuration', 'invalid export options',
                 'expected', 'no such', 'never align', 'not a results JSON', 'cannot write',
                 'is a directory', 'TF source', 'replaces', 'never places'):
        if word in line:
            return word
    return 'other'


# ------------------------------------------------------------------ strategies

# what a shell can pass: no NUL, no lone surrogates
texts = lambda n: st.text(st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00'),
                          max_size=n)

NASTY = ['nan', 'inf', '-inf', '1e999', '', '١٢', '0x10', '1,5', '--1', 'x', 'ü', '"',
         '9' * 400, '-0', '1e-400', '\t']


class Plan:
    """Which argument slots of one command line get a bad value.

    Two in three examples have no fault at all (a run that must succeed and whose
    outputs are checked); the others one to three, so that each fault is seen on its
    own or nearly so and not always hidden behind an earlier usage error.
    """

    SLOTS = 24

    def __init__(self, draw):
        self.draw = draw
        self.faults = draw(st.one_of(st.just(frozenset()), st.just(frozenset()),
                                     st.sets(st.integers(0, self.SLOTS - 1), min_size=1,
                                             max_size=3)))
        self.next = 0

    def faulty(self):
        i, self.next = self.next, self.next + 1
        return i in self.faults

    def slot(self, good, bad):
        """(argv fragment, good?) from the good or the bad strategy."""
        return self.draw(bad if self.faulty() else good)


@st.composite
def mutated_text(draw, good, faulty):
    """(text bytes, still good?) from a good file's text: an equivalent rewriting, or
    (faulty) a damaged one."""
    if not faulty:
        kind = draw(st.sampled_from(['keep', 'keep', 'crlf', 'comment']))
        if kind == 'keep':
            return good.encode(), True
        if kind == 'crlf':
            return good.replace('\n', '\r\n').encode(), True
        return ('# a comment\n\n' + good + '   # trailing\n').encode(), True
    kind = draw(st.sampled_from(['drop_line', 'dup_line', 'token', 'token', 'drop_token',
                                 'add_token', 'truncate', 'bytes', 'empty', 'swap']))
    if kind == 'bytes':
        return draw(st.binary(max_size=300)), False
    if kind == 'empty':
        return b'', False
    if kind == 'truncate':
        raw = good.encode()
        return raw[:draw(st.integers(0, len(raw)))], False
    data = [l for l in good.splitlines() if l.strip() and not l.startswith('#')]
    i = draw(st.integers(0, len(data) - 1))
    if kind == 'drop_line':
        del data[i]
    elif kind == 'dup_line':
        data.insert(i, data[i])
    elif kind == 'swap':
        j = draw(st.integers(0, len(data) - 1))
        data[i], data[j] = data[j], data[i]
    else:
        tokens = data[i].split()
        k = draw(st.integers(0, len(tokens) - 1))
        if kind == 'token':
            tokens[k] = draw(st.one_of(st.sampled_from(NASTY), texts(8)))
        elif kind == 'drop_token':
            del tokens[k]
        else:
            tokens.insert(k, draw(st.sampled_from(NASTY + ['1.0', 'drill'])))
        data[i] = ' '.join(tokens)
    return ('\n'.join(data) + '\n').encode('utf-8', 'surrogatepass'), False


@st.composite
def input_file(draw, files, key, directory, faulty):
    """(path, good?) for a text input: the good file or an equivalent rewriting of it;
    faulty: a damaged copy, no file, a directory, a bag, a file of another kind."""
    if not faulty:
        kind = draw(st.sampled_from(['good', 'rewritten']))
    else:
        kind = draw(st.sampled_from(['damaged'] * 5 + ['missing', 'directory', 'bag', 'other']))
    if kind == 'good':
        return files[key], True
    if kind == 'missing':
        return os.path.join(directory, 'missing', key + '.txt'), False
    if kind == 'directory':
        return directory, False
    if kind == 'bag':
        return files['bag'], False
    if kind == 'other':  # a well-formed file of another kind
        other = draw(st.sampled_from(sorted({'gt', 'fiducials', 'artifacts', 'tum'} - {key})))
        return files[other], False
    with open(files[key], encoding='utf-8') as f:
        raw, good = draw(mutated_text(f.read(), faulty))
    path = os.path.join(directory, key + draw(st.sampled_from(['.txt', ' ün icode.txt', ' b.txt'])))
    with open(path, 'wb') as f:
        f.write(raw)
    return path, good


@st.composite
def bag_file(draw, files, directory, faulty):
    """(path, good?) for --bag: the run's bag; faulty: a damaged copy or something else."""
    if not faulty:
        return files['bag'], True
    kind = draw(st.sampled_from(['truncated', 'truncated', 'flipped', 'flipped', 'flipped',
                                 'zeroed', 'no_tf', 'text', 'empty', 'missing', 'directory',
                                 'garbage']))
    if kind == 'no_tf':
        return files['no_tf_bag'], False
    if kind == 'missing':
        return os.path.join(directory, 'nope.bag'), False
    if kind == 'directory':
        return directory, False
    raw = files['bag_bytes']
    if kind == 'truncated':
        raw = raw[:draw(st.integers(0, len(raw) - 1))]
    elif kind in ('flipped', 'zeroed'):
        raw = bytearray(raw)
        # the header and the index (at the end) most of the time: the records are
        # decoded with checks of their own
        where = draw(st.one_of(st.integers(0, 8192), st.integers(len(raw) - 8192, len(raw) - 1),
                               st.integers(0, len(raw) - 1)))
        for k in range(where, min(len(raw), where + draw(st.integers(1, 16)))):
            raw[k] = 0 if kind == 'zeroed' else raw[k] ^ draw(st.integers(1, 255))
        raw = bytes(raw)
    elif kind == 'text':
        raw = b'not a bag\n'
    elif kind == 'empty':
        raw = b''
    else:
        raw = b'#ROSBAG V2.0\n' + draw(st.binary(max_size=400))
    path = os.path.join(directory, 'damaged.bag')
    with open(path, 'wb') as f:
        f.write(raw)
    return path, False


def option(name, good, bad):
    """(good, bad) strategies of (argv fragment, good?) for an option: left out or given
    a good value; given a bad value (one of `bad` or any short text)."""
    good_s = st.one_of(st.just(([], True)), st.sampled_from(good).map(lambda v: ([name, v], True)))
    bad_s = (st.one_of(st.sampled_from(bad), texts(6)) if bad else texts(6)).map(
        lambda v: ([name, v], False))
    return good_s, bad_s


def flag(name):
    return st.sampled_from([([], True), ([name], True)])


def output_path(directory, name, faulty):
    """(path, good?) for an output file: made with its directory; faulty: a directory,
    or under a regular file."""
    if faulty:
        return st.sampled_from([(directory, False),
                                (os.path.join(directory, 'blocker', name), False)])
    return st.sampled_from([(os.path.join(directory, 'out', name), True),
                            (os.path.join(directory, name), True)])


COMMON_OPTIONS = {
    '--robot': (['chinook'], ['', '/chinook', 'other', 'ü', 'a b']),
    '--map-frame': (['map'], ['darpa', '', 'chinook/base', 'nope']),
    '--reject-outliers': (['0', '0.0', '100'], ['-1', 'nan', 'inf', 'x', '1e999', '']),
}


def common_options(plan):
    """The TF and aligner options score and export-tum share, as one fragment."""
    parts, good = [], True
    for name, (ok, bad) in COMMON_OPTIONS.items():
        part, g = plan.slot(*option(name, ok, bad))
        parts += part
        good &= g
    part, g = plan.slot(st.sampled_from([([], True), (['--initialize-flat'], True),
                                         (['--yaw-only'], True)]),
                        st.just((['--initialize-flat', '--yaw-only'], False)))
    parts += part + plan.draw(flag('--use-optical-frame-report'))[0]
    return parts, good and g


def extra_junk(plan):
    """Faulty: an unknown option, a stray positional or an option missing its value."""
    if not plan.faulty():
        return [], True
    return plan.draw(st.sampled_from([
        (['--bogus'], False), (['stray'], False), (['--threshold'], False),
        (['--bag'], False), (['--'], False), (['-x', '1'], False)]))


def assemble(draw, command, parts):
    """argv from (fragment, good?) parts, in a drawn order; and whether all were good."""
    order = draw(st.permutations(list(range(len(parts)))))
    argv = draw(st.sampled_from([[], [], ['-v']]))  # -v belongs before the command
    argv += [command] if command else []
    good = True
    for i in order:
        fragment, g = parts[i]
        argv += fragment
        good &= g
    return argv, good


def fresh_directory():
    d = tempfile.mkdtemp(prefix='fuzz_cli_')
    with open(os.path.join(d, 'blocker'), 'w') as f:
        f.write('a file, not a directory\n')
    return d


# ------------------------------------------------------------------ score

@st.composite
def score_command(draw, files, directory):
    plan = Plan(draw)
    parts = []
    if plan.faulty():
        source = draw(st.sampled_from(['damaged_bag', 'bag', 'slam_bag', 'none', 'both',
                                       'damaged_trajectory', 'same_bag_twice']))
    else:
        source = draw(st.sampled_from(['bag_odom', 'bag_odom', 'trajectory', 'two_bags']))
    if source in ('bag_odom', 'damaged_bag', 'same_bag_twice'):
        parts.append((['--bag', draw(bag_file(files, directory, source == 'damaged_bag'))[0],
                       '--odom-only'], source == 'bag_odom'))
        if source == 'same_bag_twice':
            parts.append((['--bag', files['bag']], False))
    if source == 'two_bags':
        parts.append((['--bag', files['bag_a'], '--odom-only'], True))
        parts.append((['--bag', files['bag_b']], True))
    if source == 'bag':  # scores, but nothing can be placed: not a run to check
        parts.append((['--bag', files['bag']], False))
    if source in ('trajectory', 'damaged_trajectory', 'both'):
        tum, good = draw(input_file(files, 'tum', directory, source == 'damaged_trajectory'))
        parts.append((['--trajectory', tum], good and source == 'trajectory'))
    if source == 'both':
        parts.append((['--bag', files['bag']], False))
    if source == 'slam_bag':
        parts.append((['--slam-bag', files['bag'], '--odom-only'], False))
    if source == 'none':
        parts.append(([], False))
    for option_name, key in (('--ground-truth', 'gt'), ('--fiducials', 'fiducials'),
                             ('--artifacts', 'artifacts')):
        faulty = plan.faulty()
        if faulty and draw(st.booleans()):
            parts.append(([], False))  # left out
        else:
            path, good = draw(input_file(files, key, directory, faulty))
            parts.append(([option_name, path], good))
    parts.append(plan.slot(*option('--mode', ['paper', 'unique'], ['darpa', 'PAPER', ''])))
    parts.append(plan.slot(*option('--threshold', ['5', '2.5', '0.5', '1e3'],
                                   ['0', '-1', 'nan', 'x', '', '5m', '1e-400'])))
    parts.append(plan.slot(
        st.one_of(st.just(([], True)),
                  st.lists(st.sampled_from(['2.5,5', '1', '0.5,10', '3']), min_size=1,
                           max_size=2).map(lambda vs: (['--thresholds'] + vs, True))),
        st.lists(st.sampled_from(['2.5,,x', ',', 'nan', '-1', '0', '', '1,-2', 'inf,x']),
                 min_size=1, max_size=2).map(lambda vs: (['--thresholds'] + vs, False))))
    parts.append(plan.slot(*option('--report-limit', ['0', '3', '40'],
                                   ['-1', '-40', 'x', '1.5', '', '1e3'])))
    parts.append(plan.slot(*option('--format', ['markdown', 'csv', 'latex'], ['html', ''])))
    parts.append(plan.slot(*option('--run', ['named', 'run one'], [])))
    parts.append(plan.slot(*option('--algorithm', ['SLAM', 'Odometry'], [])))
    parts.append(plan.slot(*option('--report-frame', ['chinook/base', 'chinook/camera'],
                                   ['', 'nope'])))
    for name, out in (('--json', 'r.json'), ('--csv', 'r.csv'), ('--rmse-file', 'r.rmse.txt')):
        faulty = plan.faulty()
        if faulty or draw(st.booleans()):
            parts.append(([name, draw(output_path(directory, out, faulty))[0]], not faulty))
    parts.append(plan.slot(
        st.sampled_from([([], True), (['--posterior', files['tum']], source == 'trajectory')]),
        st.sampled_from([(['--posterior', os.path.join(directory, 'none.tum')], False),
                         (['--posterior-topic', '/slam/path'], False)])))
    parts.append(common_options(plan))
    parts.append(extra_junk(plan))
    argv, good = assemble(draw, 'score', parts)
    if source == 'trajectory' and ('--use-optical-frame-report' in argv
                                   or value_of(argv, '--report-frame') == 'chinook/camera'):
        good = False  # the TUM file places chinook/base only
    return argv, good


@settings_for(EXAMPLES)
@given(data=st.data())
def test_score(run_files, data):
    directory = fresh_directory()
    try:
        argv, good = data.draw(score_command(run_files, directory))
        rc, out, err = run_cli(argv, directory)
        if rc != 0:
            assert not good, err
            error_line(rc, err, argv)
            return
        event('exit 0, %s' % ('good inputs: checked' if good else 'some input not good'))
        check_score_outputs(argv, directory, out, good)
    finally:
        shutil.rmtree(directory, ignore_errors=True)


def value_of(argv, name, default=None):
    values = [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == name]
    return values[-1] if values else default


def check_score_outputs(argv, directory, out, good):
    """A successful `score`: Table I printed, the results JSON written and consistent;
    for a good run, the errors of the generator's exact geometry."""
    assert 'Table I' in out
    path = value_of(argv, '--json')
    if path is None:  # ./results/<first bag, else SLAM bag, else trajectory, less .bag/.tum>.json
        sources = [argv[i + 1] for name in ('--bag', '--slam-bag', '--trajectory')
                   for i, a in enumerate(argv[:-1]) if a == name]
        name = os.path.basename(sources[0])
        name = name[:-4] if name.endswith(('.bag', '.tum', '.txt')) else name
        path = os.path.join(directory, 'results', name + '.json')
    with open(path) as f:
        results = json.load(f)
    assert 0 <= results['score'] <= results['reports']
    assert len(results['reports_detail']) >= results['reports']
    if not good:
        return
    # every report placed; the geometry is exact, so each lands on its surveyed artifact
    # (to the 1e-9 m of the files), and scores under any of the thresholds drawn
    artifacts = [d for d in results['reports_detail'] if not d['label'].startswith('fiducial')]
    assert len(artifacts) == N_ARTIFACT_REPORTS
    for d in artifacts:
        assert d['error'] is not None and d['error'] < 1e-6, d
    limit = int(value_of(argv, '--report-limit', '0'))
    expected = min(limit, N_ARTIFACT_REPORTS) if limit else N_ARTIFACT_REPORTS
    assert [d['scored'] for d in artifacts] == [True] * expected + [False] * (
        N_ARTIFACT_REPORTS - expected)  # past the budget: placed, not scored
    assert results['score'] == expected
    assert abs(results['duration_s'] - DURATION_S) < 0.2


# ------------------------------------------------------------------ export-tum

@st.composite
def export_command(draw, files, directory):
    plan = Plan(draw)
    parts = []
    faulty = plan.faulty()
    parts.append((['--bag', draw(bag_file(files, directory, faulty))[0]], not faulty))
    parts.append(plan.slot(st.just((['--odom-only'], True)),
                           st.sampled_from([([], False),
                                            (['--odom-only', '--slam-bag', files['bag']], False),
                                            (['--odom-only', '--trajectory', files['tum']],
                                             False)])))
    for option_name, key in (('--fiducials', 'fiducials'), ('--artifacts', 'artifacts')):
        faulty = plan.faulty()
        path, good = draw(input_file(files, key, directory, faulty))
        parts.append(([option_name, path], good))
    faulty = plan.faulty()
    out, good = draw(output_path(directory, 'x.tum', faulty))
    if faulty and draw(st.booleans()):
        parts.append(([], False))  # no -o
    else:
        parts.append((draw(st.sampled_from([['-o', out], ['--output', out]])), good))
    parts.append(plan.slot(*option('--rate', ['10', '2.5', '1', '1e-3'],
                                   ['0', '-1', 'nan', 'inf', '1e-300', '1e999', 'x', ''])))
    parts.append(plan.slot(*option('--frame', ['chinook/base', 'chinook/camera'], ['', 'nope'])))
    parts.append(common_options(plan))
    parts.append(extra_junk(plan))
    return assemble(draw, 'export-tum', parts)


@settings_for(EXAMPLES)
@given(data=st.data())
def test_export_tum(run_files, data):
    directory = fresh_directory()
    try:
        argv, good = data.draw(export_command(run_files, directory))
        rc, out, err = run_cli(argv, directory)
        if rc != 0:
            assert not good, err
            error_line(rc, err, argv)
            return
        event('exit 0, %s' % ('good inputs: checked' if good else 'some input not good'))
        path = value_of(argv, '-o') or value_of(argv, '--output')
        with open(path) as f:
            rows = [l.split() for l in f if not l.startswith('#')]
        assert rows and all(len(r) == 8 for r in rows)
        stamps = [float(r[0]) for r in rows]
        assert all(b > a for a, b in zip(stamps, stamps[1:]))
        if good:
            # darpa <- chinook/base from the generator: exact at every sample
            frame = value_of(argv, '--frame', 'chinook/base')
            rate = float(value_of(argv, '--rate', '10'))
            assert len(rows) == int(DURATION_S * rate + 1e-9) + 1
            for r in rows[::max(1, len(rows) // 20)]:
                t = float(r[0]) - T0
                yaw, p = base_pose(t)
                offset = CAMERA_OFFSET if frame == 'chinook/camera' else 0.0
                expected = to_darpa(p + rz(yaw).dot(np.zeros(3) + offset))
                assert np.allclose([float(v) for v in r[1:4]], expected, atol=1e-6), (r, expected)
    finally:
        shutil.rmtree(directory, ignore_errors=True)


# ------------------------------------------------------------------ table and plot

def json_mutation(good_text):
    """(text, still good?) from a results JSON: keys dropped, values of the wrong type."""
    good = json.loads(good_text)
    values = st.one_of(st.none(), st.booleans(), st.integers(-10 ** 20, 10 ** 20),
                       st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=5),
                       st.just([]), st.just({}), st.just([1, 2, 3]))

    def drop(key):
        d = dict(good)
        d.pop(key, None)
        return json.dumps(d), False

    def replace(kv):
        d = dict(good)
        d[kv[0]] = kv[1]
        return json.dumps(d), False

    def replace_detail(args):
        key, value = args
        d = json.loads(good_text)
        if d['reports_detail']:
            d['reports_detail'][0][key] = value
        return json.dumps(d), False

    keys = st.sampled_from(sorted(good))
    detail_keys = st.sampled_from(['label', 'time', 'position', 'error', 'error_2d', 'scored',
                                   'status', 'gt_index'])
    return st.one_of(
        st.just((good_text, True)),
        keys.map(drop),
        st.tuples(keys, values).map(replace),
        st.tuples(detail_keys, values).map(replace_detail),
        st.integers(0, len(good_text) - 1).map(lambda n: (good_text[:n], False)),
        st.sampled_from(['[]', '3', '"text"', 'null', '{}', 'NaN', '{"score": 1}']).map(
            lambda t: (t, False)),
        st.binary(max_size=60).map(lambda b: (b.decode('latin-1'), False)),
    )


@st.composite
def results_file(draw, files, directory, faulty, name='r.json'):
    if not faulty:
        return files['results'], True
    kind = draw(st.sampled_from(['mutated'] * 5 + ['missing', 'directory', 'gt', 'empty_name']))
    if kind == 'missing':
        return os.path.join(directory, 'none.json'), False
    if kind == 'directory':
        return directory, False
    if kind == 'gt':
        return files['gt'], False
    if kind == 'empty_name':
        return '', False
    text, good = draw(json_mutation(files['results_text']))
    path = os.path.join(directory, name)
    with open(path, 'w', encoding='utf-8', errors='surrogatepass') as f:
        f.write(text)
    return path, good


@st.composite
def table_command(draw, files, directory):
    plan = Plan(draw)
    parts = []
    specs, all_good = [], True  # one block: argparse takes no options among them
    for i in range(draw(st.integers(1, 3))):
        path, good = draw(results_file(files, directory, plan.faulty(), 'r%d.json' % i))
        specs.append(path + draw(st.sampled_from(['', '=Odometry', '=SLAM', '=', '=a=b'])))
        all_good &= good
    parts.append(([], False) if plan.faulty() else (specs, all_good))  # or no results file
    parts.append(plan.slot(*option('--format', ['markdown', 'csv', 'latex'], ['html', ''])))
    parts.append(extra_junk(plan))
    return assemble(draw, 'table', parts)


@settings_for(EXAMPLES)
@given(data=st.data())
def test_table(run_files, data):
    directory = fresh_directory()
    try:
        argv, good = data.draw(table_command(run_files, directory))
        rc, out, err = run_cli(argv, directory)
        if rc != 0:
            assert not good, err
            error_line(rc, err, argv)
            return
        event('exit 0, %s' % ('good inputs: checked' if good else 'some input not good'))
        assert 'Run' in out and 'Score' in out
        if good:
            assert out.count('4/4') == 2 * sum(1 for a in argv if a.endswith('.json')
                                               or '.json=' in a)
    finally:
        shutil.rmtree(directory, ignore_errors=True)


@st.composite
def plot_command(draw, files, directory):
    plan = Plan(draw)
    parts = []
    path, good = draw(results_file(files, directory, plan.faulty()))
    parts.append(([path], good))
    faulty = plan.faulty()
    if faulty and draw(st.booleans()):
        parts.append(([], False))  # no --ground-truth
    else:
        gt, good = draw(input_file(files, 'gt', directory, faulty))
        parts.append((['--ground-truth', gt], good))
    for name, key in (('--fiducials', 'fiducials'), ('--trajectory', 'tum')):
        faulty = plan.faulty()
        if faulty or draw(st.booleans()):
            path, good = draw(input_file(files, key, directory, faulty))
            parts.append(([name, path], good))
    faulty = plan.faulty()
    if faulty:  # a directory, under a file, or (unlike results files) in a missing directory
        out = draw(st.sampled_from([directory, os.path.join(directory, 'blocker', 'r.png'),
                                    os.path.join(directory, 'out', 'r.png')]))
        parts.append((['-o', out], False) if draw(st.booleans()) else ([], False))
    else:
        parts.append((['-o', os.path.join(directory, 'r.png')], True))
    parts.append(extra_junk(plan))
    return assemble(draw, 'plot', parts)


@settings_for(max(10, EXAMPLES // 10))
@given(data=st.data())
def test_plot(run_files, data):
    directory = fresh_directory()
    try:
        argv, good = data.draw(plot_command(run_files, directory))
        rc, out, err = run_cli(argv, directory)
        if rc != 0:
            assert not good, err
            error_line(rc, err, argv)
            return
        event('exit 0, %s' % ('good inputs: checked' if good else 'some input not good'))
        with open(value_of(argv, '-o'), 'rb') as f:
            assert f.read(8) == b'\x89PNG\r\n\x1a\n'
    finally:
        shutil.rmtree(directory, ignore_errors=True)


# ------------------------------------------------------------------ anything at all

WORDS = ['score', 'export-tum', 'table', 'plot', '--bag', '--odom-only', '--fiducials',
         '--artifacts', '--ground-truth', '--trajectory', '--threshold', '--thresholds',
         '--report-limit', '--mode', '--rate', '-o', '--json', '--format', '-v', '--help',
         '-h', '--robot', 'nan', '-1', '2.5,,x', '', 'ü', '=', '--', '-']


@settings_for(EXAMPLES)
@given(argv=st.lists(st.one_of(st.sampled_from(WORDS), texts(10)), max_size=8))
def test_arbitrary_arguments(run_files, argv):
    directory = fresh_directory()
    try:
        rc, out, err = run_cli(argv, directory)
        if rc == 0:  # only --help (or -h, or an abbreviation of --help) succeeds here
            assert 'usage' in out, (argv, out, err)
            return
        error_line(rc, err, argv)
    finally:
        shutil.rmtree(directory, ignore_errors=True)


# ------------------------------------------------------------------ as a real process

@settings_for(max(5, EXAMPLES // 30))
@given(data=st.data())
def test_as_subprocess(run_files, data):
    directory = fresh_directory()
    try:
        kind = data.draw(st.sampled_from(['score', 'export-tum', 'table']))
        strategy = {'score': score_command, 'export-tum': export_command,
                    'table': table_command}[kind]
        argv, good = data.draw(strategy(run_files, directory))
        try:
            # (a hang is a stall: no CPU time used, nothing printed, for HANG_S * 2)
            p = progress.run([sys.executable, SCRIPT] + argv, cwd=directory,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             stdin=subprocess.DEVNULL, stall_s=HANG_S * 2)
        except AssertionError as e:
            pytest.fail('subt_score %r hung: %s' % (argv, e))
        err = p.stderr.decode('utf-8', 'replace')
        if p.returncode != 0:
            error_line(p.returncode, err, argv)
        else:
            assert 'Traceback' not in err
    finally:
        shutil.rmtree(directory, ignore_errors=True)
