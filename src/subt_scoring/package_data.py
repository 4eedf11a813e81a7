"""Where the installed package's data is, found with no ROS: the surveyed artifacts and
fiducials of `ground_truth/` (the pip install's package data, a checkout and the catkin
devel space that runs it, a catkin install's share)."""

import os

from .errors import SubtScoringError

#: the files every install has (the SR course, configuration B)
GROUND_TRUTH = ('gt_sr_B.txt', 'fiducials_sr.txt')

_HERE = os.path.dirname(os.path.abspath(__file__))
#: the pip install's package data, a checkout (and the catkin devel space, which runs the
#: checkout's sources), a catkin install's share
GROUND_TRUTH_DIRS = (os.path.join(_HERE, 'data', 'ground_truth'),
                     os.path.join(_HERE, '..', '..', 'ground_truth'),
                     os.path.join(_HERE, '..', '..', '..', '..', 'share', 'subt_scoring',
                                  'ground_truth'))


def ground_truth_dir():
    """The folder holding the surveyed artifacts and fiducials of the installed package."""
    for d in GROUND_TRUTH_DIRS:
        if all(os.path.isfile(os.path.join(d, f)) for f in GROUND_TRUTH):
            return os.path.normpath(d)
    raise SubtScoringError('%s: the package\'s ground truth (%s) is not installed'
                           % (GROUND_TRUTH_DIRS[0], ', '.join(GROUND_TRUTH)))
