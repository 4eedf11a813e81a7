"""`subt_score sweep` over recorded SLAM outputs (`system: recorded`, `playback: false`):
Table I of several systems with no playback and no ROS importable.

The systems' outputs are made by test/recorded_outputs.py: a SLAM bag (a map ->
chinook/odom that turns and shifts the odometry over the run, written with the
package's ROS-free bag writer) and TUM files (the odometry exported by `subt_score
export-tum`, one with a shift of its own). The expected Table I is computed cell by cell with `subt_score score`, run as a
user runs it; the sweep's table.csv must hold those rows, in the manifest's order, and
each cell's results.json must be that command's JSON.

The sweep runs with rospy, rosbag, genpy, rospkg and roslaunch made unimportable (a
sitecustomize that refuses them, in its cells too) and no ROS master named:
test/workspace/test_pip.py runs the same in the pip install, where they do not exist.
"""

import csv
import io
import json
import os
import subprocess
import sys
import textwrap

import pytest
import recorded_outputs  # (test/: the outputs' makers, shared with test_pip)

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
ART = os.path.join(REPO, 'artifacts')
GT = os.path.join(REPO, 'ground_truth')
CLI = os.path.join(REPO, 'scripts', 'subt_score')
SAMPLE = os.path.join(ART, 'sample_sr.bag')
LOOP = os.path.join(ART, 'sr_B_loop.bag')
pytestmark = pytest.mark.skipif(not (os.path.isfile(SAMPLE) and os.path.isfile(LOOP)),
                                reason='the sample bags are made by make bags')

ROS_MODULES = ('rospy', 'rosbag', 'genpy', 'rospkg', 'roslaunch', 'roslz4', 'rosgraph')
NO_ROS = '''\
import sys
class _NoRos:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in %r:
            raise ImportError('%%s: refused (the test runs with no ROS)' %% name)
        return None
sys.meta_path.insert(0, _NoRos())
''' % (ROS_MODULES,)


def no_ros_env(tmp_path):
    """The test's environment (the workspace's, for the compiled modules) with every ROS
    module refused at import and no ROS master named."""
    site = tmp_path / 'no_ros'
    site.mkdir(exist_ok=True)
    (site / 'sitecustomize.py').write_text(NO_ROS)
    env = {k: v for k, v in os.environ.items() if not k.startswith('ROS_')}
    env['PYTHONPATH'] = os.pathsep.join([str(site)] + [
        p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p])
    return env


def cli(*args, env=None):
    p = subprocess.run([sys.executable, CLI] + [str(a) for a in args], env=env,
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert p.returncode == 0, '%s\n%s' % (' '.join(map(str, args)), p.stdout[-3000:])
    return p.stdout


@pytest.fixture(scope='module')
def outputs(tmp_path_factory):
    """The recorded outputs (test/recorded_outputs.py): {name: path}."""
    def export_tum(bag, tum):
        cli('export-tum', '--bag', bag, '--odom-only', '--fiducials',
            os.path.join(GT, 'fiducials_sr.txt'), '--artifacts', bag + '.artifacts', '-o', tum)
    return recorded_outputs.make_outputs(tmp_path_factory.mktemp('outputs'), SAMPLE, LOOP,
                                         export_tum)


def expected_cells(o):
    """(run name, run bag, Algorithm, its subt_score score TF options and more options)
    of every cell, in Table I's order (run by run, systems in the manifest's order)."""
    return [
        ('sample_sr', SAMPLE, 'Odometry', ['--bag', SAMPLE, '--odom-only']),
        ('sample_sr', SAMPLE, 'SLAM bag', ['--bag', SAMPLE, '--slam-bag', o['slam_bag']]),
        ('sample_sr', SAMPLE, 'TUM', ['--trajectory', o['tum_sample_sr'], '--yaw-only',
                                      '--threshold', '2.5']),
        ('loop', LOOP, 'Odometry', ['--bag', LOOP, '--odom-only']),
        ('loop', LOOP, 'TUM', ['--trajectory', o['tum_shifted'], '--yaw-only',
                               '--threshold', '2.5']),
    ]


def csv_rows(text):
    return [row for row in csv.reader(io.StringIO(text)) if row and row[0] != 'Run']


def test_a_sweep_of_recorded_outputs_is_each_cells_subt_score_score(outputs, tmp_path):
    path = tmp_path / 'recorded.yaml'
    path.write_text(recorded_outputs.MANIFEST.format(sample=SAMPLE, loop=LOOP, **outputs))
    out = tmp_path / 'sweep'
    env = no_ros_env(tmp_path)
    # (the refusal works: a ROS module cannot be imported in that environment)
    p = subprocess.run([sys.executable, '-c', 'import rospkg'], env=env,
                       stderr=subprocess.PIPE, text=True)
    assert p.returncode != 0 and 'refused' in p.stderr
    printed = cli('sweep', path, '--out', out, '--jobs', '2', env=env)
    assert 'Table I (5 cells, 0 failed)' in printed
    expected = []
    for run, bag, algorithm, options in expected_cells(outputs):
        json_path = tmp_path / ('%s_%s.json' % (run, algorithm.replace(' ', '_')))
        table = cli('score', *options, '--ground-truth', os.path.join(GT, 'gt_sr_B.txt'),
                    '--fiducials', os.path.join(GT, 'fiducials_sr.txt'),
                    '--artifacts', bag + '.artifacts', '--run', run, '--algorithm', algorithm,
                    '--json', json_path, '--format', 'csv')
        rows = csv_rows(table.split('\n', 1)[1])
        assert [r[2] for r in rows] == [algorithm, algorithm + '.2D'] and rows[0][0] == run
        expected += rows
        cell = out / 'cells' / run / algorithm.replace(' ', '_')
        with open(cell / 'results.json') as f, open(json_path) as g:
            assert json.dumps(json.load(f), sort_keys=True) == json.dumps(json.load(g),
                                                                          sort_keys=True)
        assert (cell / 'results.rmse.txt').read_text() == \
            (tmp_path / (json_path.stem + '.rmse.txt')).read_text()
        assert (cell / 'cell.sh').read_text().count('subt_score score ') == 1
        assert (cell / 'plot.png').stat().st_size > 0
    with open(out / 'table.csv') as f:
        assert csv_rows(f.read()) == expected
    # the systems are not all the same row (the test would see nothing otherwise)
    assert len({tuple(r[3:]) for r in expected[0::2]}) >= 3


def test_a_cells_command_reruns_it_alone(outputs, tmp_path):
    """cell.sh is the cell's subt_score score: run from the cell's folder it writes
    the same results."""
    path = tmp_path / 'one.yaml'
    path.write_text(textwrap.dedent('''\
        runs:
          - bag: {sample}
        systems:
          - name: SLAM bag
            system: recorded
            outputs: {{sample_sr: {slam_bag}}}
        ''').format(sample=SAMPLE, slam_bag=outputs['slam_bag']))
    out = tmp_path / 'sweep'
    cli('sweep', path, '--out', out, env=no_ros_env(tmp_path))
    cell = out / 'cells' / 'sample_sr' / 'SLAM_bag'
    before = (cell / 'results.json').read_text()
    (cell / 'results.json').unlink()
    bindir = tmp_path / 'bin'
    bindir.mkdir()
    (bindir / 'subt_score').write_text('#!/bin/sh\nexec %s %s "$@"\n' % (sys.executable, CLI))
    (bindir / 'subt_score').chmod(0o755)
    env = dict(os.environ, PATH='%s:%s' % (bindir, os.environ['PATH']))
    subprocess.run(['sh', str(cell / 'cell.sh')], env=env, check=True, stdout=subprocess.DEVNULL,
                   cwd=str(tmp_path))
    assert (cell / 'results.json').read_text() == before


@pytest.mark.parametrize('system, words', [
    ('system: kiss_icp', 'with playback: false, systems odom_only or recorded'),
    ('system: recorded', 'outputs: RUN: FILE'),
    ('system: recorded\n    outputs: {sample_sr: nowhere.bag}', 'an output that exists'),
    ('system: recorded\n    outputs: {other: SLAM}', "outputs: names of the manifest's runs"),
    ('system: recorded\n    outputs: {sample_sr: SLAM}\n    runs: [sample_sr]',
     'runs not with system: recorded'),
    ('system: recorded\n    outputs: {sample_sr: SLAM}\n    args: {play_args: -u 10}',
     'args: score.launch arguments'),
    ('system: odom_only\n    outputs: {sample_sr: SLAM}', 'outputs only with system: recorded'),
])
def test_a_bad_recorded_manifest_is_refused_naming_its_line(outputs, tmp_path, system, words):
    from subt_scoring.errors import FormatError
    from subt_scoring.offline.sweep_manifest import read_manifest
    path = tmp_path / 'bad.yaml'
    path.write_text('playback: false\nruns:\n  - bag: %s\nsystems:\n  - name: S\n    %s\n' % (
        SAMPLE, system.replace('SLAM', str(outputs['slam_bag']))))
    with pytest.raises(FormatError) as e:
        read_manifest(str(path))
    assert words in str(e.value) and 'bad.yaml:' in str(e.value), str(e.value)


def test_a_played_manifest_with_no_ros_is_one_line_saying_so(tmp_path):
    """Without ROS, a manifest that plays its cells stops before anything runs, with one
    line naming what would work."""
    path = tmp_path / 'played.yaml'
    path.write_text('runs:\n  - bag: %s\nsystems:\n  - name: Odometry\n    system: odom_only\n'
                    % SAMPLE)
    p = subprocess.run([sys.executable, CLI, 'sweep', str(path), '--out', str(tmp_path / 'o')],
                       env=no_ros_env(tmp_path), stdout=subprocess.PIPE,
                       stderr=subprocess.STDOUT, text=True)
    assert p.returncode == 1 and p.stdout.count('\n') == 1, p.stdout
    assert 'needs ROS' in p.stdout and 'system: recorded' in p.stdout, p.stdout
    assert not (tmp_path / 'o').exists()
