import os
import sys

# Unit tests import the core from the source tree when no catkin workspace is
# sourced; the C++ module then comes from the workspace's devel space.
HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, '..', '..'))
sys.path.insert(0, os.path.join(REPO, 'test'))  # reference.py: the tests' own computations
import progress  # noqa: E402  (test/progress.py: no deadline, a stall)
try:
    import subt_scoring  # noqa: F401
except ImportError:
    sys.path.insert(0, os.path.join(REPO, 'src'))


def run_damage_script(script, source, work, seed):
    """Run a damaged-copies script (`script SOURCE WORK SEED COUNT`, printing how many
    copies were read and how many refused) in a child process, so that a crash fails
    the test instead of ending pytest: SUBT_FUZZ_EXAMPLES copies (300 in make test)."""
    import subprocess
    count = max(30, int(os.environ.get('SUBT_FUZZ_EXAMPLES', '300')))
    # the script may import the tests' own helpers (damage.damaged_copies)
    script = 'import sys; sys.path.insert(0, %r)\n' % os.path.join(REPO, 'test') + script
    proc = progress.run([sys.executable, '-c', script, source, work, str(seed), str(count)],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    read, refused = (int(v) for v in proc.stdout.split())
    assert read + refused == count and refused > count // 3


import pytest  # noqa: E402


@pytest.fixture(scope='session')
def ros_robot_run(tmp_path_factory):
    """The `ros_robot` run (a ROS robot's frames, sim.ros_run), generated once per
    session: (RosRobotRun, {'bag', 'artifacts', 'truth'}: paths, the truth document)."""
    import json
    from subt_scoring.sim import ros_run
    r = ros_run.RosRobotRun()
    paths = r.write(str(tmp_path_factory.mktemp('ros_robot')))
    with open(paths['truth']) as f:
        return r, paths, json.load(f)
