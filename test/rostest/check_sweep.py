#!/usr/bin/env python3
"""rostest checker: `subt_score sweep` on a small manifest, on both back ends.

The sweep runs twice as a user runs it (subprocesses): with a local pool (--jobs 2) and
on a local Ray instance (--ray local, 2 CPUs), each cell a score.launch in its own ROS
master. Asserted: both sweeps succeed and write equal tables; the Odometry cell agrees
with score.launch run alone in this rostest's master (same reports, statuses, positions
within 1e-6 m, Table I); the other cell (a user's launch file, fitted yaw-only) agrees
with its own recording rescored offline with --yaw-only; every cell has its results,
time series, recording, plot and logs; --resume runs nothing again.
"""

import os
import sys
import time
import unittest

import rospy
import rostest

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from agreement import assert_results_agree, load, subt_score  # noqa: E402
from checking import ScoringDone  # noqa: E402

PKG = 'subt_scoring'
CELL_FILES = ('results.json', 'results.rmse.txt', 'recording.bag', 'plot.png', 'cell.launch',
              'launch.log')


class SweepCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_sweep', anonymous=True)
        done = ScoringDone()
        p = lambda name: rospy.get_param('~' + name)
        cls.out = p('out')
        cls.manifest = p('manifest')
        cls.runs = {}
        for name, backend in (('local', ['--jobs', '2']), ('ray', ['--ray', 'local', '--jobs', '2'])):
            out = os.path.join(cls.out, name)
            cls.runs[name] = subt_score(['sweep', cls.manifest, '--out', out] + backend,
                                        watch=out) + (out,)
        cls.resumed = subt_score(['sweep', cls.manifest, '--out', cls.runs['local'][2],
                                  '--resume', '--jobs', '2'], watch=cls.runs['local'][2])
        cls.done = done.wait()
        cls.alone = p('alone')
        cell = os.path.join(cls.runs['local'][2], 'cells', 'sample_sr', 'Identity-yaw')
        cls.yaw_rescored = os.path.join(cls.out, 'identity_yaw_rescored.json')
        cls.yaw = subt_score(['score', '--slam-bag', os.path.join(cell, 'recording.bag'),
                              '--yaw-only', '--ground-truth', p('ground_truth'),
                              '--fiducials', p('fiducials'), '--artifacts', p('artifacts'),
                              '--json', cls.yaw_rescored])

    def sweep_dir(self, name):
        (run, seconds, out) = self.runs[name]
        self.assertEqual(run.returncode, 0, run.stderr[-3000:])
        rospy.loginfo('sweep (%s): %.0f s', name, seconds)
        return out

    def cell(self, backend, system):
        return os.path.join(self.sweep_dir(backend), 'cells', 'sample_sr', system)

    def test_both_back_ends_write_equal_tables(self):
        local, ray = self.sweep_dir('local'), self.sweep_dir('ray')
        for name in ('table.md', 'table.csv', 'table.tex'):
            with open(os.path.join(local, name)) as a, open(os.path.join(ray, name)) as b:
                self.assertEqual(a.read(), b.read(), name)
        with open(os.path.join(local, 'table.md')) as f:
            rows = [line for line in f if line.startswith('| sample_sr')]
        self.assertEqual([r.split('|')[3].strip() for r in rows],
                         ['Odometry', 'Odometry.2D', 'Identity-yaw', 'Identity-yaw.2D'])
        self.assertTrue(os.path.isfile(os.path.join(local, 'overview.png')))

    def test_cells_equal_score_launch_run_alone(self):
        self.assertTrue(self.done, 'the score.launch run alone never said it was done')
        alone = load(self.alone)
        for backend in ('local', 'ray'):
            cell = load(os.path.join(self.cell(backend, 'Odometry'), 'results.json'))
            assert_results_agree(self, alone, cell, 1e-6, 1e-9, ('alone', backend))
            self.assertAlmostEqual(alone['length_m'], cell['length_m'],
                                   delta=0.01 * alone['length_m'])

    def test_the_user_launch_cell_equals_its_recording_rescored(self):
        run, _ = self.yaw
        self.assertEqual(run.returncode, 0, run.stderr)
        cell = load(os.path.join(self.cell('local', 'Identity-yaw'), 'results.json'))
        self.assertEqual(cell['alignment']['model'], 'yaw')
        assert_results_agree(self, cell, load(self.yaw_rescored), 1e-6, 1e-9,
                             ('sweep cell', 'rescored'))
        ray = load(os.path.join(self.cell('ray', 'Identity-yaw'), 'results.json'))
        assert_results_agree(self, cell, ray, 1e-6, 1e-9, ('local', 'ray'))

    def test_every_cell_has_its_files(self):
        for backend in ('local', 'ray'):
            for system in ('Odometry', 'Identity-yaw'):
                cell = self.cell(backend, system)
                for name in CELL_FILES:
                    self.assertTrue(os.path.isfile(os.path.join(cell, name)),
                                    '%s: no %s' % (cell, name))
                self.assertTrue(os.path.isdir(os.path.join(cell, 'ros', 'log')), cell)

    def test_resume_runs_nothing_again(self):
        run, seconds = self.resumed
        self.assertEqual(run.returncode, 0, run.stderr)
        self.assertLess(seconds, 20.0)
        self.assertNotIn('sweep: sample_sr x', run.stderr)  # no cell ran
        with open(os.path.join(self.sweep_dir('local'), 'table.md')) as f:
            self.assertIn('Identity-yaw.2D', f.read())


if __name__ == '__main__':
    rostest.rosrun(PKG, 'sweep_check', SweepCheck, sys.argv)
