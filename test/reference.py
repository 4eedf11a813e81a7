"""The tests' own reference computations, independent of the package's code.

Expectations for the scoring are computed here from the sample-run generator's truth
(the odometry and SLAM-like poses it wrote into the bag, the points it wrote into the
coded-artifacts files) with a plain numpy Kabsch fit and a nearest-artifact search, so
that no test compares the package with itself. Used by the pytest unit tests and the
rostest checkers alike.
"""

import math

import numpy as np

THRESHOLD = 5.0


def read_points(path):
    """[(label, xyz)] of a ground-truth or fiducials file, read the simplest way."""
    out = []
    for line in open(path):
        tokens = line.split('#')[0].split()
        if tokens:
            out.append((tokens[0], np.array([float(v) for v in tokens[1:4]])))
    return out


def kabsch(src, dst):
    """R, t minimising sum |R src + t - dst|^2 (a proper rotation)."""
    src, dst = np.asarray(src, float), np.asarray(dst, float)
    ms, md = src.mean(0), dst.mean(0)
    U, _, Vt = np.linalg.svd((src - ms).T.dot(dst - md))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T.dot(U.T)))])
    R = Vt.T.dot(D).dot(U.T)
    return R, md - R.dot(ms)


def brute_force_relative_rmse(placed, gt):
    """The relative metric by enumeration: the least RMSE over every label-consistent
    assignment of the `placed` (label, point) to surveyed `gt` (label, point) and every
    rigid motion (this file's kabsch): the slow, obviously right value that core.relative's
    branch and bound must equal."""
    import itertools
    candidates = [[q for label, q in gt if label == l] for l, _ in placed]
    P = np.array([p for _, p in placed])
    best = None
    for choice in itertools.product(*candidates):
        R, t = kabsch(P, np.array(choice))
        sse = float(np.sum((P.dot(R.T) + t - np.array(choice)) ** 2))
        best = sse if best is None else min(best, sse)
    return math.sqrt(best / len(placed))


def odom_point(e):
    """A truth line's point in the map frame when map = odom (odometry only), or None."""
    if e['T_odom_base'] is None:
        return None
    T = np.array(e['T_odom_base'])
    return T[:3, :3].dot(e['point_report']) + T[:3, 3]


def slam_point(e):
    """A truth line's point in the map frame of the run's SLAM-like estimate."""
    T = np.array(e['T_map_odom_slam']).dot(np.array(e['T_odom_base']))
    return T[:3, :3].dot(e['point_report']) + T[:3, 3]


def placed_in_map(T_base_report=None, slam=False):
    """`place(e)` for `expected_reports`: a truth line's point in the map frame, the
    point being in a report frame `T_base_report` (4x4, default identity) above the
    odometry's base frame; map = odom (odometry only) or, with `slam`, the run's own
    SLAM-like map (its `T_map_odom_slam`)."""
    M = np.eye(4) if T_base_report is None else np.asarray(T_base_report, float)

    def place(e):
        if e['T_odom_base'] is None:
            return None
        T = np.array(e['T_odom_base']).dot(M)
        if slam:
            T = np.array(e['T_map_odom_slam']).dot(T)
        return T[:3, :3].dot(e['point_report']) + T[:3, 3]
    return place


def expected_reports(truth_lines, gt, surveyed, place=odom_point, threshold=THRESHOLD):
    """[(stamp_ns, label, status, position or None, error, error_2d)] in stamp order.

    `place(e)` gives a line's map-frame point (None: TF cannot place it). Each report is
    aligned with the Kabsch fit of the latest sighting of every fiducial stamped at or
    before it, as the paper's causal scoring does.
    """
    observed, out = [], []
    gt_labels = {label for label, _ in gt}
    for e in sorted(truth_lines, key=lambda e: (e['stamp_ns'], e['line'])):
        p_map = place(e)
        if e['label'].startswith('fiducial_'):
            if p_map is not None:
                observed.append((e['stamp_ns'], e['label'], p_map))
            continue
        if e['label'] not in gt_labels:
            out.append((e['stamp_ns'], e['label'], 'unknown_label', None, None, None))
            continue
        if p_map is None:
            out.append((e['stamp_ns'], e['label'], 'no_transform', None, None, None))
            continue
        latest = {label: p for stamp, label, p in observed if stamp <= e['stamp_ns']}
        if len(latest) < 3:
            out.append((e['stamp_ns'], e['label'], 'unaligned', None, None, None))
            continue
        labels = sorted(latest)
        R, t = kabsch([latest[l] for l in labels], [surveyed[l] for l in labels])
        p = R.dot(p_map) + t
        same = [q for label, q in gt if label == e['label']]
        err = min(np.linalg.norm(q - p) for q in same)
        err2 = min(np.linalg.norm((q - p)[:2]) for q in same)
        out.append((e['stamp_ns'], e['label'], 'scored' if err <= threshold else 'missed',
                    p, err, err2))
    return out


def stats(values):
    """(rmse, min, max) of a list, None for each when it is empty."""
    if not values:
        return None, None, None
    v = np.array(values)
    return math.sqrt(np.mean(v * v)), v.min(), v.max()


def nearest_index(gt, label, p):
    """Index (in the ground-truth file) of the closest surveyed `label` artifact to p."""
    return min((j for j, (l, _) in enumerate(gt) if l == label),
               key=lambda j: np.linalg.norm(gt[j][1] - p))


def team_expected(per_robot, gt, report_limit=0, threshold=THRESHOLD):
    """The team's verdicts, DARPA's way: [(robot, stamp_ns, label, scored, position, error)].

    `per_robot`: [(robot, expected_reports(...))] in the robots' order. Every robot's
    reports in stamp order (equal stamps: the robots' order); a report scores when it is
    within the threshold, its surveyed artifact was not found before (by any robot), and
    fewer than `report_limit` reports (any status) came before it.
    """
    merged = sorted((e[0], i, robot, e) for i, (robot, expected) in enumerate(per_robot)
                    for e in expected)
    found, out = set(), []
    for n, (_, _, robot, (stamp, label, status, p, err, err2)) in enumerate(merged):
        gi = None if p is None else nearest_index(gt, label, p)
        scored = (err is not None and err <= threshold and gi not in found
                  and not (report_limit and n >= report_limit))
        if scored:
            found.add(gi)
        out.append((robot, stamp, label, scored, p, err))
    return out


def given_expected(reports, published, threshold=THRESHOLD):
    """Reports already in darpa scored by DARPA's rule as the tests compute it: each report
    (kind, position) against the published artifacts [(kind, xyz)] of its kind, the
    closest one (ties: the first listed), scoring within `threshold` unless that artifact
    was found before. [(index in `published` or None, error or None, scored)]."""
    found, out = set(), []
    for kind, p in reports:
        best = None
        for j, (k, q) in enumerate(published):
            if k == kind:
                d = float(np.linalg.norm(np.asarray(q, float) - np.asarray(p, float)))
                if best is None or d < best[1]:
                    best = (j, d)
        if best is None:
            out.append((None, None, False))
            continue
        scored = best[1] <= threshold and best[0] not in found
        if scored:
            found.add(best[0])
        out.append((best[0], best[1], scored))
    return out


def challenge_expected(truth, artifacts_csv, threshold=THRESHOLD):
    """The subt_challenge run's reports (its generator's truth) scored by `given_expected`
    against its published list (the types as the truth names them): in report order,
    [(published index or None, error or None, scored)]."""
    kind_of = {a['listed_as']: a['type'] for a in truth['artifacts']}
    published = [(kind_of[label], xyz) for label, xyz in read_points(artifacts_csv)]
    return given_expected([(r['darpa_type'], r['position']) for r in truth['reports']],
                          published, threshold)


# -- image_transport's compressedDepth, as compressed_depth_image_transport's codec.cpp
#    writes and reads it (12-byte header {int32 format = 0, float32 A, float32 B}, then a
#    16-bit PNG), for checking the package's encoder and decoder against.

def plugin_compressed_depth(depth, encoding, depth_max=10.0, z0=100.0, png_level=9):
    """The message data the plugin's publisher writes for `depth` (32FC1: float32 metres,
    16UC1: uint16 mm). 32FC1: A = z0 (z0 + 1), B = 1 - A / depth_max in float32; a pixel
    z < depth_max becomes unsigned short(A / z + B) (float32, truncated), else 0."""
    import struct
    import cv2
    if encoding == '32FC1':
        a = np.float32(np.float32(z0) * np.float32(z0 + 1.0))
        b = np.float32(np.float32(1.0) - a / np.float32(depth_max))
        z = np.asarray(depth, np.float32)
        inv = np.zeros(z.shape, np.uint16)
        keep = z < np.float32(depth_max)           # NaN compares false: 0
        inv[keep] = np.trunc(a / z[keep] + b)      # element-wise float32, as the C++ loop
        header = struct.pack('<iff', 0, a, b)
    else:
        inv = np.where(depth > int(depth_max * 1000.0), 0, depth).astype(np.uint16)
        header = struct.pack('<iff', 0, 0.0, 0.0)
    png = cv2.imencode('.png', inv, [cv2.IMWRITE_PNG_COMPRESSION, png_level])[1].tobytes()
    return header + png


def plugin_decode_compressed_depth(data, encoding):
    """What the plugin's subscriber reads from the data: 32FC1 metres (float64, NaN where
    the PNG holds 0) as A / (v - B), 16UC1 the PNG's millimetres as they are."""
    import struct
    import cv2
    _, a, b = struct.unpack('<iff', bytes(data[:12]))
    v = cv2.imdecode(np.frombuffer(bytes(data[12:]), np.uint8), cv2.IMREAD_UNCHANGED)
    if encoding != '32FC1':
        return v
    z = np.full(v.shape, np.nan)
    z[v > 0] = a / (v[v > 0].astype(np.float64) - b)
    return z


def compressed_depth_bound(z, depth_max=10.0, z0=100.0):
    """The most the 32FC1 round trip moves depth z (it only moves it farther):
    v > A / z + B - 1, so A / (v - B) < z A / (A - z), an error below z^2 / (A - z)."""
    a = z0 * (z0 + 1.0)
    return z * z / (a - z)


#: Depth error (m) each encoding of the camera bag carries against the raw 32FC1 depth
#: at depth z (m); the colour encodings do not change depth.
DEPTH_BOUNDS = {
    '32FC1': lambda z: 0.0,
    '16UC1': lambda z: 0.0005,                    # rounded to whole millimetres
    'compressedDepth 16UC1': lambda z: 0.0005,    # the same millimetres, PNG is lossless
    'compressedDepth 32FC1': compressed_depth_bound,
}


def point_bound(depth_error, u, v, fx, fy, cx, cy):
    """How far a point taken along pixel (u, v)'s ray moves when its depth (z) moves by
    depth_error: the ray (x/z, y/z, 1) scaled, a rigid transform keeps the length."""
    return depth_error * math.sqrt(((u - cx) / fx) ** 2 + ((v - cy) / fy) ** 2 + 1.0)


# ---------------------------------------------------------------------- maps

def voxel_centroids(points, leaf):
    """The tests' own voxel filter: one point per occupied cube of side `leaf` (cells
    floor(p / leaf)), the mean of its points; in no particular order."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    if not leaf or not len(points):
        return points
    keys = np.floor(points / leaf).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    sums = np.zeros((len(counts), 3))
    np.add.at(sums, inverse, points)
    return sums / counts[:, None]


def nearest_distances(query, cloud):
    """For each query point, its distance to the nearest point of `cloud`: open3d's
    compute_point_cloud_distance when Debian's python3-open3d is there (a library the
    package does not use), else scipy's pure KDTree (not the cKDTree the package uses)."""
    query = np.asarray(query, dtype=float).reshape(-1, 3)
    cloud = np.asarray(cloud, dtype=float).reshape(-1, 3)
    if not len(query):
        return np.zeros(0)
    try:
        import open3d as o3d
        a, b = o3d.geometry.PointCloud(), o3d.geometry.PointCloud()
        a.points = o3d.utility.Vector3dVector(query)
        b.points = o3d.utility.Vector3dVector(cloud)
        return np.asarray(a.compute_point_cloud_distance(b))
    except ImportError:
        from scipy.spatial import KDTree
        return KDTree(cloud).query(query)[0]


def map_expectations(map_darpa, gt, tolerance=1.0, voxel=0.05):
    """(coverage %, deviation %, map points, ground-truth points) by the definitions of
    DARPA's map_analysis, computed from scratch."""
    m, g = voxel_centroids(map_darpa, voxel), voxel_centroids(gt, voxel)
    to_truth = nearest_distances(m, g)
    to_map = nearest_distances(g, m)
    coverage = 100.0 * np.count_nonzero(to_map <= tolerance) / len(g)
    deviation = 100.0 * np.count_nonzero(to_truth > tolerance) / len(m) if len(m) else None
    return coverage, deviation, len(m), len(g)
