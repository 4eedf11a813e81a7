"""A run's map scored offline: `subt_score map`, and `subt_score score --map-...`.

One alignment for both halves of the paper's evaluation: the map is moved into darpa by
the run's final fiducial alignment, the same aligner and the same fiducial sightings as
`subt_score score` (`offline.aligner_steps` over the coded-artifacts file's fiducial
lines, TF from the same bags and options), then compared with the surveyed cloud
(`metrics.GroundTruthIndex`). A cloud already in darpa (its header's frame, or
`cloud_frame` darpa: SubT Challenge data) needs none of that; the results' map block
says so (`alignment_given`).
"""

import logging
import math
import os
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from ..errors import ConfigError, SubtScoringError
from . import sources
from .cloud_io import read_point_cloud
from .metrics import (CURVE_TOLERANCES, DEFAULT_TOLERANCE, DEFAULT_VOXEL, GroundTruthIndex,
                      MapComparison)
from ..core.top_view import top_view

log = logging.getLogger(__name__)


@dataclass
class MapOptions:
    """Where the map comes from (exactly one of a cloud topic, a cloud file, scans) and
    how it is compared. `cloud_frame`: the frame of `cloud_file` (default the map frame)
    or of a `cloud_topic`'s clouds (default their headers'); `darpa` for a map already
    aligned."""
    ground_truth_cloud: str = ''
    cloud_bags: Sequence[str] = ()
    cloud_topic: Optional[str] = None
    last: bool = False
    cloud_file: Optional[str] = None
    cloud_frame: Optional[str] = None
    scans_bags: Sequence[str] = ()
    scan_topic: Optional[str] = None
    tolerance: float = DEFAULT_TOLERANCE
    voxel: float = DEFAULT_VOXEL
    crop: Optional[Sequence[float]] = None

    def kinds(self):
        return [k for k, on in (('--cloud-bag/--cloud-topic', self.cloud_bags or self.cloud_topic),
                                ('--cloud-file', self.cloud_file),
                                ('--scans-bag/--scan-topic', self.scans_bags or self.scan_topic))
                if on]

    def problems(self):
        out = []
        kinds = self.kinds()
        if not kinds:
            out.append('no map: give --cloud-bag BAG --cloud-topic TOPIC, --cloud-file FILE or '
                       '--scans-bag BAG --scan-topic TOPIC')
        elif len(kinds) > 1:
            out.append('one map at a time: %s given together' % ' and '.join(kinds))
        if bool(self.cloud_bags) != bool(self.cloud_topic):
            out.append('--cloud-bag and --cloud-topic go together')
        if bool(self.scans_bags) != bool(self.scan_topic):
            out.append('--scans-bag and --scan-topic go together')
        if self.last and not self.cloud_topic:
            out.append('--last is for a map topic (--cloud-topic)')
        if self.cloud_frame and not (self.cloud_file or self.cloud_topic):
            out.append('--cloud-frame is the frame of a --cloud-file or of a --cloud-topic\'s '
                       'clouds (scans are placed by TF, each in its own frame)')
        if not self.ground_truth_cloud:
            out.append('--ground-truth-cloud: the surveyed cloud (PCD or PLY, darpa frame) is '
                       'required')
        elif not os.path.isfile(self.ground_truth_cloud):
            out.append('--ground-truth-cloud: no such file %s' % self.ground_truth_cloud)
        if self.cloud_file and not os.path.isfile(self.cloud_file):
            out.append('--cloud-file: no such file %s' % self.cloud_file)
        if not (math.isfinite(self.tolerance) and self.tolerance > 0):
            out.append('--tolerance: a distance in metres > 0, got %r' % self.tolerance)
        if not (math.isfinite(self.voxel) and self.voxel >= 0):
            out.append('--voxel: a leaf size in metres >= 0 (0: no filter), got %r' % self.voxel)
        if self.crop is not None:
            c = list(self.crop)
            if len(c) != 6 or not all(math.isfinite(v) for v in c):
                out.append('--crop: six finite numbers xmin ymin zmin xmax ymax zmax, got %r' % (c,))
            elif any(c[i] > c[i + 3] for i in range(3)):
                out.append('--crop: each min at most its max, got %s' % ' '.join('%g' % v for v in c))
        return out


@dataclass
class MapRun:
    """A scored map: the comparison (metrics and arrays), the built map and how it was
    placed."""
    comparison: MapComparison
    built: sources.BuiltMap
    ground_truth_cloud: str
    alignment_fiducials: Sequence[str] = ()
    ground_truth_points: Optional[np.ndarray] = None  # after the filter and crop

    def json(self):
        """The results' "map" block."""
        return map_block(self.comparison.metrics, self.ground_truth_cloud, self.built.messages,
                         self.built.used, self.built.skipped_lines(),
                         self.built.alignment_given, raw_points=self.built.raw_points,
                         nonfinite_points=self.built.dropped,
                         aligned_on=list(self.alignment_fiducials),
                         top_view=comparison_top_view(self.comparison, self.ground_truth_points))

    def summary(self):
        """Two lines for a terminal: the numbers at the tolerance and the curve."""
        m = self.comparison.metrics
        head = ('%s: coverage %s, deviation %s at %g m (%d map points, %d ground-truth points, '
                '%g m voxels); map to truth: mean %s, median %s, p95 %s' % (
                    m.source, _percent(m.coverage), _percent(m.deviation), m.tolerance_m,
                    m.points, m.ground_truth_points, m.voxel_m, _metres(m.mean_m),
                    _metres(m.median_m), _metres(m.p95_m)))
        curve = 'curve: ' + ', '.join('%g m %s/%s' % (c['tolerance_m'], _percent(c['coverage']),
                                                      _percent(c['deviation'])) for c in m.curve)
        return '\n'.join([head, curve] + self.built.skipped_lines())


def map_block(metrics, ground_truth_cloud, messages, used, skipped_lines, alignment_given,
              **more):
    """The results' "map" block (offline and live alike): the metrics' keys, then the
    ground-truth cloud, the clouds read, used and left out (one line per cause), whether
    every cloud used was in darpa already (nothing fitted), and `more`."""
    block = metrics.to_json()
    block.update({'ground_truth_cloud': ground_truth_cloud, 'messages': messages,
                  'messages_used': used, 'messages_skipped': list(skipped_lines),
                  'alignment_given': bool(alignment_given)})
    block.update(more)
    return block


def comparison_top_view(comparison: MapComparison, ground_truth_points):
    """The results' `map.top_view` of a comparison (`core.top_view`)."""
    if ground_truth_points is None:
        return None
    return top_view(ground_truth_points, comparison.map_points, comparison.map_distances,
                    comparison.metrics.tolerance_m)


def _percent(v):
    return '-' if v is None else '%.1f %%' % v


def _metres(v):
    return '-' if v is None else '%.3f m' % v


MISSING_INPUTS = ('moving the map into darpa needs the run\'s TF (--bag, --slam-bag, '
                  '--odom-only), --fiducials and --artifacts (their sightings align it)')


def missing_inputs(opts: MapOptions):
    """The error for a map outside darpa given without the inputs to align it."""
    return MISSING_INPUTS + ('; or --cloud-frame darpa for a map already aligned'
                             if opts.cloud_file or opts.cloud_topic else '')


def check_options(opts: MapOptions):
    problems = opts.problems()
    if problems:
        raise ConfigError('invalid map options: ' + '; '.join(problems))


def placement_from_alignment(T_darpa_map, map_frame, source=None, unaligned='') -> sources.Placement:
    """The Placement for a run's final alignment and its TF source (BagTf, or None)."""
    lookup = None
    if source is not None and hasattr(source, 'core'):
        lookup = source.lookup(map_frame)
    return sources.Placement(None if T_darpa_map is None else np.asarray(T_darpa_map, float),
                             map_frame, lookup, unaligned or 'no fiducial alignment')


def run_placement(cfg, tf, aligner=None, source=None):
    """(Placement, fiducials aligned on) for a run: its TF (`offline.load_tf`, unless
    `source` is given) and its final alignment from the coded fiducial sightings
    (`offline.aligner_steps`, as `subt_score score`)."""
    from ..offline import offline
    from ..formats import read_coded_artifacts, read_fiducials
    if tf.trajectory:
        raise ConfigError('a map is placed by bag TF: give --bag/--slam-bag/--odom-only, not a '
                          '--trajectory')
    problems = tf.problems() + (aligner.problems() if aligner else [])
    if not cfg.fiducials:
        problems.append('--fiducials: the surveyed fiducials are required to align the map')
    if not cfg.artifacts:
        problems.append('--artifacts: the coded-artifacts file (its fiducial sightings) is '
                        'required to align the map')
    if problems:
        raise ConfigError('invalid TF options: ' + '; '.join(problems))
    surveyed = {p.label: p.position for p in read_fiducials(cfg.fiducials)}
    reports = read_coded_artifacts(cfg.artifacts)
    if source is None:
        source = offline.load_tf(cfg, tf)
    if source.first_ns is None:
        raise SubtScoringError('%s: no TF message read' % ', '.join(tf.bags or tf.slam_bags))
    steps = offline.bag_aligner_steps(reports, surveyed, source, cfg.map_frame, cfg.fiducials,
                                      aligner, cfg.use_optical_frame_report, cfg.tf_timeout)
    valid = [s for s in steps if s.alignment is not None]
    if not valid:
        why = steps[-1].reason if steps else '%s has no fiducial line' % cfg.artifacts
        return placement_from_alignment(None, cfg.map_frame, source, why), ()
    final = valid[-1].alignment
    return placement_from_alignment(final.T_darpa_map, cfg.map_frame, source), final.fiducials


def darpa_path(source, placement: sources.Placement, frame, period_s=0.5):
    """(N, 3) darpa positions of `frame` every `period_s` of the run (TF and the final
    alignment, `offline.darpa_path`), for the pictures; None without TF or alignment."""
    from ..offline.offline import darpa_path as path_rows
    if source is None or placement is None:
        return None
    # (a Placement carries the alignment's T_darpa_map, all offline.darpa_path reads of it)
    rows = path_rows(source, placement.map_frame, frame, placement, period_s)
    return np.array(rows)[:, 1:] if rows else None


def build_map(opts: MapOptions, placement: sources.Placement) -> sources.BuiltMap:
    if opts.cloud_file:
        return sources.from_file(opts.cloud_file, placement, opts.voxel, opts.cloud_frame)
    if opts.cloud_topic:
        return sources.from_topic(opts.cloud_bags, opts.cloud_topic, placement, opts.voxel,
                                  opts.last, opts.cloud_frame)
    return sources.from_scans(opts.scans_bags, opts.scan_topic, placement, opts.voxel)


def ground_truth_index(opts: MapOptions) -> GroundTruthIndex:
    gt = read_point_cloud(opts.ground_truth_cloud)
    if gt.dropped:
        log.warning('%s: %d points with a NaN or infinite coordinate left out',
                    opts.ground_truth_cloud, gt.dropped)
    if not len(gt):
        raise SubtScoringError('%s: the ground-truth cloud has no point' % opts.ground_truth_cloud)
    return GroundTruthIndex(gt.points, opts.voxel, opts.crop)


def score(opts: MapOptions, placement: Optional[sources.Placement] = None,
          aligned_on: Sequence[str] = (), index: Optional[GroundTruthIndex] = None) -> MapRun:
    """Build the map, move it into darpa and compare it with the surveyed cloud. Without
    a `placement` only clouds in darpa can be scored: one in another frame stops with
    `MISSING_INPUTS`."""
    check_options(opts)
    placement = placement or sources.Placement(unaligned='no TF or fiducials were given',
                                               missing=missing_inputs(opts))
    built = build_map(opts, placement)
    if built.used == 0:
        raise SubtScoringError('%s: no cloud could be placed in darpa: %s' % (
            built.source, '; '.join(built.skipped_lines())))
    for line in built.skipped_lines():
        log.warning('%s: %s', built.source, line)
    index = index or ground_truth_index(opts)
    comparison = index.compare(built.cloud.points, opts.tolerance, CURVE_TOLERANCES,
                               source=built.source)
    return MapRun(comparison, built, opts.ground_truth_cloud, aligned_on, index.points)
