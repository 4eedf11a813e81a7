"""Provenance: every results file says which tool version made it and which ground truth
it was scored against (hashes computed here with hashlib), and the version is
package.xml's."""

import hashlib
import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from subt_scoring import __version__
from subt_scoring.offline import provenance
from subt_scoring.core.config import ScoringConfig

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ART = os.path.join(REPO, 'artifacts')
GT = os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt')
FIDUCIALS = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')
BAG = os.path.join(ART, 'sr_team.bag')


def sha256(path):
    with open(path, 'rb') as f:
        return hashlib.sha256(f.read()).hexdigest()


def test_the_version_is_package_xmls():
    root = ET.parse(os.path.join(REPO, 'package.xml')).getroot()
    assert __version__ == root.find('version').text.strip()


def test_a_runs_provenance(tmp_path):
    art = tmp_path / 'run.artifacts'
    art.write_text('# nothing\n')
    cloud = tmp_path / 'survey.pcd'
    cloud.write_bytes(b'\0' * 3000000)     # hashed in chunks
    cfg = ScoringConfig(ground_truth=GT, fiducials=FIDUCIALS, artifacts=str(art),
                        algorithm='MySLAM')
    block = provenance.of_run(cfg, {'map': {'ground_truth_cloud': str(cloud)}})
    assert block['tool'] == 'subt_scoring' and block['version'] == __version__
    assert block['algorithm'] == 'MySLAM'
    assert [(f['role'], f['name'], f['sha256']) for f in block['files']] == [
        ('ground_truth', 'gt_sr_B.txt', sha256(GT)),
        ('fiducials', 'fiducials_sr.txt', sha256(FIDUCIALS)),
        ('artifacts', 'run.artifacts', sha256(art)), ('ground_truth_cloud', 'survey.pcd', sha256(cloud))]
    art.write_text('# changed, and longer\n')            # a rewritten file is hashed again
    again = provenance.of_run(cfg, {})
    assert again['files'][2]['sha256'] == sha256(art) and len(again['files']) == 3
    cfg.fiducials = str(tmp_path / 'gone.txt')
    assert provenance.of_run(cfg, {})['files'][1]['sha256'] is None
    assert 'gone.txt unreadable' in provenance.describe(provenance.of_run(cfg, {}))
    assert provenance.describe(block).startswith('subt_scoring %s; gt_sr_B.txt sha256 %s'
                                                 % (__version__, sha256(GT)[:12]))


@pytest.mark.skipif(not os.path.exists(BAG), reason='the team bag is made by make bags')
def test_an_offline_team_run_carries_it(tmp_path):
    out = tmp_path / 'team.json'
    chinook, husky = (os.path.join(ART, 'sr_team.%s.artifacts' % n) for n in ('chinook', 'husky'))
    p = subprocess.run([sys.executable, os.path.join(REPO, 'scripts', 'subt_score'), 'score',
                        '--bag', BAG, '--odom-only', '--ground-truth', GT, '--fiducials',
                        FIDUCIALS, '--robot', 'chinook:' + chinook, '--robot', 'husky:' + husky,
                        '--json', out], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    prov = json.loads(out.read_text())['provenance']
    assert prov['version'] == __version__ and prov['algorithm'] == 'Odometry'
    assert [(f['role'], f.get('robot'), f['sha256']) for f in prov['files']] == [
        ('ground_truth', None, sha256(GT)), ('fiducials', None, sha256(FIDUCIALS)),
        ('artifacts', 'chinook', sha256(chinook)), ('artifacts', 'husky', sha256(husky))]
