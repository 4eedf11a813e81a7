"""`subt_score check` and its core (subt_scoring.offline.check): requirements, keys, lines, exit
codes, JUnit and Markdown.

The expected values are read from the results files with `json` and worked out here by
hand (margins, baseline limits, counts of statuses), never taken from check's own output;
the JUnit files are read back by catkin's own reader (catkin_test_results) as well.
"""

import json
import math
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from subt_scoring.offline import check as chk

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(REPO, 'scripts', 'subt_score')
ART = os.path.join(REPO, 'artifacts')
GT = os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt')
FIDUCIALS = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')


def cli(*args):
    return subprocess.run([sys.executable, SCRIPT] + [str(a) for a in args],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=300)


def results(**changes):
    """A small results file of the contract (a run with three reports)."""
    detail = [
        {'label': 'drill', 'time': 10.0, 'position': [1.0, 2.0, 0.0], 'gt_index': 0,
         'error': 0.5, 'error_2d': 0.4, 'scored': True, 'status': 'scored', 'reason': None},
        {'label': 'backpack', 'time': 20.0, 'position': [5.0, 2.0, 0.0], 'gt_index': 1,
         'error': 6.0, 'error_2d': 6.0, 'scored': False, 'status': 'missed', 'reason': 'far'},
        {'label': 'survivor', 'time': 30.0, 'position': None, 'gt_index': None,
         'error': None, 'error_2d': None, 'scored': False, 'status': 'no_transform',
         'reason': 'no TF'}]
    out = {'run': 'r', 'score': 1, 'reports': 3, 'rmse': 1.92, 'min_error': 0.5,
           'max_error': 6.0, 'score_2d': 1, 'rmse_2d': 1.9, 'min_error_2d': 0.4,
           'max_error_2d': 6.0, 'relative_rmse': None, 'mode': 'paper', 'threshold': 5.0,
           'duration_s': 100.0, 'length_m': 80.0,
           'alignment': {'fiducials': ['fiducial_4', 'fiducial_5', 'fiducial_6'],
                         'T_darpa_map': None, 'rms_residual': 0.02},
           'reports_detail': detail,
           'thresholds': {'2.5': {'score': 1, 'score_2d': 1}, '5.0': {'score': 1, 'score_2d': 1}},
           'tf_dropped': False, 'tf_repeated': {'map -> chinook/odom': 2}}
    out.update(changes)
    return out


def write(tmp_path, name, data):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return str(path)


# ---------------------------------------------------------------- requirements

@pytest.mark.parametrize('text, key, op, number, bop, operand', [
    ('rmse <= 1.5', 'rmse', '<=', 1.5, None, None),
    ('score>=7', 'score', '>=', 7.0, None, None),
    ('  map.coverage@0.5 > 25 ', 'map.coverage@0.5', '>', 25.0, None, None),
    ('tf_dropped == false', 'tf_dropped', '==', 0.0, None, None),
    ('rmse < 2e-1', 'rmse', '<', 0.2, None, None),
    ('rmse <= baseline * 1.1', 'rmse', '<=', None, '*', 1.1),
    ('score >= baseline - 1', 'score', '>=', None, '-', 1.0),
    ('score >= baseline', 'score', '>=', None, '', None),
    ('*/rmse <= baseline/2', '*/rmse', '<=', None, '/', 2.0),
])
def test_requirements_parse(text, key, op, number, bop, operand):
    r = chk.parse_requirement(text)
    assert (r.key, r.op, r.number, r.baseline_op, r.operand) == (key, op, number, bop, operand)


@pytest.mark.parametrize('text', ['rmse =< 1.5', 'rmse <= ', 'rmse', '<= 1.5', 'rmse != 1',
                                  'rmse <= 1.5 m', 'rmse <= baseline ** 2', 'rmse <= base',
                                  'rmse <= baseline / 0', 'rmse <= 1,5'])
def test_a_malformed_requirement_is_an_error_saying_what_is_expected(text):
    with pytest.raises(chk.CheckError, match='expected KEY OP LIMIT|baseline / 0'):
        chk.parse_requirement(text)


# ---------------------------------------------------------------- keys

def test_keys_of_a_results_file():
    r = results(final=dict(results(), rmse=0.7, score=2, thresholds={}))
    keys = chk.keys_of(r)
    assert keys['rmse'] == 1.92 and keys['reports'] == 3 and keys['duration_s'] == 100.0
    assert keys['relative_rmse'] is None                     # null: there, without a value
    assert keys['tf_dropped'] == 0.0                         # false as 0
    assert keys['score@2.5'] == 1 and keys['score_2d@5'] == 1
    assert (keys['status.scored'], keys['status.missed'], keys['status.no_transform'],
            keys['status.unaligned']) == (1, 1, 1, 0)
    assert keys['alignment.fiducials'] == 3 and keys['alignment.rms_residual'] == 0.02
    assert keys['final.rmse'] == 0.7 and keys['final.score'] == 2
    # not numbers: the run's name, the mode, a matrix, frame links
    assert not {'run', 'mode', 'alignment.T_darpa_map'} & set(keys)
    assert not any('chinook' in k for k in keys)


def test_map_and_slam_input_keys():
    curve = [{'tolerance_m': t, 'coverage': c, 'deviation': d}
             for t, c, d in ((0.5, 20.0, 30.0), (1.0, 27.9, 11.2), (2.0, 35.0, None))]
    r = results(map={'coverage': 27.9, 'deviation': 11.2, 'tolerance_m': 1.0, 'curve': curve,
                     'points': 1000, 'crop': None, 'source': 'x',
                     'top_view': {'cell_m': 1.0, 'origin': [0, 0], 'rows': ['.o']}},
                slam_input={'topic': '/x', 'scans': 1230, 'processed': 1228, 'dropped': 2})
    keys = chk.keys_of(r)
    assert keys['map.coverage'] == 27.9 and keys['map.deviation'] == 11.2
    assert keys['map.coverage@0.5'] == 20.0 and keys['map.deviation@1'] == 11.2
    assert keys['map.deviation@2'] is None and keys['map.points'] == 1000
    assert keys['slam_input.dropped'] == 2 and keys['slam_input.scans'] == 1230
    assert not any(k.startswith('map.top_view') or k == 'map.crop' for k in keys)


def test_team_keys_are_per_robot(tmp_path):
    team = results(score=3, reports=5, alignment={'chinook': {'fiducials': []}},
                   team={'robots': ['chinook', 'husky'], 'contributed': {'chinook': 2}},
                   robots={'chinook': results(rmse=0.4, score=2),
                           'husky': results(rmse=7.84, relative_rmse=0.3)})
    keys = chk.keys_of(team)
    assert keys['score'] == 3 and keys['chinook/rmse'] == 0.4 and keys['husky/rmse'] == 7.84
    assert keys['husky/relative_rmse'] == 0.3 and keys['team.contributed.chinook'] == 2
    v = chk.check(write(tmp_path, 'team.json', team), ['husky/rmse <= 1', 'chinook/score >= 2'])
    assert [o.status for o in v.outcomes] == ['fail', 'pass'] and v.code == 1
    assert v.outcomes[0].message.startswith('husky/rmse 7.84 > 1.00 ')


def sweep_folder(tmp_path):
    """A sweep's output as `subt_score sweep` leaves it: two cells done, one failed."""
    out = tmp_path / 'sweep'
    cells = {('sample_sr', 'Odometry', 'Odometry'): results(rmse=4.39, score=5),
             ('sample_sr', 'My_SLAM', 'My SLAM'): results(rmse=0.3, score=7),
             ('sr_lidar', 'KISS-ICP', 'KISS-ICP'): None}
    for (run, directory, name), data in cells.items():
        d = out / 'cells' / run / directory
        d.mkdir(parents=True)
        (d / 'cell.launch').write_text(
            '<launch><include file="x"><arg name="algorithm" value="%s"/></include></launch>'
            % name)
        if data is not None:
            (d / 'results.json').write_text(json.dumps(data))
        (d / 'launch.log').write_text('it crashed\n')
    (out / 'table.csv').write_text('Run,Length,Algorithm,Score\nsample_sr,80,My SLAM,7/3\n'
                                   'sample_sr,80,Odometry,5/3\nsr_lidar,-,KISS-ICP,failed\n')
    return str(out)


def test_sweep_keys_are_per_cell(tmp_path):
    folder = sweep_folder(tmp_path)
    s = chk.load_subject(folder)
    assert s.kind == 'sweep'
    assert s.keys['sample_sr/Odometry/rmse'] == 4.39 and s.keys['sample_sr/My_SLAM/rmse'] == 0.3
    assert [label for label, _ in s.runs] == ['My SLAM', 'Odometry']   # table.csv's order
    v = chk.check(folder, ['*/rmse <= 1', 'sample_sr/My_SLAM/score >= 7',
                           'sr_lidar/KISS-ICP/rmse <= 2'])
    by = {o.name: o for o in v.outcomes}
    assert by['sample_sr/Odometry/rmse <= 1'].status == 'fail'
    assert by['sample_sr/My_SLAM/rmse <= 1'].status == 'pass'
    assert by['sample_sr/My_SLAM/score >= 7'].status == 'pass'
    failed = by['sr_lidar/KISS-ICP/rmse <= 2']
    assert failed.status == 'error' and 'launch.log' in failed.message
    assert v.code == 2 and len(v.outcomes) == 4


# ---------------------------------------------------------------- lines

def line_of(tmp_path, data, text, baseline=None):
    path = write(tmp_path, 'now.json', data)
    base = write(tmp_path, 'old.json', baseline) if baseline is not None else None
    v = chk.check(path, [text], base)
    assert len(v.outcomes) == 1
    return v.outcomes[0]


def test_a_failure_line_gives_value_limit_and_margin(tmp_path):
    o = line_of(tmp_path, results(rmse=1.92), 'rmse <= 1.5')
    assert o.status == 'fail'
    assert o.line == 'FAIL  rmse 1.92 > 1.50 (required rmse <= 1.50; margin -0.42)'
    assert (o.value, o.limit) == (1.92, 1.5) and math.isclose(o.margin, 1.5 - 1.92)
    o = line_of(tmp_path, results(rmse=0.45), 'rmse <= 1.5')
    assert o.line == 'ok    rmse 0.45 <= 1.50 (margin 1.05)'


def test_counts_print_as_integers_and_close_values_apart(tmp_path):
    assert line_of(tmp_path, results(score=6), 'score >= 7').line == \
        'FAIL  score 6 < 7 (required score >= 7; margin -1)'
    # 1.4999 and 1.5 would both be 1.50: as many decimals as it takes
    o = line_of(tmp_path, results(rmse=1.5012), 'rmse <= 1.5')
    assert o.message.startswith('rmse 1.501 > 1.500 ') and 'margin -0.001' in o.message
    o = line_of(tmp_path, results(rmse=1.5), 'rmse < 1.5')
    assert o.message.startswith('rmse 1.50 >= 1.50 ')
    assert line_of(tmp_path, results(score=1), 'score == 2').message.startswith('score 1 != 2 ')


def test_a_null_value_fails_and_says_so(tmp_path):
    o = line_of(tmp_path, results(), 'relative_rmse <= 1')
    assert o.status == 'fail' and o.message.startswith('relative_rmse null (required ')


def test_baseline_requirements(tmp_path):
    o = line_of(tmp_path, results(rmse=0.61), 'rmse <= baseline * 1.1', results(rmse=0.5))
    # 0.5 * 1.1 = 0.55
    assert o.status == 'fail' and math.isclose(o.limit, 0.55)
    assert o.message == ('rmse 0.61 > 0.55 (required rmse <= baseline * 1.1 = 0.55, '
                         'baseline 0.50; margin -0.06)')
    o = line_of(tmp_path, results(score=6), 'score >= baseline - 1', results(score=8))
    assert o.message == 'score 6 < 7 (required score >= baseline - 1 = 7, baseline 8; margin -1)'
    o = line_of(tmp_path, results(score=7), 'score >= baseline - 1', results(score=8))
    assert o.status == 'pass'
    o = line_of(tmp_path, results(), 'rmse <= baseline')
    assert o.status == 'error' and '--baseline' in o.message
    o = line_of(tmp_path, results(), 'relative_rmse <= baseline', results())
    assert o.status == 'error' and 'no value' in o.message


def test_a_missing_key_lists_the_nearest(tmp_path):
    o = line_of(tmp_path, results(), 'rmse2d <= 1')
    assert o.status == 'error' and 'no such key in now.json' in o.message
    assert 'nearest: rmse_2d' in o.message
    o = line_of(tmp_path, results(), 'map.coverage >= 20')
    assert o.status == 'error' and 'the run scored no map' in o.message


def test_an_unreadable_file_is_an_error_for_each_requirement(tmp_path):
    bad = tmp_path / 'bad.json'
    bad.write_text('{"run": ')
    v = chk.check(str(bad), ['rmse <= 1', 'score >= 1'])
    assert [o.status for o in v.outcomes] == ['error', 'error'] and v.code == 2
    assert all('bad.json: not a results JSON file' in o.message for o in v.outcomes)


# ---------------------------------------------------------------- the command line, CI files

def test_exit_codes_lines_junit_and_markdown(tmp_path):
    from catkin.test_results import read_junit2
    now = write(tmp_path, 'now.json', results(rmse=1.92, score=1))
    junit, md = tmp_path / 'gate.xml', tmp_path / 'gate.md'
    p = cli('check', now, '--require', 'rmse <= 1.5', '--require', 'score >= 1',
            '--require', 'max_error <= 10', '--junit', junit, '--markdown', md)
    assert p.returncode == 1, p.stderr
    lines = p.stdout.splitlines()
    assert lines[:3] == ['FAIL  rmse 1.92 > 1.50 (required rmse <= 1.50; margin -0.42)',
                         'ok    score 1 >= 1 (margin 0)',
                         'ok    max_error 6.00 <= 10.00 (margin 4.00)']
    assert lines[3] == 'subt_score check: 1 of 3 requirements failed (%s)' % now
    assert read_junit2(str(junit)) == (3, 0, 1, 0)        # tests, errors, failures, skipped
    root = ET.parse(str(junit)).getroot()
    assert root.tag == 'testsuites' and 'tests' not in root.attrib   # counts once only
    suite = root.find('testsuite')
    cases = suite.findall('testcase')
    assert [c.get('name') for c in cases] == ['rmse <= 1.5', 'score >= 1', 'max_error <= 10']
    failure = cases[0].find('failure')
    assert failure.get('message') == failure.text == lines[0][6:]
    props = {(p.get('name'), p.get('value')) for p in suite.find('properties')}
    assert ('tool', 'subt_scoring %s' % chk.__version__) in props
    assert ('requirement', 'rmse <= 1.5') in props
    text = md.read_text()
    assert text.startswith('### SLAM score gate: FAILED')
    assert '| **FAIL** | `rmse <= 1.5` | 1.92 | 1.50 | -0.42 |' in text
    assert '| r   | 80     | -         | 1/3   | 1.92 | 0.50    | 6.00    |' in text

    p = cli('check', now, '--require', 'rmse <= 2')
    assert p.returncode == 0 and p.stdout.splitlines()[-1].startswith('subt_score check: all 1')
    p = cli('check', now, '--require', 'rmse <= 2', '--require', 'rmse =< 2', '--junit', junit)
    assert p.returncode == 2 and "ERROR 'rmse =< 2': expected KEY OP LIMIT" in p.stdout
    assert read_junit2(str(junit)) == (2, 1, 0, 0)
    error = ET.parse(str(junit)).getroot().find('testsuite').findall('testcase')[1].find('error')
    assert error.get('message') == error.text
    p = cli('check', tmp_path / 'nowhere.json', '--require', 'rmse <= 2')
    assert p.returncode == 2 and 'nowhere.json: not a results JSON file' in p.stdout
    p = cli('check', now)                                   # no --require: a usage error
    assert p.returncode == 1 and p.stderr.startswith('subt_score: check: ')


def test_baseline_from_the_command_line(tmp_path):
    now = write(tmp_path, 'now.json', results(rmse=0.61))
    old = write(tmp_path, 'old.json', results(rmse=0.5))
    p = cli('check', now, '--require', 'rmse <= baseline * 1.1', '--baseline', old)
    assert p.returncode == 1
    assert p.stdout.splitlines()[0].startswith('FAIL  rmse 0.61 > 0.55 ')


SAMPLE_BAG = os.path.join(ART, 'sample_sr.bag')


@pytest.mark.skipif(not os.path.exists(SAMPLE_BAG), reason='the sample bag is made by make bags')
def test_a_real_run_offline_and_its_keys(tmp_path):
    """The sample run scored offline with an extra threshold: every number check reads is
    the one the file holds (read here with json), the counted ones counted here."""
    out = tmp_path / 'sample.json'
    p = cli('score', '--bag', SAMPLE_BAG, '--odom-only', '--ground-truth', GT, '--fiducials',
            FIDUCIALS, '--artifacts', os.path.join(ART, 'sample_sr.bag.artifacts'),
            '--thresholds', '2.5', '--json', out)
    assert p.returncode == 0, p.stderr
    data = json.loads(out.read_text())
    keys = chk.load_subject(str(out)).keys
    for key in ('score', 'reports', 'rmse', 'max_error', 'score_2d', 'relative_rmse',
                'duration_s', 'length_m'):
        assert keys[key] == data[key], key
    assert keys['score@2.5'] == data['thresholds']['2.5']['score']
    assert keys['final.rmse'] == data['final']['rmse']
    statuses = [d['status'] for d in data['reports_detail']]
    assert keys['status.scored'] == statuses.count('scored') == data['score']
    assert keys['status.missed'] == statuses.count('missed')
    assert keys['alignment.fiducials'] == len(data['alignment']['fiducials'])
    assert keys['tf_dropped'] == 0
    limit = round(data['rmse'] - 0.5, 1)     # below the run's RMSE: the gate is red
    p = cli('check', out, '--require', 'rmse <= %g' % limit, '--require', 'score >= %d'
            % data['score'])
    assert p.returncode == 1
    assert p.stdout.splitlines()[0] == 'FAIL  rmse %.2f > %.2f (required rmse <= %.2f; ' \
        'margin %.2f)' % (data['rmse'], limit, limit, limit - data['rmse'])


def test_check_and_report_need_no_ros(tmp_path):
    """They read JSON: importing them (and the sweep folder reader) with no ROS in the
    environment loads no ROS module and none of the package's C++ ones, and a check and a
    report of a results file work there."""
    now = write(tmp_path, 'now.json', results())
    code = ('import sys; sys.path.insert(0, %r)\n'
            'from subt_scoring.offline import check, report, sweep\n'
            'v = check.check(%r, ["rmse <= 1.5"])\n'
            'report.write_report(%r, [%r], verdict=v)\n'
            'heavy = [m for m in sys.modules if m.split(".")[0] in ("rospy", "rosbag", "genpy",\n'
            '         "rosgraph", "tf2_ros", "rospkg") or m.startswith("subt_scoring._")]\n'
            'print(v.code, heavy)\n' % (os.path.join(REPO, 'src'), now,
                                        str(tmp_path / 'r.html'), now))
    p = subprocess.run([sys.executable, '-c', code], env={'PATH': '/usr/bin:/bin'},
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ['1', '[]']
    assert 'rmse 1.92 &gt; 1.50' in (tmp_path / 'r.html').read_text()
