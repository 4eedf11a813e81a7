"""`subt_score sample NAME --out DIR`: the sample runs with no ROS, the same bytes as
make bags writes (artifacts/NAME.bag), the committed coded artifacts and ground truth
beside them, and a printed score command that runs as printed."""

import progress  # (test/progress.py: no deadline, a stall)
import hashlib
import json
import os
import shlex
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CLI = os.path.join(REPO, 'scripts', 'subt_score')


def md5(path):
    with open(path, 'rb') as f:
        return hashlib.md5(f.read()).hexdigest()


def read(path):
    with open(path) as f:
        return f.read()


@pytest.mark.parametrize('name', ['sample_sr', 'sr_B_loop'])
def test_sample_writes_make_bags_bytes_and_a_command_that_scores_it(tmp_path, name):
    out = tmp_path / 'samples'
    p = progress.run([sys.executable, CLI, 'sample', name, '--out', str(out)],
                     capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    made = sorted(os.listdir(out))
    assert made == sorted([name + '.bag', name + '.bag.artifacts', 'gt_sr_B.txt',
                           'fiducials_sr.txt'])
    committed = os.path.join(REPO, 'artifacts', name + '.bag')
    if os.path.exists(committed):
        assert md5(out / (name + '.bag')) == md5(committed)
    assert read(out / (name + '.bag.artifacts')) == read(committed + '.artifacts')
    for f in ('gt_sr_B.txt', 'fiducials_sr.txt'):
        assert read(out / f) == read(os.path.join(REPO, 'ground_truth', f))
    lines = p.stdout.splitlines()
    command = lines[lines.index('score it with:') + 1].strip()
    argv = shlex.split(command)
    assert argv[:2] == ['subt_score', 'score']
    run = progress.run([sys.executable, CLI] + argv[1:], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    with open(out / (name + '.json')) as f:
        results = json.load(f)
    truth = json.loads(read(os.path.join(REPO, 'artifacts', name + '.truth.json')))
    # every coded artifact report of the generator's truth is scored
    coded = truth['reports'][name + '.bag.artifacts']
    assert results['reports'] == sum(1 for r in coded if r['kind'] != 'fiducial')


def test_an_unknown_sample_is_one_line(tmp_path):
    p = progress.run([sys.executable, CLI, 'sample', 'nope', '--out', str(tmp_path)],
                     capture_output=True, text=True)
    assert p.returncode == 1 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "invalid choice: 'nope'" in p.stderr
