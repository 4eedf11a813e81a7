"""A SLAM's map, from wherever a user has it, in the `darpa` frame.

Three sources, one path into darpa:

- a PointCloud2 topic in a bag (ROS 1 or ROS 2, `bags.open_bag`): *accumulated*, every
  message adds its points (partial maps, submaps: map_analysis's accumulate mode), or
  *last*, each message is the whole map and the last one counts;
- a file the SLAM saved (`cloud_io`: PCD, PLY), in the map frame unless told otherwise;
- the bag's LiDAR scans, each placed by the system's TF at its own stamp: the map of a
  SLAM that publishes only TF (KISS-ICP, GenZ-ICP), of `--odom-only`, of the bag's own map.

A cloud is moved into darpa by `Placement`: a cloud in `darpa` as it is (SubT Challenge
data: the alignment was given, nothing is fitted); one in the map frame by the run's
final fiducial alignment T_darpa_map; one in any other frame by TF at its stamp (map <-
frame) and then that alignment. A message that cannot be placed (no TF at its stamp, no
alignment) is left out and counted per cause, never silently; a cloud outside darpa
when the inputs to align it were not given at all (`Placement.missing`) stops with that
error, naming its frame.
The points are voxel-filtered in darpa as they come (`metrics.VoxelGrid`), so a map
rebuilt from millions of scan points never holds them all, and the filter is the one
the comparison applies (a point is filtered once, in the frame it is scored in).
"""

import os
from dataclasses import dataclass, field
from typing import Callable, Dict, Iterable, Optional, Tuple

import numpy as np

from ..errors import SubtScoringError
from ..core.cloud import Cloud
from .metrics import VoxelGrid

DARPA = 'darpa'

#: lookup(frame, stamp_ns) -> (T_map_frame 4x4 or None, error text), as tf_source's
Lookup = Callable[[str, int], Tuple[Optional[np.ndarray], str]]


@dataclass
class Placement:
    """How clouds are moved into darpa: `T_darpa_map`, the run's final fiducial alignment
    (None with `unaligned`, the aligner's reason), and `lookup` for clouds in frames
    other than the map frame (None: no TF was given). Without an alignment only clouds
    already in darpa can be placed."""
    T_darpa_map: Optional[np.ndarray] = None
    map_frame: str = 'map'
    lookup: Optional[Lookup] = None
    unaligned: str = 'no fiducial alignment was computed'
    missing: str = ''   # the inputs to align a cloud were not given: this error, if one is not in darpa

    def to_darpa(self, frame, stamp_ns, where='') -> Tuple[Optional[np.ndarray], str]:
        """(T_darpa_frame at `stamp_ns` or None, why not)."""
        frame = frame.lstrip('/')
        if frame == DARPA:
            return np.eye(4), ''
        if self.missing:
            raise SubtScoringError('%s: %s is in %s, not in darpa' % (
                self.missing, where or 'a cloud', frame or 'no frame (an empty frame_id)'))
        if not frame:
            return None, 'the cloud names no frame (an empty frame_id)'
        if self.T_darpa_map is None:
            return None, 'no darpa alignment: %s' % self.unaligned
        if frame == self.map_frame:
            return self.T_darpa_map, ''
        if self.lookup is None:
            return None, ('it is in %s, not in darpa or %s, and no TF was given (--bag, '
                          '--slam-bag or --odom-only)' % (frame, self.map_frame))
        T, error = self.lookup(frame, stamp_ns)
        if T is None:
            return None, 'no transform from %s to %s at its stamp: %s' % (
                frame, self.map_frame, first_line(error) or 'no data')
        return self.T_darpa_map @ T, ''


def first_line(text):
    return str(text or '').strip().split('\n')[0]


@dataclass
class BuiltMap:
    """A map in darpa, voxel-filtered, and how it was made.

    `messages`: clouds read; `used`: clouds placed; `skipped`: clouds left out, per cause
    (the cause text without stamps); `first_skipped`: the stamp (ns) of the first such
    cloud per cause; `raw_points`: points of the used clouds before the filter;
    `dropped`: their points with a NaN or infinite coordinate; `given`: the used clouds
    that were in darpa already (placed as they are)."""
    cloud: Cloud
    source: str
    messages: int = 0
    used: int = 0
    given: int = 0
    skipped: Dict[str, int] = field(default_factory=dict)
    first_skipped: Dict[str, Optional[int]] = field(default_factory=dict)
    raw_points: int = 0
    dropped: int = 0
    voxel_m: float = 0.0

    @property
    def alignment_given(self):
        """True when every cloud used was in darpa already: nothing was fitted."""
        return self.used > 0 and self.given == self.used

    def skipped_lines(self):
        """One line per cause: "N clouds (first at t=...): cause"."""
        out = []
        for cause, n in sorted(self.skipped.items(), key=lambda kv: -kv[1]):
            first = self.first_skipped.get(cause)
            at = '' if first is None else ' (first at t=%d.%09d)' % (first // 1000000000,
                                                                      first % 1000000000)
            out.append('%d of %d clouds left out%s: %s' % (n, self.messages, at, cause))
        return out


def _skip(built: BuiltMap, reason, stamp_ns):
    built.skipped[reason] = built.skipped.get(reason, 0) + 1
    built.first_skipped.setdefault(reason, stamp_ns)


def apply(T, points):
    """points (N x 3) moved by the 4x4 T."""
    return points @ T[:3, :3].T + T[:3, 3]


def accumulate(messages: Iterable, placement: Placement, voxel, source, last=False) -> BuiltMap:
    """The map made of `messages` (`bags.CloudMessage`s or `Cloud`s, in record order)
    moved into darpa and gathered through the voxel grid: all of them (accumulated) or,
    with `last`, only the last one.
    Raises SubtScoringError when no cloud at all is read."""
    grid = VoxelGrid(voxel)
    built = BuiltMap(Cloud(np.zeros((0, 3)), DARPA), source, voxel_m=voxel or 0.0)
    chosen = None
    for message in messages:
        built.messages += 1
        if last:
            chosen = message
            continue
        _add(built, grid, message, placement)
    if last and chosen is not None:
        _add(built, grid, chosen, placement)
        built.skipped = {'%s (the last cloud, which alone counts)' % k: v
                         for k, v in built.skipped.items()}
        built.first_skipped = {'%s (the last cloud, which alone counts)' % k: v
                               for k, v in built.first_skipped.items()}
    if built.messages == 0:
        raise SubtScoringError('%s: no point cloud in it' % source)
    built.cloud = Cloud(grid.points(), DARPA, None, built.dropped, source)
    return built


def _add(built: BuiltMap, grid, message, placement: Placement):
    frame = message.frame_id if hasattr(message, 'frame_id') else message.frame
    where = message.where() if hasattr(message, 'where') else message.source
    T, why = placement.to_darpa(frame, message.stamp_ns, where)
    if T is None:
        _skip(built, why, message.stamp_ns)
        return
    cloud = message.cloud() if hasattr(message, 'cloud') else message
    built.used += 1
    built.given += frame.lstrip('/') == DARPA
    built.raw_points += len(cloud)
    built.dropped += cloud.dropped
    if len(cloud):
        grid.add(apply(T, cloud.points))


def from_topic(bag_paths, topic, placement: Placement, voxel, last=False,
               frame=None) -> BuiltMap:
    """A map topic (sensor_msgs/PointCloud2) of one or more bags, accumulated or last;
    `frame`: the clouds' frame whatever their headers say (e.g. darpa)."""
    from dataclasses import replace
    from ..bags import open_bag
    bags = [open_bag(p, need_tf=None) for p in bag_paths]
    for bag in bags:
        if topic not in bag.topics:
            raise SubtScoringError('%s: no topic %s (topics: %s)' % (
                bag.path, topic, ', '.join(bag.topics) or 'none'))

    def messages():
        for bag in bags:
            for message in bag.point_clouds(topic):
                yield replace(message, frame_id=frame) if frame else message
    names = ', '.join(os.path.basename(p.rstrip('/')) for p in bag_paths)
    kind = 'last message' if last else 'accumulated'
    return accumulate(messages(), placement, voxel, '%s:%s (%s)' % (names, topic, kind), last)


def from_scans(bag_paths, topic, placement: Placement, voxel) -> BuiltMap:
    """The bag's scans (sensor_msgs/PointCloud2 in the sensor frame), each placed by TF
    at its own stamp: the map a TF-only SLAM implies."""
    built = from_topic(bag_paths, topic, placement, voxel, last=False)
    names = ', '.join(os.path.basename(p.rstrip('/')) for p in bag_paths)
    built.source = '%s:%s (scans placed by TF)' % (names, topic)
    built.cloud.source = built.source
    return built


def from_file(path, placement: Placement, voxel, frame=None) -> BuiltMap:
    """A cloud file the SLAM saved (PCD, PLY), in `frame` (default: the map frame)."""
    from .cloud_io import read_point_cloud
    cloud = read_point_cloud(path)
    cloud.frame = frame or placement.map_frame
    cloud.stamp_ns = 0  # a file has no stamp: TF's latest (tf2's time 0)
    return accumulate([cloud], placement, voxel, '%s (in %s)' % (path, cloud.frame))
