#!/usr/bin/env python3
"""rostest checker: what a user sees in rviz while the sample run plays.

Starts a virtual screen (Xvfb) and rviz on config/subt.rviz (the file
`score.launch rviz:=true` opens), waits for the scoring node to finish, takes a
screenshot with ImageMagick's `import`, keeps it (~screenshot), and checks that it
shows the marker colours: surveyed artifacts blue, scored reports green, missed
reports red. The expected counts come from the generator's truth (5 scored and 2
missed reports in odometry-only mode, see check_sample_run.py), not from the node.
"""

import os
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

import numpy as np
import rospy
import rostest

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from checking import not_done, wait_for_scoring_done  # noqa: E402


def free_display():
    for n in range(90, 140):
        if not os.path.exists('/tmp/.X11-unix/X%d' % n) and not os.path.exists('/tmp/.X%d-lock' % n):
            return n
    raise RuntimeError('no free X display number')


def classify(img):
    """Masks of saturated blue, green and red pixels (the marker colours, shaded)."""
    rgb = img[:, :, :3].astype(int)
    r, g, b = rgb[:, :, 0], rgb[:, :, 1], rgb[:, :, 2]
    blue = (b > 150) & (b > r + 80) & (b > g + 50)
    green = (g > 120) & (g > r + 70) & (g > b + 70)
    red = (r > 150) & (r > g + 90) & (r > b + 90)
    return blue, green, red


def read_png(path):
    """RGB array of a PNG via ImageMagick (no imaging library needed)."""
    out = subprocess.run(['convert', path, '-depth', '8', 'rgb:-'], check=True,
                         stdout=subprocess.PIPE).stdout
    size = subprocess.run(['identify', '-format', '%w %h', path], check=True,
                          stdout=subprocess.PIPE).stdout.split()
    w, h = int(size[0]), int(size[1])
    return np.frombuffer(out, dtype=np.uint8).reshape(h, w, 3)


class RvizCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_rviz', anonymous=True)
        cls.display = ':%d' % free_display()
        cls.procs = []
        env = dict(os.environ, DISPLAY=cls.display)
        cls.procs.append(subprocess.Popen(['Xvfb', cls.display, '-screen', '0', '1280x900x24',
                                           '-nolisten', 'tcp'], stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL))
        time.sleep(1.0)
        cls.rviz_home = tempfile.mkdtemp(prefix='rviz_home_')
        env['HOME'] = cls.rviz_home  # a fresh rviz config dir: no saved window state
        cls.procs.append(subprocess.Popen(['rviz', '-d', rospy.get_param('~rviz_config')],
                                          env=env, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL))
        cls.done = wait_for_scoring_done()
        time.sleep(4.0)  # let rviz draw the last markers (llvmpipe is slow)
        cls.screenshot = rospy.get_param('~screenshot')
        os.makedirs(os.path.dirname(cls.screenshot), exist_ok=True)
        cls.shot = subprocess.run(['import', '-display', cls.display, '-window', 'root',
                                   cls.screenshot], env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE)

    @classmethod
    def tearDownClass(cls):
        for p in reversed(cls.procs):
            p.terminate()
            try:
                p.wait(5)
            except subprocess.TimeoutExpired:
                p.kill()
        shutil.rmtree(cls.rviz_home, ignore_errors=True)

    def test_rviz_stays_up(self):
        self.assertIsNone(self.procs[1].poll(), 'rviz exited')

    def test_screenshot_shows_surveyed_scored_and_missed(self):
        self.assertTrue(self.done, not_done())
        self.assertEqual(self.shot.returncode, 0, self.shot.stderr)
        blue, green, red = classify(read_png(self.screenshot))
        counts = (int(blue.sum()), int(green.sum()), int(red.sum()))
        # 20 surveyed artifacts (blue), 5 scored (green) and 2 missed (red) reports,
        # each a sphere of 1 m or more, a line and a label: dozens of pixels each
        self.assertGreater(counts[0], 400, 'blue %d green %d red %d' % counts)
        self.assertGreater(counts[1], 100, 'blue %d green %d red %d' % counts)
        self.assertGreater(counts[2], 40, 'blue %d green %d red %d' % counts)
        self.assertGreater(counts[1], counts[2], 'more scored than missed reports')


if __name__ == '__main__':
    rostest.rosrun('subt_scoring', 'rviz_check', RvizCheck, sys.argv)
