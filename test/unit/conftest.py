import os
import sys

# Unit tests import the core from the source tree when no catkin workspace is
# sourced; the C++ module then comes from the workspace's devel space.
HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, '..', '..'))
sys.path.insert(0, os.path.join(REPO, 'test'))  # reference.py: the tests' own computations
try:
    import subt_scoring  # noqa: F401
except ImportError:
    sys.path.insert(0, os.path.join(REPO, 'src'))
