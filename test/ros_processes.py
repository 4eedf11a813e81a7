"""Real ROS processes for the tests that drive them from pytest: a master of their own,
on a free port, and nodes started and stopped by their PID.

For tests that must see what a pipeline prints (every node's stdout and stderr, which a
rostest checker cannot) or must kill a recorder mid-way. Nothing is mocked: roscore,
rosbag, roslaunch and the package's nodes run as a user runs them.
"""

import os
import signal
import socket
import subprocess
import sys
from contextlib import contextmanager

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import progress  # noqa: E402  (waiting without a deadline)


def free_port():
    with socket.socket() as s:
        s.bind(('localhost', 0))
        return s.getsockname()[1]


def ros_env(port):
    """The environment of a process on the master at `port` (a log directory of its own
    under ROS_HOME is left to ROS)."""
    return dict(os.environ, ROS_MASTER_URI='http://localhost:%d' % port)


def master_up(env, core=None, stall_s=progress.STALL_S):
    """Wait until the master of `env` answers, for as long as `core` (the roscore
    process, when given) is alive and uses CPU; True when it did."""
    import rosgraph
    uri = env['ROS_MASTER_URI']

    def answers():
        try:
            rosgraph.Master('/test_ros_processes', master_uri=uri).getPid()
            return True
        except Exception:  # not up yet: connection refused
            return core is not None and core.poll() is not None   # (or it died)
    try:
        progress.wait_until(answers, 'roscore at ' + uri, stall_s=stall_s,
                            progress=(lambda: progress.cpu_seconds(core.pid)) if core else None)
    except AssertionError:
        return False
    return core is None or core.poll() is None


def stop(process, sig=signal.SIGINT, timeout=20.0):
    """Stop one process we started, by its PID: `sig`, then SIGKILL if it lingers."""
    if process.poll() is None:
        process.send_signal(sig)
        try:
            process.wait(timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(10)
    return process.returncode


@contextmanager
def ros_master():
    """A roscore on a free port for the block; yields the environment to run nodes in."""
    port = free_port()
    env = ros_env(port)
    core = subprocess.Popen(['roscore', '-p', str(port)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        if not master_up(env, core):
            raise RuntimeError('roscore on port %d did not come up' % port)
        yield env
    finally:
        # roscore's rosmaster and rosout are its children: SIGINT lets it stop them
        stop(core)


def subscribers(env, topic):
    """Node names subscribed to `topic` on the master of `env`."""
    import rosgraph
    state = rosgraph.Master('/test_ros_processes', master_uri=env['ROS_MASTER_URI']).getSystemState()
    return set(dict(state[1]).get(topic, []))


def wait_until(predicate, what, progress_of=None):
    """Once `predicate()` holds, waiting while `progress_of()` changes (test/progress.py:
    no deadline, a stall)."""
    progress.wait_until(predicate, what, progress=progress_of)
