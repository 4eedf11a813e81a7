"""The subt_score command line, run as a user runs it (a subprocess of the venv Python).

Bad input must end with exactly one line, `subt_score: <file>: <problem>`, and exit
code 1, never a traceback.
"""

import progress  # (test/progress.py: no deadline, a stall)
import json
import os
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(REPO, 'scripts', 'subt_score')
BAG = os.path.join(REPO, 'artifacts', 'sample_sr.bag')
MAIN = os.path.join(REPO, 'artifacts', 'sample_sr.bag.artifacts')
FAULTS = os.path.join(REPO, 'artifacts', 'sample_sr_faults.bag.artifacts')
GT = os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt')
FIDUCIALS = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')

pytestmark = pytest.mark.skipif(not os.path.exists(BAG), reason='the sample bag is made by make bags')


def cli(*args, cwd=None):
    return progress.run([sys.executable, SCRIPT] + [str(a) for a in args], cwd=cwd,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def inputs(artifacts=MAIN):
    return ['--ground-truth', GT, '--fiducials', FIDUCIALS, '--artifacts', artifacts]


def one_line_error(p, *fragments):
    assert p.returncode == 1, (p.stdout, p.stderr)
    assert 'Traceback' not in p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert lines[0].startswith('subt_score: '), lines[0]
    for f in fragments:
        assert f in lines[0], lines[0]
    return lines[0]


def test_score_writes_the_node_files_and_prints_table_one(tmp_path):
    out = tmp_path / 'odom.json'
    p = cli('score', '--bag', BAG, '--odom-only', *inputs(), '--json', out, '--csv',
            tmp_path / 'odom.csv')
    assert p.returncode == 0, p.stderr
    assert p.stderr == ''  # no progress bar when stderr is not a terminal
    assert '| sample_sr | 230    | Odometry    | 5/7   |' in p.stdout
    assert 'Odometry.2D' in p.stdout
    res = json.loads(out.read_text())
    assert res['score'] == 5 and res['reports'] == 7
    assert (tmp_path / 'odom.rmse.txt').read_text().startswith('# Time residual points RMSE')
    assert (tmp_path / 'odom.csv').read_text().startswith('label,time,status,scored,')
    # and the table subcommand reads it as before
    t = cli('table', '%s=Odometry' % out, '--format', 'csv')
    assert t.returncode == 0, t.stderr
    assert t.stdout.splitlines()[1].startswith('sample_sr,230,Odometry,5/7,')


def test_options_reach_the_results(tmp_path):
    out = tmp_path / 'x.json'
    p = cli('score', '--bag', BAG, '--odom-only', *inputs(FAULTS), '--json', out,
            '--rmse-file', tmp_path / 'series.txt', '--mode', 'unique', '--threshold', '2',
            '--run', 'named', '--algorithm', 'Wheels', '--format', 'latex')
    assert p.returncode == 0, p.stderr
    res = json.loads(out.read_text())
    assert (res['run'], res['mode'], res['threshold']) == ('named', 'unique', 2.0)
    assert res['score'] < 5 and (tmp_path / 'series.txt').exists()
    assert r'\begin{tabular}' in p.stdout and 'Wheels' in p.stdout


def test_default_results_path_is_the_launch_files(tmp_path):
    p = cli('score', '--bag', BAG, '--odom-only', *inputs(), cwd=str(tmp_path))
    assert p.returncode == 0, p.stderr
    assert (tmp_path / 'results' / 'sample_sr.json').exists()
    assert (tmp_path / 'results' / 'sample_sr.rmse.txt').exists()


def test_same_bag_twice_byte_identical(tmp_path):
    for name in ('a', 'b'):
        p = cli('score', '--bag', BAG, '--odom-only', *inputs(FAULTS), '--json',
                tmp_path / (name + '.json'), '--run', 'same')
        assert p.returncode == 0, p.stderr
    assert (tmp_path / 'a.json').read_bytes() == (tmp_path / 'b.json').read_bytes()
    assert (tmp_path / 'a.rmse.txt').read_bytes() == (tmp_path / 'b.rmse.txt').read_bytes()


def test_export_tum(tmp_path):
    out = tmp_path / 'darpa.tum'
    p = cli('export-tum', '--bag', BAG, '--odom-only', '--fiducials', FIDUCIALS,
            '--artifacts', MAIN, '-o', out, '--rate', 2)
    assert p.returncode == 0, p.stderr
    rows = [l.split() for l in out.read_text().splitlines() if not l.startswith('#')]
    assert len(rows) == 481 and all(len(r) == 8 for r in rows)  # 240.3 s at 2 Hz
    assert '481 poses of chinook/base in darpa' in p.stdout


def test_export_tum_without_alignment(tmp_path):
    p = cli('export-tum', '--bag', BAG, '--fiducials', FIDUCIALS, '--artifacts', MAIN,
            '-o', tmp_path / 'x.tum')
    one_line_error(p, MAIN + ': the fiducials never align map to darpa')
    assert not (tmp_path / 'x.tum').exists()


def test_missing_bag(tmp_path):
    one_line_error(cli('score', '--bag', tmp_path / 'nope.bag', *inputs(),
                       '--json', tmp_path / 'x.json'),
                   'subt_score: %s: no such file' % (tmp_path / 'nope.bag'))


def test_not_a_bag(tmp_path):
    fake = tmp_path / 'fake.bag'
    fake.write_text('not a bag\n')
    one_line_error(cli('score', '--bag', fake, *inputs(), '--json', tmp_path / 'x.json'),
                   'subt_score: %s: expected a ROS bag' % fake)


def test_bag_without_tf(tmp_path):
    import rosbag
    import rospy
    from std_msgs.msg import String
    path = tmp_path / 'chatter.bag'
    with rosbag.Bag(str(path), 'w') as bag:
        bag.write('/chatter', String('hi'), rospy.Time(1))
    one_line_error(cli('score', '--bag', path, *inputs(), '--json', tmp_path / 'x.json'),
                   'subt_score: %s: expected a bag with /tf messages' % path)


def test_malformed_artifacts_line(tmp_path):
    bad = tmp_path / 'bad.artifacts'
    bad.write_text(open(MAIN).read() + 'drill 1566248250.46 1 2 cam 0 0 0 base 1 2\n')
    line = one_line_error(cli('score', '--bag', BAG, '--odom-only', *inputs(bad), '--json',
                              tmp_path / 'x.json'))
    n = len(open(MAIN).read().splitlines()) + 1
    assert line.startswith('subt_score: %s:%d: expected 12 columns' % (bad, n)), line
    assert not (tmp_path / 'x.json').exists()


def test_malformed_trajectory(tmp_path):
    tum = tmp_path / 'x.tum'
    tum.write_text('1566248111.46 0 0 0 0 0 0 1\n1566248112.46 0 0 0 0 0 1\n')
    one_line_error(cli('score', '--trajectory', tum, *inputs(), '--json', tmp_path / 'x.json'),
                   'subt_score: %s:2: expected 8 columns' % tum)


@pytest.mark.parametrize('extra, fragment', [
    (['--bag', BAG, '--trajectory', 'x.tum'], '--trajectory replaces'),
    (['--bag', BAG, '--slam-bag', BAG, '--odom-only'], 'contradicts --slam-bag'),
    (['--bag', BAG, '--initialize-flat', '--yaw-only'], 'exclude each other'),
    (['--bag', BAG, '--mode', 'darpa'], "mode: 'darpa' is not one of paper, unique"),
    (['--bag', BAG, '--threshold', '0'], 'threshold: must be > 0 m'),
    ([], 'no TF source'),
])
def test_contradictory_options(tmp_path, extra, fragment):
    one_line_error(cli('score', *extra, *inputs(), '--json', tmp_path / 'x.json'), fragment)


def test_missing_input_file(tmp_path):
    one_line_error(cli('score', '--bag', BAG, '--ground-truth', tmp_path / 'gt.txt',
                       '--fiducials', FIDUCIALS, '--artifacts', MAIN, '--json',
                       tmp_path / 'x.json'),
                   '%s: no such file (the ground_truth file)' % (tmp_path / 'gt.txt'))


def test_unwritable_output(tmp_path):
    blocker = tmp_path / 'file'
    blocker.write_text('')
    target = blocker / 'x.json'  # a directory that is a file
    one_line_error(cli('score', '--bag', BAG, '--odom-only', *inputs(), '--json', target),
                   'subt_score: %s: cannot write it' % target)


def test_table_errors_still_one_line(tmp_path):
    one_line_error(cli('table', tmp_path / 'none.json'), 'not a results JSON file')


def test_plot_draws_a_scored_run_and_refuses_a_non_results_file(tmp_path):
    out = tmp_path / 'r.json'
    assert cli('score', '--bag', BAG, '--odom-only', '--ground-truth', GT, '--fiducials', FIDUCIALS,
               '--artifacts', MAIN, '--json', out).returncode == 0
    tum = tmp_path / 'r.tum'
    assert cli('export-tum', '--bag', BAG, '--odom-only', '--fiducials', FIDUCIALS, '--artifacts',
               MAIN, '-o', tum).returncode == 0
    png = tmp_path / 'r.png'
    p = cli('plot', out, '--ground-truth', GT, '--fiducials', FIDUCIALS, '--trajectory', tum, '-o', png)
    assert p.returncode == 0, p.stderr
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and png.stat().st_size > 20000
    one_line_error(cli('plot', GT, '--ground-truth', GT, '-o', png), 'not a results JSON file')


@pytest.mark.parametrize('args, fragment', [
    ([], 'the following arguments are required: command'),
    (['score'], 'score: the following arguments are required: --ground-truth'),
    (['score', '--bag', BAG, '--threshold', 'x'], "argument --threshold: invalid float value: 'x'"),
    (['export-tum', '--rate'], 'argument --rate: expected one argument'),
    (['table'], 'table: the following arguments are required'),
    (['frobnicate'], "invalid choice: 'frobnicate'"),
    (['score', '--bogus'] + inputs(), 'unrecognized arguments: --bogus'),
])
def test_usage_errors_are_one_line_and_exit_1(args, fragment):
    """argparse itself prints its usage and exits 2; the CLI's contract is one line, 1."""
    line = one_line_error(cli(*args), fragment)
    assert line.endswith('--help)'), line


def test_help_still_exits_0():
    p = cli('score', '--help')
    assert p.returncode == 0 and p.stdout.startswith('usage: subt_score score')


@pytest.fixture(scope='module')
def scored_results(tmp_path_factory):
    out = tmp_path_factory.mktemp('scored') / 'r.json'
    p = cli('score', '--bag', BAG, '--odom-only', *inputs(), '--json', out)
    assert p.returncode == 0, p.stderr
    return json.loads(out.read_text())


@pytest.mark.parametrize('edit, fragment', [
    (lambda r: {}, "no 'run'"),
    (lambda r: [r], 'expected an object, got list'),
    (lambda r: dict(r, length_m='far'), "'length_m' is \"far\", expected null or a number"),
    (lambda r: {k: v for k, v in r.items() if k != 'max_error_2d'}, "no 'max_error_2d'"),
    (lambda r: dict(r, score='5'), "'score' is \"5\", expected an integer >= 0"),
    (lambda r: dict(r, score=float('nan')), "'score' is NaN, expected an integer >= 0"),
    (lambda r: dict(r, reports_detail={}), 'reports_detail is not a list'),
    (lambda r: dict(r, reports_detail=[dict(r['reports_detail'][0], position=[1, 2])]),
     'reports_detail[0].position is [1, 2], expected null or 3 numbers'),
    (lambda r: dict(r, final=[]), "'final' is [], expected an object"),
])
def test_malformed_results_file(tmp_path, scored_results, edit, fragment):
    """A results file with a key missing or of the wrong type was a KeyError or TypeError
    traceback from `table` and `plot`; now one line naming the file and the key."""
    path = tmp_path / 'edited.json'
    path.write_text(json.dumps(edit(scored_results)))
    for args in (['table', path], ['plot', path, '--ground-truth', GT, '-o', tmp_path / 'x.png']):
        one_line_error(cli(*args), '%s: not a results JSON file (' % path, fragment)
    assert not (tmp_path / 'x.png').exists()


def test_table_reads_a_scored_file_unchanged(tmp_path, scored_results):
    path = tmp_path / 'same.json'
    path.write_text(json.dumps(scored_results))
    p = cli('table', path)
    assert p.returncode == 0 and '5/7' in p.stdout, p.stderr


@pytest.mark.parametrize('rate', ['inf', '1e-300', '2e9', '0', '-1', 'nan'])
def test_export_tum_refuses_a_rate_without_a_sample_period(tmp_path, rate):
    """--rate inf gave a zero step (ValueError from range) and 1e-300 an infinite one
    (OverflowError), both tracebacks."""
    one_line_error(cli('export-tum', '--bag', BAG, '--odom-only', '--fiducials', FIDUCIALS,
                       '--artifacts', MAIN, '-o', tmp_path / 'x.tum', '--rate', rate),
                   'rate: must be a number of Hz > 0 and <= 1e9, got')
    assert not (tmp_path / 'x.tum').exists()


def test_export_tum_one_sample_at_a_very_low_rate(tmp_path):
    out = tmp_path / 'slow.tum'
    p = cli('export-tum', '--bag', BAG, '--odom-only', '--fiducials', FIDUCIALS,
            '--artifacts', MAIN, '-o', out, '--rate', '1e-6')
    assert p.returncode == 0, p.stderr
    assert len([l for l in out.read_text().splitlines() if not l.startswith('#')]) == 1


def test_an_empty_results_path_is_named():
    """`table ''` said `subt_score: : not a results JSON file`, naming nothing."""
    one_line_error(cli('table', ''), "subt_score: '': not a results JSON file")


@pytest.mark.parametrize('name', ['\r', 'a\nb', 'tab\there', '\x1b[31m'])
def test_control_characters_in_a_name_stay_on_one_line(tmp_path, name):
    """A path or frame with a CR or LF (legal on Linux) split the error line in two."""
    line = one_line_error(cli('table', name), 'not a results JSON file')
    assert repr(name)[1:-1] in line
    line = one_line_error(cli('score', '--bag', BAG, '--odom-only', '--ground-truth', GT,
                              '--fiducials', tmp_path / name, '--artifacts', MAIN,
                              '--json', tmp_path / 'x.json'), 'no such file')
    assert repr(name)[1:-1] in line


@pytest.mark.parametrize('command, frame, fragment', [
    ('score', '', "map_frame: a frame id is required, got ''"),
    ('score', '/map', "map_frame: '/map': tf2 frame ids cannot start with /"),
    ('export-tum', '', "map_frame: a frame id is required, got ''"),
    ('export-tum', 'my map', "map_frame: 'my map': a frame id has no whitespace"),
])
def test_a_map_frame_tf2_cannot_take_is_refused(tmp_path, command, frame, fragment):
    """--map-frame '' (or '/map') went through to tf2, which printed a warning per lookup
    and the run ended with 'the fiducials never align  to darpa'."""
    out = ['--json', tmp_path / 'x.json'] if command == 'score' else ['-o', tmp_path / 'x.tum']
    inputs_ = inputs() if command == 'score' else inputs()[2:]
    p = cli(command, '--bag', BAG, '--odom-only', '--map-frame', frame, *inputs_, *out)
    one_line_error(p, fragment)


@pytest.mark.parametrize('twice', [['--bag', BAG, '--odom-only'],
                                   ['--slam-bag', os.path.join(REPO, 'artifacts', '.', 'sample_sr.bag')]])
def test_the_same_bag_twice_is_refused(tmp_path, twice):
    """The same bag given twice filled stderr with one tf2 TF_REPEATED_DATA warning per
    transform (thousands of lines) before any result."""
    p = cli('score', '--bag', BAG, *twice, *inputs(), '--json', tmp_path / 'x.json')
    one_line_error(p, 'the same bag as --bag %s; give each bag once' % BAG)
    assert 'TF_REPEATED_DATA' not in p.stderr
