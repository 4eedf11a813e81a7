"""doc/ci.md's whole path, as a SLAM team runs it: its CI job script
(examples/ci/score_slam.sh) runs its .test file (examples/ci/slam_gate.test: the SLAM's
launch + score.launch + score_gate) with rostest, on the course run sr_B_loop.

- "their SLAM" is the run's SLAM-like estimate (slam_replay): the gate is green, the job
  exits 0 and keeps report.html, the JUnit file and the Markdown summary;
- "their SLAM" after a bad change is that estimate with a drift added
  (test/rostest/drifting_slam.launch): the gate is red, the job exits non-zero and
  prints "FAIL  rmse X > 1.50 ...", X the results file's RMSE (read here), and still
  keeps the report, whose verdict says why.

And score_gate, when the run it waits for makes no progress, gives up after its
`~stall_s` with a line saying so and still weighs the numbers the results file holds.
The files doc/ci.md shows are these files, byte for byte.
"""

import progress  # (test/progress.py: no deadline, a stall)
import json
import os
import re
import shutil
import subprocess

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CI = os.path.join(REPO, 'examples', 'ci')
BAG = os.path.join(REPO, 'artifacts', 'sr_B_loop.bag')
WS = os.path.join(REPO, '.ws')
RATE = 50   # lockstep: the numbers are those of any rate


def fenced_blocks(text):
    return [m.group(1) for m in re.finditer(r'^```[a-z]*\n(.*?)^```', text, re.S | re.M)]


@pytest.mark.parametrize('name', ['slam_gate.test', 'score_slam.sh', 'their_slam.launch'])
def test_the_doc_shows_the_files_as_they_are(name):
    with open(os.path.join(REPO, 'doc', 'ci.md'), encoding='utf-8') as f:
        blocks = fenced_blocks(f.read())
    with open(os.path.join(CI, name), encoding='utf-8') as f:
        assert f.read() in blocks, 'doc/ci.md does not show examples/ci/%s as it is' % name


needs_ros = pytest.mark.skipif(
    not (shutil.which('rostest') and os.path.exists(BAG) and
         os.path.exists(os.path.join(WS, 'devel', 'setup.bash'))),
    reason='needs the built workspace (make build), rostest and sr_B_loop.bag (make bags)')


def job(tmp_path, name, test_args):
    """Run the CI job script as a CI runner would; (exit status, its output, OUT)."""
    out = tmp_path / name
    env = dict(os.environ, WS=WS, OUT=str(out), TEST_ARGS=test_args,
               ROS_HOME=str(tmp_path / ('ros_' + name)))
    env.pop('GITHUB_STEP_SUMMARY', None)
    p = progress.run(['bash', os.path.join(CI, 'score_slam.sh')], cwd=str(tmp_path), env=env,
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return p.returncode, p.stdout, out


def junit_counts(path):
    from catkin.test_results import read_junit2
    return read_junit2(str(path))


@needs_ros
def test_a_good_slam_is_green_and_a_drifting_one_red(tmp_path):
    code, output, out = job(tmp_path, 'good', 'rate:=%d' % RATE)
    assert code == 0, output[-4000:]
    results = json.loads((out / 'results.json').read_text())
    assert results['score'] == results['reports'] == 12 and results['rmse'] < 1.0
    assert junit_counts(out / 'gate.xml') == (5, 0, 0, 0)
    assert 'ok    rmse %.2f <= 1.50' % results['rmse'] in output
    assert (out / 'gate.md').read_text().startswith('### SLAM score gate: passed')
    page = (out / 'report.html').read_text()
    assert 'Verdict: passed' in page and '12/12' in page

    drift = os.path.join(REPO, 'test', 'rostest', 'drifting_slam.launch')
    code, output, out = job(tmp_path, 'bad', 'rate:=%d slam_launch:=%s' % (RATE, drift))
    assert code != 0, output[-4000:]
    bad = json.loads((out / 'results.json').read_text())
    assert bad['rmse'] > 1.5 > results['rmse']
    line = 'FAIL  rmse %.2f > 1.50 (required rmse <= 1.50; margin %.2f)' % (
        bad['rmse'], 1.5 - bad['rmse'])
    assert line in output, output[-4000:]
    tests, errors, failures, _ = junit_counts(out / 'gate.xml')
    assert tests == 5 and errors == 0 and failures >= 1
    page = (out / 'report.html').read_text()
    assert 'Verdict: FAILED' in page and 'rmse %.2f &gt; 1.50' % bad['rmse'] in page
    assert 'slam gate: exit %d; report: %s' % (code, out / 'report.html') in output


@needs_ros
def test_the_gate_gives_up_on_a_run_that_does_not_move_and_prints_its_numbers(tmp_path):
    """No scoring node at all (nothing moves): the gate fails after ~stall_s, says it gave
    up, and still prints each requirement's line on what the results file holds."""
    import sys
    sys.path.insert(0, os.path.join(REPO, 'test'))
    from ros_processes import ros_master
    results = tmp_path / 'partial.json'
    results.write_text(json.dumps({
        'run': 'r', 'score': 2, 'reports': 5, 'rmse': 2.5, 'min_error': 0.5,
        'max_error': 4.0, 'score_2d': 2, 'rmse_2d': 2.4, 'min_error_2d': 0.5,
        'max_error_2d': 4.0, 'relative_rmse': None, 'length_m': 10.0, 'reports_detail': []}))
    junit = tmp_path / 'gate.xml'
    with ros_master() as env:
        env = dict(env, ROS_HOME=str(tmp_path / 'ros'))
        p = progress.run(['rosrun', 'subt_scoring', 'score_gate', '--text',
                            '_scoring_node:=/nobody', '_stall_s:=2.0', '_results:=%s' % results,
                            '_require:=rmse <= 1.5', '_junit:=%s' % junit], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert p.returncode != 0, p.stdout
    assert 'score_gate: ERROR gave up waiting for /nobody/done: no progress for 2 s' in p.stdout
    assert 'score_gate: FAIL  rmse 2.50 > 1.50 (required rmse <= 1.50; margin -1.00)' in p.stdout
    assert junit_counts(junit) == (2, 1, 1, 0)
