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
