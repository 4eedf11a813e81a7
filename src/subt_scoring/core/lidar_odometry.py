"""LiDAR odometry as the SLAM under test: the part of the adapters that is not ROS.

Every adapter (`kiss_icp_node`, `genz_icp_node`, `kiss_slam_node`; their rospy wiring
is the one node in `scripts/lidar_odometry.py`) has the same shape:

1. each cloud (N x 3 points in the sensor frame, `xyz_from_cloud`) goes to an
   `Estimator`, which returns the sensor's pose P_k in the frame of the first cloud's
   sensor (P_0 = I): KISS-ICP (Vizzo et al., RA-L 2023), GenZ-ICP (Lee et al., RA-L
   2024) or KISS-SLAM (Guadagnino et al., 2025: KISS-ICP, loop closure, pose graph);
2. `OdometryTrack.add` makes it the base's pose in `map` (`map` = the wheel-odometry
   frame at the first cloud) with the static base -> sensor mount:
       T_map_base = T_odom_base(first) T_base_sensor P_k inv(T_base_sensor)
   and, since `<robot>/base` already has a parent in TF (the bag's odometry), the
   correction published at the cloud's stamp:
       T_map_odom = T_map_base inv(T_odom_base(stamp));
3. the Path of the base in `map`: every cloud's live pose; for an estimator that
   revises its past (`Estimator.revised_poses`: a pose graph after a loop closure),
   the revised poses, so the final Path is the posterior trajectory while the
   corrections on TF stay what was known at each stamp (the causal timeline).

The pip packages are imported by their estimator only, when it is made.

Threads: every estimator runs on one thread by default (`threads` 1). With more, the
systems' TBB parallel sums add in a different order each run, and the last-bit
differences grow over a run: GenZ-ICP on sr_lidar scored RMSE 0.11 m one run and
0.91 m the next with automatic threads; with one thread every run gives the same
poses, bit for bit.
"""

import os
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..errors import ConfigError


def xyz_from_cloud(msg):
    """N x 3 float64 points of a sensor_msgs/PointCloud2 with float32 x, y, z fields
    (finite ones only)."""
    off = {f.name: f.offset for f in msg.fields}
    n = msg.width * msg.height
    raw = np.frombuffer(msg.data, dtype=np.uint8).reshape(n, msg.point_step)
    out = np.empty((n, 3))
    for i, name in enumerate('xyz'):
        out[:, i] = raw[:, off[name]:off[name] + 4].copy().view('<f4')[:, 0]
    return out[np.all(np.isfinite(out), axis=1)]


# ---------------------------------------------------------------------- estimators

class Estimator:
    """One LiDAR odometry or SLAM system: `register` each cloud in order."""

    name = ''
    #: the pip requirement that installs it (pinned as in requirements*.txt)
    requirement = ''
    #: parameters (name -> default) the node reads as ~NAME
    PARAMETERS: Dict[str, object] = {}

    def register(self, points: np.ndarray) -> np.ndarray:
        """The sensor's pose (4x4) at this cloud, in the first cloud's sensor frame."""
        raise NotImplementedError

    def revised_poses(self) -> Optional[List[np.ndarray]]:
        """Every cloud's pose as the system now believes it (after loop closures), or
        None for an odometry, which never revises its past."""
        return None


def _checked(parameters, defaults, system):
    unknown = sorted(set(parameters) - set(defaults))
    if unknown:
        raise ConfigError('%s: unknown parameter%s %s (known: %s)' % (
            system, 's' if len(unknown) > 1 else '', ', '.join(unknown), ', '.join(sorted(defaults))))
    out = dict(defaults)
    for name, value in parameters.items():
        kind = type(defaults[name])
        try:
            out[name] = kind(value) if kind is not bool else _boolean(value)
        except (TypeError, ValueError):
            raise ConfigError('%s: parameter %s must be %s, got %r'
                              % (system, name, kind.__name__, value)) from None
    return out


def _boolean(value):
    if isinstance(value, str):
        if value.lower() in ('true', '1', 'yes'):
            return True
        if value.lower() in ('false', '0', 'no'):
            return False
        raise ValueError(value)
    return bool(value)


def _set_kiss_odometry(data, mapping, p):
    """KISS-ICP's data and mapping settings from the parameters (KISS-SLAM holds the
    same two blocks for its odometry)."""
    data.max_range, data.min_range, data.deskew = p['max_range'], p['min_range'], p['deskew']
    mapping.voxel_size = p['voxel_size']


def _run_on_cpus(n):
    """Restrict this process to `n` of the CPUs it may use (0: leave it as it is).

    For GenZ-ICP 0.3.2, whose Python wrapper drops its `max_num_threads`: its TBB sizes
    its thread pool from the process's CPU affinity when it first runs, so this is how
    its thread count is set. Which CPUs: `n` in a row from one chosen by the process id,
    so that two such nodes on one machine do not both take the first.
    """
    cpus = sorted(os.sched_getaffinity(0))
    if 0 < n < len(cpus):
        start = os.getpid() % len(cpus)
        os.sched_setaffinity(0, (cpus + cpus)[start:start + n])


class KissIcp(Estimator):
    """KISS-ICP (pip `kiss-icp`, `kiss_icp.kiss_icp.KissICP`)."""

    name = 'kiss_icp'
    requirement = 'kiss-icp==1.3.0'
    PARAMETERS = {'max_range': 60.0, 'min_range': 0.5, 'voxel_size': 0.5, 'deskew': False,
                  'max_points_per_voxel': 20, 'threads': 1}

    def __init__(self, **parameters):
        from kiss_icp.config import KISSConfig
        from kiss_icp.kiss_icp import KissICP
        p = _checked(parameters, self.PARAMETERS, self.name)
        config = KISSConfig()
        _set_kiss_odometry(config.data, config.mapping, p)
        config.mapping.max_points_per_voxel = p['max_points_per_voxel']
        config.registration.max_num_threads = p['threads']
        self.kiss = KissICP(config)

    def register(self, points):
        self.kiss.register_frame(points, np.zeros(len(points)))
        return np.asarray(self.kiss.last_pose)


class GenzIcp(Estimator):
    """GenZ-ICP (pip `genz-icp`, `genz_icp.genz_icp.GenZICP`): KISS-ICP's pipeline with
    point-to-plane and point-to-point residuals weighted by the scene's planarity, for
    degenerate scenes such as corridors and tunnels.

    `threads` > 0 restricts the whole process to that many CPUs (`_run_on_cpus`), before
    GenZ-ICP's TBB first runs. Only the first GenZ-ICP made in a process is
    reproducible: GenZ-ICP 0.3.2 keeps state across instances (a second one on the same
    clouds gives other poses), so a node makes exactly one.
    """

    name = 'genz_icp'
    requirement = 'genz-icp==0.3.2'
    # GenZ-ICP's defaults but for the range (the simulated Ouster's), and fewer points
    # and iterations a scan (its defaults, 2000 and 100, took 135 ms a scan of the
    # 16-beam run here, more than the 100 ms between scans)
    PARAMETERS = {'max_range': 60.0, 'min_range': 0.5, 'voxel_size': 0.5, 'deskew': False,
                  'planarity_threshold': 0.2, 'desired_num_voxelized_points': 500,
                  'max_points_per_voxel': 1, 'max_num_iterations': 10, 'threads': 1}

    def __init__(self, **parameters):
        from genz_icp.config.config import (AdaptiveThresholdConfig, DataConfig,
                                            MappingConfig, RegistrationConfig)
        from genz_icp.genz_icp import GenZICP
        p = _checked(parameters, self.PARAMETERS, self.name)
        _run_on_cpus(p['threads'])

        class Config:  # the shape GenZICP reads (its own parser adds only file handling)
            data = DataConfig(max_range=p['max_range'], min_range=p['min_range'],
                              deskew=p['deskew'])
            mapping = MappingConfig(voxel_size=p['voxel_size'],
                                    planarity_threshold=p['planarity_threshold'],
                                    desired_num_voxelized_points=p['desired_num_voxelized_points'],
                                    max_points_per_voxel=p['max_points_per_voxel'])
            registration = RegistrationConfig(max_num_iterations=p['max_num_iterations'])
            adaptive_threshold = AdaptiveThresholdConfig()
        self.genz = GenZICP(Config)

    def register(self, points):
        self.genz.register_frame(points, None)
        return np.asarray(self.genz.last_pose)


class KissSlam(Estimator):
    """KISS-SLAM (pip `kiss-slam`, `kiss_slam.slam.KissSLAM`): KISS-ICP in local maps
    split every `splitting_distance` metres, loop closures between local maps
    (map_closures, checked by ICP overlap) and a pose graph over them.

    Live pose: the current local map's key pose (as optimised so far) times the
    odometry within it. Revised poses: every cloud's pose under the latest key poses.
    """

    name = 'kiss_slam'
    requirement = 'kiss-slam==0.0.2'
    PARAMETERS = {'max_range': 60.0, 'min_range': 0.5, 'voxel_size': 0.5, 'deskew': False,
                  'splitting_distance': 30.0, 'local_map_voxel_size': 0.5,
                  'overlap_threshold': 0.4, 'inliers_threshold': 5, 'threads': 1}

    def __init__(self, **parameters):
        from kiss_slam.config import KissSLAMConfig
        from kiss_slam.slam import KissSLAM as System
        p = _checked(parameters, self.PARAMETERS, self.name)
        config = KissSLAMConfig()
        _set_kiss_odometry(config.odometry.preprocessing, config.odometry.mapping, p)
        config.local_mapper.splitting_distance = p['splitting_distance']
        config.local_mapper.voxel_size = p['local_map_voxel_size']
        config.loop_closer.overlap_threshold = p['overlap_threshold']
        config.loop_closer.detector.inliers_threshold = p['inliers_threshold']
        config.occupancy_mapper.max_range = p['max_range']
        config.odometry.registration.max_num_threads = p['threads']
        self.slam = System(config)

    @property
    def closures(self):
        return list(self.slam.get_closures())

    def register(self, points):
        self.slam.process_scan(points, np.zeros(len(points)))
        graph = self.slam.local_map_graph
        return np.asarray(graph.last_keypose) @ np.asarray(
            graph.last_local_map.local_trajectory[-1])

    def revised_poses(self):
        return [np.asarray(T) for T in self.slam.poses]


ESTIMATORS = {cls.name: cls for cls in (KissIcp, GenzIcp, KissSlam)}


def make_estimator(name, parameters=None) -> Estimator:
    if name not in ESTIMATORS:
        raise ConfigError('estimator %r is none of %s' % (name, ', '.join(sorted(ESTIMATORS))))
    cls = ESTIMATORS[name]
    try:
        return cls(**(parameters or {}))
    except ImportError as e:  # pip-only (no rosdep key installs it): say the pip line
        raise ConfigError('%s is not installed (%s): pip install %s (see the README)'
                          % (name, e, cls.requirement))


# ---------------------------------------------------------------------- the track

@dataclass
class OdometryTrack:
    """The base's poses in `map` from an estimator's sensor poses (module docstring).

    `T_base_sensor`: the static mount; `stamps_ns` and `poses` (T_map_base): one per
    cloud registered, live.
    """
    T_base_sensor: np.ndarray
    T_map_first: Optional[np.ndarray] = None
    stamps_ns: List[int] = field(default_factory=list)
    poses: List[np.ndarray] = field(default_factory=list)

    def base_pose(self, P):
        """T_map_base of a sensor pose P (in the first cloud's sensor frame)."""
        return self.T_map_first @ self.T_base_sensor @ P @ np.linalg.inv(self.T_base_sensor)

    def add(self, stamp_ns, P, T_odom_base) -> Tuple[np.ndarray, np.ndarray]:
        """Take the estimate P of the cloud at `stamp_ns` with the odometry at that
        stamp; returns (T_map_base, the correction T_map_odom)."""
        if self.T_map_first is None:
            self.T_map_first = np.asarray(T_odom_base, dtype=float)
        T_map_base = self.base_pose(np.asarray(P, dtype=float))
        self.stamps_ns.append(int(stamp_ns))
        self.poses.append(T_map_base)
        return T_map_base, T_map_base @ np.linalg.inv(T_odom_base)

    def path(self, revised: Optional[Sequence[np.ndarray]] = None):
        """[(stamp_ns, T_map_base)]: the live poses, or with `revised` (the estimator's
        revised sensor poses, one per cloud) the posterior ones."""
        if revised is None:
            return list(zip(self.stamps_ns, self.poses))
        if len(revised) != len(self.stamps_ns):
            raise ValueError('%d revised poses for %d clouds' % (len(revised), len(self.stamps_ns)))
        return [(s, self.base_pose(np.asarray(P, dtype=float)))
                for s, P in zip(self.stamps_ns, revised)]
