"""Map metrics: a SLAM map against the surveyed point cloud, as DARPA's `map_analysis`
scored the SubT Final (ROS-free; numpy, scipy's k-d tree, and the voxel filter's grouping
in the package's C++ module `_cloud_io`).

- coverage: % of ground-truth points within `tolerance` (default 1 m) of a map point
  (distance <= tolerance);
- deviation: % of map points farther than `tolerance` from every ground-truth point
  (distance > tolerance): a point scores exactly one of the two ways;
- the same two at each of `CURVE_TOLERANCES` (the curve), and the map-to-truth distance
  statistics (mean, median, 95th percentile, metres).

Both clouds go through the same steps first: the optional crop box (inclusive), then a
voxel filter (default 5 cm, map_analysis's `min_leaf_size`; one point per occupied voxel,
the centroid of its points, as PCL's VoxelGrid). Cropping first costs less and gives the
same kind of cloud: a centroid of points inside a box is inside it.

Every number is the same bit for bit on every x86-64 CPU, whatever SIMD numpy picks:
voxel sums are sequential in input order (C++ without FMA contraction, as np.bincount
with weights adds), the mean is `math.fsum` (exact, order
free), the median and the 95th percentile are order statistics (np.percentile's 'linear'
method, numpy's default, Hyndman & Fan type 7), counts are integers, and each k-d tree
query is independent of the others (so `workers` does not change a result).

Speed (bench/bench_map.py: 10 M ground-truth points against a 5 M-point map): the k-d
trees are built and queried with the points ordered in memory by 1 m cells (a filtered
cloud comes out of voxel_filter in that order), and the ground truth's distances to the
map are searched only up to the largest tolerance, which is all coverage needs; the
voxel filter groups the points by a radix sort of their voxel keys in C++.
"""

import math
from dataclasses import dataclass, field
from typing import List, Optional, Tuple

import numpy as np

from ..errors import ConfigError

#: the tolerances (m) of the coverage/deviation curve every comparison reports
CURVE_TOLERANCES = (0.1, 0.25, 0.5, 1.0, 2.0)
DEFAULT_TOLERANCE = 1.0
DEFAULT_VOXEL = 0.05
#: k-d tree query threads: -1 = every core (results do not depend on it)
WORKERS = -1
#: edge (m) of the cells that order the points in memory for the k-d trees (and the
#: blocks that order voxel_filter's output)
_ORDER_CELL = 1.0
#: points VoxelGrid gathers before merging them into its voxels
VOXEL_BATCH = 1 << 20
_JSON_KEYS = ('coverage', 'deviation', 'tolerance_m', 'points', 'ground_truth_points', 'curve',
              'mean_m', 'median_m', 'p95_m', 'voxel_m', 'crop', 'source')


# ------------------------------------------------------------------ checks
def _as_points(points, what='points'):
    p = np.asarray(points, dtype=np.float64)
    if p.size == 0:
        return p.reshape(0, 3)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ConfigError('%s: expected an (N, 3) array of x y z, got shape %s'
                          % (what, p.shape,))
    return p


def _check_leaf(leaf):
    """The voxel edge (m) as a float, 0.0 for none (leaf 0 or None)."""
    if leaf is None:
        return 0.0
    try:
        leaf = float(leaf)
    except (TypeError, ValueError):
        raise ConfigError('voxel leaf size: expected metres (a number >= 0), got %r' % (leaf,))
    if not math.isfinite(leaf) or leaf < 0.0:
        raise ConfigError('voxel leaf size: expected metres (a finite number >= 0, 0 for no '
                          'filter), got %r' % (leaf,))
    return leaf


def check_box(box):
    """`box` as a tuple of 6 floats (xmin, ymin, zmin, xmax, ymax, zmax), None for none;
    ConfigError unless finite with each min <= its max."""
    if box is None:
        return None
    try:
        b = tuple(float(v) for v in box)
    except (TypeError, ValueError):
        raise ConfigError('crop box: expected 6 numbers xmin ymin zmin xmax ymax zmax (m), '
                          'got %r' % (box,))
    if len(b) != 6:
        raise ConfigError('crop box: expected 6 numbers xmin ymin zmin xmax ymax zmax (m), '
                          'got %d: %r' % (len(b), box))
    if not all(math.isfinite(v) for v in b):
        raise ConfigError('crop box: expected finite numbers, got %r' % (b,))
    for axis, lo, hi in zip('xyz', b[:3], b[3:]):
        if lo > hi:
            raise ConfigError('crop box: %smin %g is above %smax %g (expected xmin ymin zmin '
                              'xmax ymax zmax)' % (axis, lo, axis, hi))
    return b


def _check_tolerances(tolerance, curve):
    try:
        tolerance = float(tolerance)
        curve = tuple(float(t) for t in curve)
    except (TypeError, ValueError):
        raise ConfigError('tolerance and curve: expected metres, got %r and %r'
                          % (tolerance, curve))
    for t in (tolerance,) + curve:
        if not math.isfinite(t) or t <= 0.0:
            raise ConfigError('map tolerance: expected a finite distance > 0 m, got %r' % (t,))
    return tolerance, curve


# ------------------------------------------------------------------ voxel filter
def _block(leaf):
    """Voxels per edge of the blocks (about _ORDER_CELL, 1 m) that order voxel_filter's
    output. At most 2**50: every cell is below it in magnitude, so a larger block would
    put the cells in the same blocks (0 and -1) and the same order."""
    if leaf <= 0.0:
        return 1
    return max(1, int(round(min(_ORDER_CELL / leaf, 2.0 ** 50))))


def _voxel_sums(points, leaf, cells=False):
    """(cells (M, 3) int64, None unless `cells`; sums (M, 3); counts (M,) int64) of the
    voxels of edge `leaf` that the (N, 3) `points` occupy, in voxel-key order (C++:
    _cloud_io.voxel_sums, a radix sort of the keys). Cell (i, j, k) = floor(p * (1 / leaf)),
    as PCL's VoxelGrid computes it. The key orders by the block of `_block(leaf)` voxels a
    side first, floor((i, j, k) / block), then by (i, j, k) inside it: neighbours in space
    are neighbours in memory, which the k-d trees need. Each sum is +0.0 plus the voxel's
    points one by one in input order (as np.bincount with weights), so the same bits on
    any CPU. ConfigError for a cell of 2**50 or more (in a column without NaN), else
    ValueError for a NaN coordinate."""
    from .. import _cloud_io
    try:
        return _cloud_io.voxel_sums(points, leaf, _block(leaf), cells)
    except _cloud_io.VoxelRangeError:
        raise ConfigError('voxel filter: coordinates too large for a %g m leaf' % leaf) from None


def voxel_filter(points, leaf):
    """One point per occupied voxel of edge `leaf` (m): the centroid of the voxel's points,
    as PCL's VoxelGrid, (M, 3) sorted by voxel key: voxel (i, j, k) = floor(p / leaf),
    ordered by its block of B = round(1 m / leaf) voxels a side, floor((i, j, k) / B),
    then by (i, j, k) (lexicographic both), so that points near in space are near in
    memory. `leaf` 0 or None returns the points unchanged."""
    p = _as_points(points)
    leaf = _check_leaf(leaf)
    if leaf == 0.0 or len(p) == 0:
        return p
    _, sums, counts = _voxel_sums(p, leaf)
    sums /= counts[:, None]         # each count exactly as a float64
    return sums


class VoxelGrid:
    """The voxel filter of a cloud that arrives in pieces (a map accumulated from many
    messages or scans), in bounded memory: per occupied voxel, its (i, j, k), the sum of
    its points and their count. Points are gathered up to VOXEL_BATCH (1 M) and merged
    into the voxels; a larger `add` is merged a batch at a time, so no more than one
    batch of raw points is held.

    `points()` equals `voxel_filter` of everything added, in the same order, the same
    voxels and counts; the centroids may differ in the last bits (about 1e-16 relative)
    because the sums are added batch by batch instead of in one sequence. They are equal
    bit for bit when every partial sum is exact (e.g. coordinates on a binary grid).
    `leaf` 0 or None keeps every point (no filter)."""

    def __init__(self, leaf=DEFAULT_VOXEL, batch=VOXEL_BATCH):
        self.leaf = _check_leaf(leaf)
        self.batch = int(batch)
        if self.batch < 1:
            raise ConfigError('VoxelGrid batch: expected >= 1 points, got %r' % (batch,))
        self._ijk = np.zeros((0, 3), dtype=np.int64)     # voxel coordinates (i, j, k)
        self._sum = np.zeros((0, 3))
        self._count = np.zeros(0, dtype=np.int64)
        self._pending, self._pending_n = [], 0
        self._raw = []              # leaf 0: the points themselves

    def add(self, points):
        p = _as_points(points)
        if self.leaf == 0.0:
            if len(p):
                self._raw.append(p.copy())
            return
        for start in range(0, len(p), self.batch):
            piece = p[start:start + self.batch]
            self._pending.append(piece.copy())   # the caller may reuse its buffer
            self._pending_n += len(piece)
            if self._pending_n >= self.batch:
                self._merge()

    def _merge(self):
        if not self._pending:
            return
        p = np.concatenate(self._pending) if len(self._pending) > 1 else self._pending[0]
        self._pending, self._pending_n = [], 0
        cells, sums, counts = _voxel_sums(p, self.leaf, cells=True)
        del p
        if len(self._count) == 0:
            self._ijk, self._sum, self._count = cells, sums, counts
            return
        # both in key order: merged in one pass, old voxels first, so each voxel's sum is
        # (+0.0 + its earlier sum) + (this batch's)
        from .. import _cloud_io
        self._ijk, self._sum, self._count = _cloud_io.voxel_merge(
            self._ijk, self._sum, self._count, cells, sums, counts, _block(self.leaf))

    def points(self):
        """(M, 3) centroids, sorted by voxel as voxel_filter's."""
        if self.leaf == 0.0:
            return np.concatenate(self._raw) if self._raw else np.zeros((0, 3))
        self._merge()
        return self._sum / self._count[:, None].astype(np.float64)

    def __len__(self):
        if self.leaf == 0.0:
            return sum(len(p) for p in self._raw)
        self._merge()
        return len(self._count)


# ------------------------------------------------------------------ crop box
def crop_mask(points, box):
    """True for the points inside `box` (xmin, ymin, zmin, xmax, ymax, zmax), edges
    included; all True when box is None."""
    p = _as_points(points)
    b = check_box(box)
    if b is None:
        return np.ones(len(p), dtype=bool)
    lo, hi = np.array(b[:3]), np.array(b[3:])
    return np.all((p >= lo) & (p <= hi), axis=1)


def crop(points, box):
    """The points inside `box` (xmin, ymin, zmin, xmax, ymax, zmax, metres, edges
    included), in their order; unchanged when box is None. ConfigError on a box that is
    not 6 finite numbers with each min <= max."""
    p = _as_points(points)
    if box is None:
        return p
    return p[crop_mask(p, box)]


def prepare(points, voxel=DEFAULT_VOXEL, box=None):
    """What both clouds go through before they are compared: crop, then voxel filter."""
    return voxel_filter(crop(points, box), voxel)


# ------------------------------------------------------------------ results
def _r6(v):
    return None if v is None else round(float(v), 6)


@dataclass
class MapMetrics:
    """One map scored against the ground truth. Percentages 0-100 (`deviation` None for
    an empty map: no map point to be off), distances in metres (None for an empty map);
    `points` and `ground_truth_points` are counts after the crop box and the voxel filter;
    `curve`: [{"tolerance_m", "coverage", "deviation"}] at each curve tolerance; `crop`:
    the box (xmin, ymin, zmin, xmax, ymax, zmax) or None; `voxel_m`: leaf, 0 for none."""
    coverage: float
    deviation: Optional[float]
    tolerance_m: float
    points: int
    ground_truth_points: int
    curve: List[dict] = field(default_factory=list)
    mean_m: Optional[float] = None
    median_m: Optional[float] = None
    p95_m: Optional[float] = None
    voxel_m: float = DEFAULT_VOXEL
    crop: Optional[Tuple[float, ...]] = None
    source: str = ''

    def to_json(self):
        """The results document's map entry: floats rounded to 6 decimals, None for what
        is undefined."""
        return {
            'coverage': _r6(self.coverage), 'deviation': _r6(self.deviation),
            'tolerance_m': _r6(self.tolerance_m), 'points': int(self.points),
            'ground_truth_points': int(self.ground_truth_points),
            'curve': [{'tolerance_m': _r6(c['tolerance_m']), 'coverage': _r6(c['coverage']),
                       'deviation': _r6(c['deviation'])} for c in self.curve],
            'mean_m': _r6(self.mean_m), 'median_m': _r6(self.median_m), 'p95_m': _r6(self.p95_m),
            'voxel_m': _r6(self.voxel_m),
            'crop': None if self.crop is None else [_r6(v) for v in self.crop],
            'source': str(self.source)}

    @classmethod
    def from_json(cls, doc):
        """Read back what to_json wrote; ConfigError naming a missing or extra key."""
        if not isinstance(doc, dict):
            raise ConfigError('map metrics: expected a JSON object, got %r' % (type(doc).__name__,))
        missing = [k for k in _JSON_KEYS if k not in doc]
        extra = sorted(set(doc) - set(_JSON_KEYS))
        if missing or extra:
            raise ConfigError('map metrics: expected the keys %s (missing %s, unexpected %s)'
                              % (', '.join(_JSON_KEYS), missing, extra))

        def opt(v):
            return None if v is None else float(v)
        try:
            return cls(coverage=float(doc['coverage']), deviation=opt(doc['deviation']),
                       tolerance_m=float(doc['tolerance_m']), points=int(doc['points']),
                       ground_truth_points=int(doc['ground_truth_points']),
                       curve=[{'tolerance_m': float(c['tolerance_m']),
                               'coverage': float(c['coverage']), 'deviation': opt(c['deviation'])}
                              for c in doc['curve']],
                       mean_m=opt(doc['mean_m']), median_m=opt(doc['median_m']),
                       p95_m=opt(doc['p95_m']), voxel_m=float(doc['voxel_m']),
                       crop=None if doc['crop'] is None else check_box(doc['crop']),
                       source=str(doc['source']))
        except (TypeError, ValueError, KeyError) as e:
            raise ConfigError('map metrics: a value of the wrong type (%s): %r' % (e, doc))


@dataclass
class MapComparison:
    """The metrics and what they were computed from: `map_points` (the map after crop and
    voxel filter, (M, 3)), `map_distances` (M,): each map point's distance (m) to the
    nearest ground-truth point, exact; `gt_distances` (N,): each ground-truth point's
    distance to the nearest map point, exact up to `gt_cap` (max of the tolerance and the
    curve's) and inf beyond it (and everywhere for an empty map)."""
    metrics: MapMetrics
    map_points: np.ndarray
    map_distances: np.ndarray
    gt_distances: np.ndarray
    gt_cap: float


def distance_statistics(d):
    """(mean, median, p95) of distances d (m), None for none: the mean by math.fsum (exact
    sum, so independent of order and CPU), the median and p95 by np.percentile's 'linear'
    method (numpy's default; Hyndman & Fan type 7)."""
    d = np.asarray(d, dtype=np.float64)
    if len(d) == 0:
        return None, None, None
    mean = math.fsum(d.tolist()) / len(d)
    median, p95 = np.percentile(d, [50.0, 95.0], method='linear')
    return mean, float(median), float(p95)


def _spatial_order(points):
    """A permutation putting points of the same 1 m cell next to each other: a k-d tree
    built on the permuted points and queried with permuted queries reads memory in
    order, 2-3x faster on 10 M points than in a survey's or a map's own order. Each
    query's answer does not depend on the order (nor, should two keys tie, on the sort)."""
    if len(points) == 0:
        return np.zeros(0, dtype=np.intp)
    # per column: numpy reduces a column of an (N, 3) array 10x faster than axis=0
    lo = [points[:, c].min() for c in range(3)]
    cells = [np.floor((points[:, c] - lo[c]) * (1.0 / _ORDER_CELL)) for c in range(3)]
    dims = [float(cells[c].max()) + 1.0 for c in range(3)]
    if dims[0] * dims[1] * dims[2] >= 2.0 ** 52:
        return np.arange(len(points))       # too far apart to key: the order as it is
    key = (cells[0] * dims[1] + cells[1]) * dims[2] + cells[2]     # an integer, exact
    del cells
    # a non-negative float's bits, read as an int64, sort as the float does (and integer
    # sorting is faster than float sorting, with no conversion)
    return np.argsort(key.view(np.int64))


def _kd_tree(points):
    from scipy.spatial import cKDTree
    # sliding-midpoint splits: faster to build than the median's, the same distances
    return cKDTree(points, leafsize=16, balanced_tree=False, compact_nodes=True)


def _scatter(values, order):
    """values given in `order` (values[i] belongs to row order[i]) back in row order;
    order None: as they are."""
    if order is None:
        return values
    out = np.empty_like(values)
    out[order] = values
    return out


class GroundTruthIndex:
    """The ground truth (darpa frame, metres) cropped and voxel-filtered once, on a k-d
    tree (scipy's cKDTree), so that a live node can score many map updates against it.
    `points`: the prepared ground truth (N, 3). ConfigError when nothing is left of it
    (an empty cloud, or a crop box off the course): coverage would mean nothing."""

    def __init__(self, gt_points, voxel=DEFAULT_VOXEL, crop=None):
        self.voxel = _check_leaf(voxel)
        self.crop = check_box(crop)
        self.points = prepare(_as_points(gt_points, 'ground truth'), self.voxel, self.crop)
        if len(self.points) == 0:
            raise ConfigError('ground truth: no points left%s' % (
                ' inside the crop box %s' % (list(self.crop),) if self.crop else ''))
        # voxel_filter's output is in spatial order already; raw points are put in it
        self._order = None if self.voxel else _spatial_order(self.points)
        self._sorted = self.points if self._order is None else \
            np.take(self.points, self._order, axis=0)     # 6x faster than points[order]
        self.tree = _kd_tree(self._sorted)

    def __len__(self):
        return len(self.points)

    def compare(self, map_points, tolerance=DEFAULT_TOLERANCE, curve=CURVE_TOLERANCES,
                source=''):
        """Score a map (darpa frame, metres) against this ground truth: crop and voxel
        filter it as the ground truth was, then coverage and deviation at `tolerance` and
        at each `curve` tolerance. An empty map has coverage 0 and deviation None."""
        tolerance, curve = _check_tolerances(tolerance, curve)
        return self._compare(_PreparedMap(map_points, self.voxel, self.crop), tolerance,
                             curve, source)

    def _compare(self, prepared, tolerance, curve, source):
        m = prepared.points
        n_gt = len(self.points)
        cap = max((tolerance,) + curve)
        if len(m):
            map_d = _scatter(self.tree.query(prepared.sorted, k=1, workers=WORKERS)[0],
                             prepared.order)
            # coverage needs the ground truth's distances only up to the largest tolerance:
            # beyond it the search stops early (inf); within it the distance is the same
            bound = cap * (1.0 + 1e-9) + 1e-12
            gt_d = prepared.tree.query(self._sorted, k=1, distance_upper_bound=bound,
                                       workers=WORKERS)[0]
            gt_d = _scatter(gt_d, self._order)
            gt_d[gt_d > cap] = np.inf
        else:
            map_d = np.zeros(0)
            gt_d = np.full(n_gt, np.inf)
        del prepared

        def coverage(t):
            return 100.0 * np.count_nonzero(gt_d <= t) / n_gt

        def deviation(t):
            return 100.0 * np.count_nonzero(map_d > t) / len(m) if len(m) else None

        mean, median, p95 = distance_statistics(map_d)
        metrics = MapMetrics(
            coverage=coverage(tolerance), deviation=deviation(tolerance),
            tolerance_m=tolerance, points=len(m), ground_truth_points=n_gt,
            curve=[{'tolerance_m': t, 'coverage': coverage(t), 'deviation': deviation(t)}
                   for t in curve],
            mean_m=mean, median_m=median, p95_m=p95, voxel_m=self.voxel, crop=self.crop,
            source=str(source))
        return MapComparison(metrics, m, map_d, gt_d, cap)


class _PreparedMap:
    """A map cropped and filtered (`points`), in spatial order (`sorted`, `order`: the
    permutation, None when voxel_filter's order is already spatial), on its k-d tree."""

    def __init__(self, map_points, voxel, crop):
        self.points = prepare(_as_points(map_points, 'map'), voxel, crop)
        self.order = None if voxel or not len(self.points) else _spatial_order(self.points)
        self.sorted = self.points if self.order is None else \
            np.take(self.points, self.order, axis=0)
        self.tree = _kd_tree(self.sorted) if len(self.points) else None


def score_map(map_points, gt_points, tolerance=DEFAULT_TOLERANCE, voxel=DEFAULT_VOXEL,
              crop=None, curve=CURVE_TOLERANCES, source=''):
    """One map against one ground truth (both (N, 3), darpa frame, metres): see
    GroundTruthIndex.compare. The map is filtered and put on its k-d tree in a second
    thread while the ground truth is (numpy's sorts and scipy's tree build release the
    GIL): the same numbers, sooner on two cores."""
    from concurrent.futures import ThreadPoolExecutor
    voxel, crop = _check_leaf(voxel), check_box(crop)
    tolerance, curve = _check_tolerances(tolerance, curve)
    with ThreadPoolExecutor(max_workers=1) as pool:
        prepared = pool.submit(_PreparedMap, map_points, voxel, crop)
        try:
            index = GroundTruthIndex(gt_points, voxel, crop)
        finally:
            prepared = prepared.result()
    return index._compare(prepared, tolerance, curve, source)
