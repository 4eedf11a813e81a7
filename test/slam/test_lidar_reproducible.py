"""make test-slam: the KISS-ICP and GenZ-ICP cells on sr_lidar print the same numbers on a
quiet machine and beside two CPU hogs (issue 22).

Each cell is the sweep's (`subt_scoring.offline.sweep.run_cell`: score.launch in its own ROS
master, the demo's rates: KISS-ICP 3x, GenZ-ICP 2x). Playback waits for the SLAM and the
adapters never drop a scan (the results' slam_input says so), so load must not change
what a SLAM computes: Table I's numbers must be identical and every report's position
within 1e-6 m. The hogs are two `yes > /dev/null`, started and stopped here by PID.
"""

import json
import os
import subprocess
import textwrap

import pytest

from subt_scoring.core.results import table_rows
from subt_scoring.offline.sweep import RESULTS, plan, run_cell
from subt_scoring.offline.sweep_manifest import read_manifest

PACKAGE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BAG = os.path.join(PACKAGE, 'artifacts', 'sr_lidar.bag')
POSITION_TOLERANCE = 1e-6   # m
SYSTEMS = ('KISS-ICP', 'GenZ-ICP')


@pytest.fixture(scope='module')
def cells(tmp_path_factory):
    if not os.path.exists(BAG):
        pytest.skip('%s is not generated (make bags)' % BAG)
    manifest = tmp_path_factory.mktemp('manifest') / 'reproducible.yaml'
    manifest.write_text(textwrap.dedent('''\
        runs:
          - bag: %s
            name: sr_lidar_3x
            rate: 3
          - bag: %s
            name: sr_lidar_2x
            rate: 2
        systems:
          - name: KISS-ICP
            system: kiss_icp
            runs: [sr_lidar_3x]
          - name: GenZ-ICP
            system: genz_icp
            runs: [sr_lidar_2x]
        ''' % (BAG, BAG)))
    return {spec.system: spec for spec in plan(read_manifest(str(manifest)))}


def _results(spec):
    outcome = run_cell(spec)
    assert outcome.ok, '%s: %s' % (spec.system, outcome.error)
    return json.loads(outcome.files[RESULTS])


@pytest.fixture(scope='module')
def quiet(cells):
    return {name: _results(cells[name]) for name in SYSTEMS}


@pytest.fixture(scope='module')
def loaded(cells, quiet):    # after the quiet runs: the hogs must not overlap them
    hogs = [subprocess.Popen(['yes'], stdout=subprocess.DEVNULL) for _ in range(2)]
    try:
        return {name: _results(cells[name]) for name in SYSTEMS}
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()


@pytest.mark.parametrize('system', SYSTEMS)
def test_every_scan_processed(quiet, loaded, system):
    for results in (quiet[system], loaded[system]):
        block = results['slam_input']
        assert block['dropped'] == 0 and block['scans'] == block['processed'] > 1000, block


@pytest.mark.parametrize('system', SYSTEMS)
def test_same_table_row_beside_two_hogs(quiet, loaded, system):
    assert table_rows(loaded[system], system) == table_rows(quiet[system], system)
    for key in ('score', 'reports', 'score_2d'):
        assert loaded[system][key] == quiet[system][key], key
    # the unrounded metrics: measured to differ by ~1e-16 m between runs (the scoring's
    # own float sums), never in what Table I prints
    for key in ('rmse', 'min_error', 'max_error', 'rmse_2d', 'min_error_2d', 'max_error_2d'):
        assert abs(loaded[system][key] - quiet[system][key]) <= POSITION_TOLERANCE, key


@pytest.mark.parametrize('system', SYSTEMS)
def test_same_report_positions_beside_two_hogs(quiet, loaded, system):
    a, b = quiet[system]['reports_detail'], loaded[system]['reports_detail']
    assert [d['label'] for d in a] == [d['label'] for d in b]
    for da, db in zip(a, b):
        assert (da['position'] is None) == (db['position'] is None), da['label']
        if da['position'] is not None:
            assert max(abs(x - y) for x, y in zip(da['position'], db['position'])) \
                <= POSITION_TOLERANCE, (da['label'], da['position'], db['position'])
