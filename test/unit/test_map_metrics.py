"""subt_scoring.maps.metrics on constructed clouds whose answers are known by hand."""

import math

import numpy as np
import pytest

from subt_scoring.errors import ConfigError
from subt_scoring.maps import metrics
from subt_scoring.maps.metrics import (CURVE_TOLERANCES, GroundTruthIndex, MapMetrics,
                                       VoxelGrid, crop, score_map, voxel_filter)


def grid(n=10, spacing=1.0, z=0.0):
    """n x n points, `spacing` apart, in the plane z (x, y from 0)."""
    x, y = np.meshgrid(np.arange(n) * spacing, np.arange(n) * spacing, indexing='ij')
    return np.stack([x.ravel(), y.ravel(), np.full(n * n, z)], axis=1)


def brute_nearest(a, b):
    """Each row of a's distance to the nearest row of b."""
    return np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=2)).min(axis=1)


# ------------------------------------------------------------------ coverage, deviation
def test_shifted_half_map_coverage_and_deviation_at_each_tolerance():
    # GT: a 10 x 10 grid, 1 m apart. Map: the half with x < 5, 0.3 m above. Every map
    # point is 0.3 m from its GT point; a GT point of column x >= 5 is
    # sqrt((x - 4)^2 + 0.3^2) from the map: 1.044 m for x = 5, > 2 m beyond.
    gt = grid()
    m = gt[gt[:, 0] < 5] + [0.0, 0.0, 0.3]
    r = score_map(m, gt)  # default 5 cm voxels: one point per voxel, unchanged
    expect = {0.1: (0.0, 100.0), 0.25: (0.0, 100.0), 0.5: (50.0, 0.0), 1.0: (50.0, 0.0),
              2.0: (60.0, 0.0)}
    assert [c['tolerance_m'] for c in r.metrics.curve] == list(CURVE_TOLERANCES)
    for c in r.metrics.curve:
        assert (c['coverage'], c['deviation']) == pytest.approx(expect[c['tolerance_m']])
    assert (r.metrics.coverage, r.metrics.deviation) == (50.0, 0.0)
    assert r.metrics.points == 50 and r.metrics.ground_truth_points == 100
    assert r.metrics.mean_m == pytest.approx(0.3, abs=1e-12)
    assert r.metrics.median_m == pytest.approx(0.3, abs=1e-12)
    assert r.metrics.p95_m == pytest.approx(0.3, abs=1e-12)
    # a GT point of column 5 is 1.044 m off: beyond 1 m, within the 2 m cap
    col5 = r.gt_distances[gt[:, 0] == 5]
    assert col5 == pytest.approx(math.sqrt(1.09))
    assert np.all(np.isinf(r.gt_distances[gt[:, 0] >= 6]))
    assert r.gt_cap == 2.0


def test_k_points_three_metres_off_deviate():
    gt = grid()
    k = 7
    off = gt[[3, 17, 22, 45, 58, 61, 99]] + [0.0, 0.0, 3.0]   # 3 m above a GT point
    m = np.concatenate([gt, off])
    r = score_map(m, gt, tolerance=1.0)
    n = len(m)
    assert r.metrics.deviation == pytest.approx(100.0 * k / n)
    assert r.metrics.coverage == 100.0
    for c in r.metrics.curve:
        assert c['deviation'] == pytest.approx(100.0 * k / n)
        assert c['coverage'] == 100.0
    assert np.count_nonzero(r.map_distances == 3.0) == k
    assert r.metrics.mean_m == 3.0 * k / n
    # tolerance above 3 m: nothing deviates
    assert score_map(m, gt, tolerance=3.5).metrics.deviation == 0.0


def test_tolerance_boundary_is_inclusive_for_coverage_and_exclusive_for_deviation():
    gt = np.array([[0.0, 0.0, 0.0]])
    m = np.array([[0.0, 0.0, 0.5]])  # exactly 0.5 m: within 0.5 m
    r = score_map(m, gt, tolerance=0.5, voxel=0)
    assert (r.metrics.coverage, r.metrics.deviation) == (100.0, 0.0)


def test_distances_match_brute_force_and_gt_distances_are_capped():
    rng = np.random.default_rng(3)
    gt = rng.uniform(0, 10, (400, 3))
    m = rng.uniform(0, 10, (300, 3))
    m[:20] += 30.0                                   # far off, past every tolerance
    r = score_map(m, gt, voxel=0)
    assert np.array_equal(r.map_points, m)
    assert np.allclose(r.map_distances, brute_nearest(m, gt), rtol=0, atol=1e-12)
    exact = brute_nearest(gt, m)
    near = exact <= 2.0
    assert np.allclose(r.gt_distances[near], exact[near], rtol=0, atol=1e-12)
    assert np.all(np.isinf(r.gt_distances[~near]))
    d = brute_nearest(m, gt)
    assert r.metrics.deviation == pytest.approx(100.0 * np.count_nonzero(d > 1.0) / 300)
    assert r.metrics.coverage == pytest.approx(100.0 * np.count_nonzero(exact <= 1.0) / 400)


def test_statistics_exact_mean_and_linear_percentiles():
    d = np.array([0.1] * 10 + [1e-17] * 10 + [7.0])
    mean, median, p95 = metrics.distance_statistics(d)
    assert mean == math.fsum(d) / len(d)
    assert median == 0.1 and p95 == np.percentile(d, 95)
    assert metrics.distance_statistics([]) == (None, None, None)


def test_query_threads_do_not_change_anything(monkeypatch):
    rng = np.random.default_rng(5)
    gt, m = rng.uniform(0, 20, (20000, 3)), rng.uniform(0, 20, (10000, 3))
    monkeypatch.setattr(metrics, 'WORKERS', 1)
    one = score_map(m, gt)
    monkeypatch.setattr(metrics, 'WORKERS', -1)
    every = score_map(m, gt)
    assert one.metrics == every.metrics
    assert np.array_equal(one.map_distances, every.map_distances)
    assert np.array_equal(one.gt_distances, every.gt_distances)


def test_index_scores_many_maps_against_one_ground_truth():
    gt = grid()
    index = GroundTruthIndex(gt, voxel=0.05, crop=(0, 0, -1, 4, 9, 1))  # columns 0-4
    assert len(index.points) == 50
    r = index.compare(gt + [0.0, 0.0, 0.3], source='update 1')
    assert r.metrics.points == 50                     # the map is cropped too
    assert r.metrics.coverage == 100.0 and r.metrics.source == 'update 1'
    assert r.metrics.crop == (0.0, 0.0, -1.0, 4.0, 9.0, 1.0)
    r2 = index.compare(gt[:10])
    assert r2.metrics.coverage == 40.0   # column 0 (0 m) and column 1 (1 m: within)


# ------------------------------------------------------------------ empty inputs
def test_empty_map_has_zero_coverage_and_no_deviation():
    r = score_map(np.zeros((0, 3)), grid())
    m = r.metrics
    assert m.coverage == 0.0 and m.deviation is None and m.points == 0
    assert (m.mean_m, m.median_m, m.p95_m) == (None, None, None)
    assert all(c['coverage'] == 0.0 and c['deviation'] is None for c in m.curve)
    assert np.all(np.isinf(r.gt_distances)) and len(r.map_distances) == 0
    doc = m.to_json()
    assert doc['deviation'] is None and MapMetrics.from_json(doc) == m
    # a map cropped to nothing is an empty map too
    r = score_map(grid() + 50.0, grid(), crop=(0, 0, -1, 9, 9, 1))
    assert r.metrics.points == 0 and r.metrics.coverage == 0.0


def test_empty_ground_truth_is_a_configuration_error():
    with pytest.raises(ConfigError, match='ground truth'):
        score_map(grid(), np.zeros((0, 3)))
    with pytest.raises(ConfigError, match='crop box'):
        GroundTruthIndex(grid(), crop=(100, 100, 100, 101, 101, 101))


def test_bad_arguments_raise_config_error():
    for kwargs in ({'tolerance': 0.0}, {'tolerance': -1.0}, {'tolerance': float('nan')},
                   {'curve': (0.1, -0.2)}, {'voxel': -0.05}, {'voxel': float('inf')}):
        with pytest.raises(ConfigError):
            score_map(grid(), grid(), **kwargs)
    with pytest.raises(ConfigError, match=r'\(N, 3\)'):
        score_map(np.zeros((4, 2)), grid())


# ------------------------------------------------------------------ voxel filter
def test_voxel_centroids_of_hand_made_points_sorted_by_voxel():
    # 1 m voxels: each its own block, so the order is (i, j, k)
    p = np.array([[2.5, 0.5, 0.5],       # voxel (2, 0, 0)
                  [0.1, 0.1, 0.1],       # (0, 0, 0)
                  [0.5, 1.5, 0.5],       # (0, 1, 0)
                  [0.3, 0.5, 0.9],       # (0, 0, 0)
                  [-0.5, 0.5, 0.5],      # (-1, 0, 0)
                  [0.5, 0.5, 5.5],       # (0, 0, 5)
                  [0.2, 0.6, 0.5]])      # (0, 0, 0)
    v = voxel_filter(p, 1.0)
    expect = np.array([[-0.5, 0.5, 0.5],
                       [(0.1 + 0.3 + 0.2) / 3, (0.1 + 0.5 + 0.6) / 3, (0.1 + 0.9 + 0.5) / 3],
                       [0.5, 0.5, 5.5],
                       [0.5, 1.5, 0.5],
                       [2.5, 0.5, 0.5]])
    assert np.allclose(v, expect, rtol=0, atol=1e-15)
    assert np.array_equal(voxel_filter(p, 0), p) and np.array_equal(voxel_filter(p, None), p)
    assert voxel_filter(np.zeros((0, 3)), 0.05).shape == (0, 3)


def test_voxel_centroid_is_the_sequential_sum_in_input_order():
    # the same bits on any CPU: sum(...) in input order, divided by the count
    rng = np.random.default_rng(7)
    p = rng.uniform(0.0, 1.0, (1000, 3)) * 0.999 + 1e-4 + 100.0    # one 1 m voxel
    v = voxel_filter(p, 1.0)
    assert v.shape == (1, 3)
    for c in range(3):
        s = 0.0
        for value in p[:, c]:
            s += value
        assert v[0, c] == s / 1000.0


def test_voxel_order_and_centroids_do_not_depend_on_the_key_packing():
    # coordinates too far apart to pack (i, j, k) in one int64 take the lexsort path
    rng = np.random.default_rng(11)
    p = rng.uniform(-2, 2, (5000, 3))
    far = np.concatenate([p, [[1e14, -1e14, 1e14]]])
    v, w = voxel_filter(p, 0.5), voxel_filter(far, 0.5)
    assert np.array_equal(w[:-1], v) and np.array_equal(w[-1], [1e14, -1e14, 1e14])
    # the voxel key: the block of round(1 m / leaf) = 2 voxels a side, then the voxel
    ijk = np.floor(w / 0.5)
    blk = np.floor(ijk / 2)
    order = np.lexsort((ijk[:, 2], ijk[:, 1], ijk[:, 0], blk[:, 2], blk[:, 1], blk[:, 0]))
    assert np.array_equal(order, np.arange(len(w)))
    assert len(np.unique(ijk, axis=0)) == len(w)


def reference_voxels(points, leaf):
    """An independent voxel filter, a plain loop: {cell: [sum x, sum y, sum z, count]},
    each sum +0.0 plus the voxel's points in input order (as np.bincount adds), cell =
    floor(p * (1 / leaf)), in voxel_filter's documented order: by block of
    round(1 m / leaf) voxels a side, then by cell."""
    inv = 1.0 / leaf
    block = max(1, int(round(1.0 / leaf)))
    voxels = {}
    for x, y, z in np.asarray(points).tolist():
        cell = (math.floor(x * inv), math.floor(y * inv), math.floor(z * inv))
        v = voxels.setdefault(cell, [0.0, 0.0, 0.0, 0])
        v[0] += x
        v[1] += y
        v[2] += z
        v[3] += 1
    order = sorted(voxels, key=lambda c: tuple(i // block for i in c) + c)
    return order, voxels


def reference_filter(points, leaf):
    order, voxels = reference_voxels(points, leaf)
    return np.array([[voxels[c][k] / voxels[c][3] for k in range(3)] for c in order]).reshape(-1, 3)


def test_voxel_filter_equals_a_plain_loop_bit_for_bit():
    rng = np.random.default_rng(23)
    for leaf in (0.05, 0.1, 0.3, 1.0, 0.4, 2.5):
        spread = rng.uniform(-7.0, 7.0, (4000, 3))          # negative coordinates too
        dense = rng.normal(0.0, 3.0 * leaf, (3000, 3))      # many points per voxel
        edges = rng.integers(-40, 40, (2000, 3)) * leaf     # on voxel boundaries
        one = rng.uniform(0.25, 0.75, (500, 3)) * leaf + 3 * leaf     # a single voxel
        far = np.concatenate([spread[:300], [[1e12 * leaf, -3e11 * leaf, 7.0]]])  # no one key
        for p in (spread, dense, edges, one, far, np.concatenate([edges, spread, edges])):
            v, ref = voxel_filter(p, leaf), reference_filter(p, leaf)
            assert v.shape == ref.shape and v.tobytes() == ref.tobytes(), leaf
        assert len(voxel_filter(one, leaf)) == 1
    # any memory layout of the (N, 3) array
    p = rng.uniform(-5.0, 5.0, (3000, 6))
    ref = reference_filter(p[:, ::2], 0.3)
    assert voxel_filter(p[:, ::2], 0.3).tobytes() == ref.tobytes()
    assert voxel_filter(np.asfortranarray(p[:, ::2]), 0.3).tobytes() == ref.tobytes()
    assert voxel_filter(p[::-1, ::2], 0.3).tobytes() == reference_filter(p[::-1, ::2], 0.3).tobytes()
    # -0.0: the sum starts at +0.0, so the centroid is +0.0 as np.bincount's
    assert np.signbit(voxel_filter(np.array([[-0.0, -0.0, -0.0]]), 0.05)).sum() == 0


def test_voxel_filter_errors_and_empty_input():
    with pytest.raises(ConfigError, match='too large for a 0.05 m leaf'):
        voxel_filter(np.array([[0.0, 0.0, 0.0], [0.0, 2.0 ** 50 * 0.05, 0.0]]), 0.05)
    with pytest.raises(ConfigError, match='too large'):
        voxel_filter(np.array([[-math.inf, 0.0, 0.0]]), 1.0)
    # just below 2**50 cells is a voxel
    edge = np.array([[(2.0 ** 50 - 1.0) * 0.5, -(2.0 ** 50 - 1.0) * 0.5, 0.0]])
    assert np.array_equal(voxel_filter(edge, 0.5), edge)
    # a NaN coordinate is a ValueError (a cloud read from a file has none: they are dropped)
    with pytest.raises(ValueError, match='NaN'):
        voxel_filter(np.array([[0.0, math.nan, 0.0]]), 0.05)
    for leaf in (0.05, 0, None):
        assert voxel_filter(np.zeros((0, 3)), leaf).shape == (0, 3)
        assert voxel_filter([], leaf).shape == (0, 3)
    g = VoxelGrid(0.05)
    with pytest.raises(ConfigError, match='too large'):
        g.add(np.array([[1e300, 0.0, 0.0]]))
        len(g)


def test_voxel_grid_equals_a_plain_loop_batch_by_batch():
    # VoxelGrid merges what it gathered once it holds `batch` points (an add larger than
    # that a batch at a time): per merge the loop's sums, then (+0.0 + the earlier sum) +
    # this merge's and the counts added, in voxel_filter's order
    rng = np.random.default_rng(29)
    q = np.concatenate([rng.uniform(-3, 3, (20000, 3)), rng.normal(0, 0.2, (5000, 3))])
    for leaf, batch, pieces in ((0.1, 4096, 7), (0.3, 1000, 3), (1.0, 9000, 2), (0.05, 7, 40)):
        p = q if batch > 7 else q[:400]
        g = VoxelGrid(leaf, batch=batch)
        merges, pending = [], []
        for piece in np.array_split(p, pieces):
            g.add(piece)
            for start in range(0, len(piece), batch):
                pending.append(piece[start:start + batch])
                if sum(len(x) for x in pending) >= batch:
                    merges.append(np.concatenate(pending))
                    pending = []
        merges += [np.concatenate(pending)] if pending else []
        total = {}
        for m in merges:
            order, voxels = reference_voxels(m, leaf)
            for c in order:
                old = total.get(c, [0.0, 0.0, 0.0, 0])
                total[c] = [0.0 + old[k] + voxels[c][k] for k in range(3)] + [old[3] + voxels[c][3]]
        block = max(1, int(round(1.0 / leaf)))
        cells = sorted(total, key=lambda c: tuple(i // block for i in c) + c)
        ref = np.array([[total[c][k] / total[c][3] for k in range(3)] for c in cells])
        assert len(merges) > 1 and len(g) == len(cells), leaf
        assert g.points().tobytes() == ref.tobytes(), leaf
        assert len(voxel_filter(p, leaf)) == len(cells)


def test_voxel_grid_equals_voxel_filter_added_in_batches():
    rng = np.random.default_rng(13)
    # coordinates on a 1/64 m grid: every partial sum is exact, so bit-for-bit equal
    p = np.round(rng.uniform(-3, 3, (50000, 3)) * 64) / 64
    g = VoxelGrid(0.25, batch=7000)
    for a, b in ((0, 100), (100, 20000), (20000, 20001), (20001, 50000)):
        g.add(p[a:b])
    assert len(g) == len(voxel_filter(p, 0.25))
    assert np.array_equal(g.points(), voxel_filter(p, 0.25))
    # arbitrary coordinates: the same voxels in the same order, centroids to rounding
    q = rng.uniform(-3, 3, (30000, 3))
    g = VoxelGrid(0.1, batch=4096)
    for piece in np.array_split(q, 9):
        g.add(piece)
    assert np.allclose(g.points(), voxel_filter(q, 0.1), rtol=0, atol=1e-13)
    assert VoxelGrid(0.05).points().shape == (0, 3) and len(VoxelGrid(0.05)) == 0
    raw = VoxelGrid(0)
    raw.add(q[:10])
    raw.add(q[10:20])
    assert np.array_equal(raw.points(), q[:20]) and len(raw) == 20


def test_voxel_grid_keeps_its_own_copy_of_what_was_added():
    buf = np.array([[0.1, 0.1, 0.1]])
    g = VoxelGrid(1.0)
    g.add(buf)
    buf[:] = 9.0
    assert np.array_equal(g.points(), [[0.1, 0.1, 0.1]])


# ------------------------------------------------------------------ crop box
def test_crop_edges_are_inclusive():
    p = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [1.0, 0.5, 0.5],
                  [np.nextafter(1.0, 2.0), 0.5, 0.5], [0.5, -1e-12, 0.5], [0.5, 0.5, 0.5]])
    c = crop(p, (0, 0, 0, 1, 1, 1))
    assert np.array_equal(c, p[[0, 1, 2, 5]])
    assert np.array_equal(crop(p, None), p)
    assert np.array_equal(crop(p, (0.5, 0.5, 0.5, 0.5, 0.5, 0.5)), p[[5]])  # a point box


@pytest.mark.parametrize('box', [(1, 0, 0, 0, 1, 1), (0, 0, 2, 1, 1, 1), (0, 0, 0, 1, 1),
                                 (0, 0, 0, 1, 1, float('nan')), (0, 0, -math.inf, 1, 1, 1),
                                 'abcdef', None.__class__])
def test_bad_crop_boxes_raise_config_error(box):
    with pytest.raises(ConfigError, match='crop box'):
        crop(grid(), box)


# ------------------------------------------------------------------ JSON
def test_json_has_exactly_the_contract_keys_rounded_and_reads_back():
    gt = grid()
    r = score_map(gt[:30] + [0.0, 0.0, 1.0 / 3.0], gt, crop=(-1, -1, -1, 20, 20, 20),
                  source='map.pcd')
    doc = r.metrics.to_json()
    assert set(doc) == {'coverage', 'deviation', 'tolerance_m', 'points', 'ground_truth_points',
                        'curve', 'mean_m', 'median_m', 'p95_m', 'voxel_m', 'crop', 'source'}
    assert doc['coverage'] == 30.0 and doc['mean_m'] == 0.333333
    assert doc['crop'] == [-1.0, -1.0, -1.0, 20.0, 20.0, 20.0] and doc['source'] == 'map.pcd'
    assert all(set(c) == {'tolerance_m', 'coverage', 'deviation'} for c in doc['curve'])
    back = MapMetrics.from_json(doc)
    assert back.to_json() == doc
    with pytest.raises(ConfigError, match='missing'):
        MapMetrics.from_json({k: v for k, v in doc.items() if k != 'p95_m'})


def test_voxel_grid_holds_at_most_a_batch_of_raw_points():
    # 4 M points (96 MB) arrive 100 k at a time: what VoxelGrid allocates stays a small
    # fraction of them (its voxels and the merge of one 200 k batch)
    import tracemalloc
    rng = np.random.default_rng(17)
    g = VoxelGrid(0.5, batch=200_000)
    tracemalloc.start()
    try:
        for _ in range(40):
            piece = rng.uniform(0, 10, (100_000, 3))
            g.add(piece)
            assert g._pending_n < g.batch
            del piece
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert len(g) == 8000 and peak < 0.4 * 4_000_000 * 24, peak
    big = VoxelGrid(0.5, batch=150_000)
    big.add(rng.uniform(0, 10, (1_000_000, 3)))     # merged a batch at a time
    assert big._pending_n < big.batch and len(big) == 8000


def test_score_map_is_the_index_compare():
    # score_map prepares the map in a second thread: the same numbers
    rng = np.random.default_rng(19)
    gt, m = rng.uniform(0, 20, (30000, 3)), rng.uniform(0, 20, (20000, 3))
    for voxel in (0, 0.05, 0.5):
        a = score_map(m, gt, voxel=voxel, crop=(1, 1, 1, 19, 19, 19))
        b = GroundTruthIndex(gt, voxel=voxel, crop=(1, 1, 1, 19, 19, 19)).compare(m)
        assert a.metrics == b.metrics
        assert np.array_equal(a.map_points, b.map_points)
        assert np.array_equal(a.map_distances, b.map_distances)
        assert np.array_equal(a.gt_distances, b.gt_distances)
    with pytest.raises(ConfigError, match='map'):
        score_map(np.zeros((3, 4)), gt)
