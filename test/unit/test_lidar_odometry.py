"""The LiDAR odometry adapters' ROS-free core: the frame algebra every adapter shares,
the parameter checks, and the third-party estimators on a scene with a known motion."""

import progress  # (test/progress.py: no deadline, a stall)
import os
import subprocess
import sys

import numpy as np
import pytest

from subt_scoring.errors import ConfigError
from subt_scoring.core.geometry import transform_matrix
from subt_scoring.core.lidar_odometry import ESTIMATORS, OdometryTrack, make_estimator


def pose(x, y, z, yaw):
    return transform_matrix((x, y, z), (0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)))


def test_the_track_puts_the_base_in_map_and_the_correction_over_the_odometry():
    T_bs = pose(0.05, 0.0, 0.55, 0.0)
    start = pose(3.0, -1.0, 0.0, 0.3)            # odometry at the first cloud: map's origin
    moves = [pose(0.0, 0.0, 0.0, 0.0), pose(1.0, 0.2, 0.0, 0.05), pose(2.1, 0.3, 0.1, 0.12)]
    track = OdometryTrack(T_bs)
    drifted = pose(0.2, -0.1, 0.0, 0.02)         # what the wheel odometry says, drifted
    for k, M in enumerate(moves):
        true_base = start @ M
        P = np.linalg.inv(T_bs) @ M @ T_bs       # the sensor's motion since the first cloud
        T_odom_base = true_base @ drifted if k else true_base
        T_map_base, T_map_odom = track.add(k * 100000000, P, T_odom_base)
        assert np.allclose(T_map_base, true_base, atol=1e-12)
        assert np.allclose(T_map_odom @ T_odom_base, T_map_base, atol=1e-12)
    assert [s for s, _ in track.path()] == [0, 100000000, 200000000]
    revised = track.path([np.eye(4)] * 3)        # a pose graph that says it never moved
    assert all(np.allclose(T, start) for _, T in revised)
    with pytest.raises(ValueError):
        track.path([np.eye(4)])


def test_parameters_are_checked_and_converted():
    with pytest.raises(ConfigError, match="kiss_icp: unknown parameter speed"):
        make_estimator('kiss_icp', {'speed': 1})
    with pytest.raises(ConfigError, match='must be float'):
        make_estimator('kiss_icp', {'voxel_size': 'big'})
    with pytest.raises(ConfigError, match="estimator 'loam' is none of genz_icp, kiss_icp, kiss_slam"):
        make_estimator('loam')
    e = make_estimator('kiss_icp', {'deskew': 'false', 'voxel_size': '1'})
    assert e.kiss.config.mapping.voxel_size == 1.0 and e.kiss.config.data.deskew is False


def room(rng):
    """Points on the walls, floor and ceiling of a 24 x 14 x 4 m room with four pillars."""
    pts = []
    for axis, value, spans in ((0, -12, (1, 2)), (0, 12, (1, 2)), (1, -7, (0, 2)), (1, 7, (0, 2)),
                               (2, 0, (0, 1)), (2, 4, (0, 1))):
        p = rng.uniform([-12, -7, 0], [12, 7, 4], (4000, 3))
        p[:, axis] = value
        pts.append(p)
    for cx, cy in ((-5, -3), (4, -2), (-2, 4), (6, 3)):
        a = rng.uniform(0, 2 * np.pi, 800)
        pts.append(np.c_[cx + 0.4 * np.cos(a), cy + 0.4 * np.sin(a), rng.uniform(0, 4, 800)])
    return np.vstack(pts)


STEP = pose(0.15, 0.05, 0.0, 0.01)


def drive(estimator, clouds=12):
    """Register `clouds` noisy views of the room along a known motion; returns (every
    pose the estimator gave, the last view's true pose in the first view's frame)."""
    rng = np.random.RandomState(3)
    world = room(rng)
    T = first = pose(0.0, 0.0, 1.5, 0.0)
    poses = []
    for _ in range(clouds):
        local = (np.linalg.inv(T) @ np.c_[world, np.ones(len(world))].T).T[:, :3]
        local += rng.normal(0, 0.005, local.shape)
        poses.append(estimator.register(local))
        T = T @ STEP
    return poses, np.linalg.inv(first) @ T @ np.linalg.inv(STEP)


@pytest.fixture
def cpus():
    """GenZ-ICP's `threads` restricts the process's CPUs: give them back after the test."""
    before = os.sched_getaffinity(0)
    yield before
    os.sched_setaffinity(0, before)


@pytest.mark.parametrize('name', ['kiss_icp', 'genz_icp'])
def test_the_estimator_recovers_a_known_motion(name, cpus):
    poses, true = drive(make_estimator(name, {'max_range': 30.0}))
    P = poses[-1]
    # 1.7 m and 6.3 deg travelled: within 10 cm (GenZ-ICP, with its 10 iterations a
    # scan, was 5.3 cm off here) and half a degree
    assert np.linalg.norm(P[:3, 3] - true[:3, 3]) < 0.10, (P, true)
    yaw = lambda M: np.arctan2(M[1, 0], M[0, 0])
    assert abs(yaw(P) - yaw(true)) < np.radians(0.5)
    assert set(ESTIMATORS) == {'kiss_icp', 'genz_icp', 'kiss_slam'}


def test_genz_icp_threads_are_the_process_cpus(cpus):
    make_estimator('genz_icp', {'threads': 1})
    assert len(os.sched_getaffinity(0)) == 1 and os.sched_getaffinity(0) <= cpus


GENZ_IN_A_PROCESS = """
import hashlib, sys
import numpy as np
sys.path[:0] = %r
from test_lidar_odometry import drive
from subt_scoring.core.lidar_odometry import make_estimator
poses, _ = drive(make_estimator('genz_icp', {'max_range': 30.0}), clouds=4)
print(hashlib.sha1(np.array(poses).tobytes()).hexdigest())
"""


def test_runs_are_the_same_bit_for_bit():
    # with one thread (the default); with automatic threads the poses differ in their
    # last bits from the second cloud on
    kiss = [np.array(drive(make_estimator('kiss_icp', {'max_range': 30.0}), clouds=4)[0])
            for _ in range(2)]
    assert np.array_equal(kiss[0], kiss[1])
    # GenZ-ICP 0.3.2 is reproducible only for the first instance made in a process (it
    # keeps state across instances): one process each
    code = GENZ_IN_A_PROCESS % ([os.path.dirname(os.path.abspath(__file__))] + sys.path,)
    runs = [progress.run([sys.executable, '-c', code], capture_output=True, text=True, check=True).stdout for _ in range(2)]
    assert runs[0] == runs[1] and len(runs[0]) == 41, runs
