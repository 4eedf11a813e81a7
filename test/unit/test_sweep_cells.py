"""A sweep cell that fails: tried once more in a fresh roscore of its own, then reported
failed with its log, and shown so in Table I while the other cells keep their rows."""

import shutil

import pytest

from subt_scoring.offline.sweep import CellSpec, run_cell, table_of
from subt_scoring.offline.sweep_manifest import Manifest, Run, System

pytestmark = pytest.mark.skipif(not shutil.which('roscore'), reason='needs ROS (roscore)')


def test_a_failing_cell_is_tried_twice_and_reported_with_its_log():
    spec = CellSpec('r', 'Broken', 'cells/r/Broken',
                    '<launch><include file="{WORK}/no_such.launch"/></launch>\n', 3, 60.0)
    outcome = run_cell(spec)
    assert not outcome.ok and outcome.attempts == 2
    assert 'no results file results.json' in outcome.error
    assert b'no_such.launch' in outcome.files['launch.log']   # roslaunch said why
    assert 'roscore.log' in outcome.files and 'cell.launch' in outcome.files


def test_a_failed_cell_is_a_row_saying_so():
    run = Run('r', '/r.bag', 'sr', 'B', '/r.bag.artifacts', 'gt', 'f', 1.0, {}, 2)
    systems = [System('Good', 'odom_only', 5), System('Broken', 'launch', 7)]
    good = {'run': 'r', 'length_m': 12.0, 'reports': 2, 'score': 1, 'score_2d': 1, 'rmse': 1.0,
            'min_error': 0.5, 'max_error': 1.3, 'rmse_2d': 1.0, 'min_error_2d': 0.5,
            'max_error_2d': 1.3}
    rows = table_of(Manifest('m.yaml', [run], systems), {('r', 'Good'): good},
                    {('r', 'Broken'): 'cells/r/Broken/launch.log (timed out)'}, '/out')
    assert rows[0][:4] == ['r', '12', 'Good', '1/2'] and rows[1][2] == 'Good.2D'
    assert rows[2] == ['r', '-', 'Broken', 'failed: cells/r/Broken/launch.log (timed out)',
                       '-', '-', '-']
