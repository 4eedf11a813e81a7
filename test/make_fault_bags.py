#!/usr/bin/env python3
"""Fault variants of the sample run for the fault rostests (test/rostest/faults_*.test).

Reads artifacts/sample_sr.bag, its coded-artifacts file and its truth file, and writes
into OUT_DIR (default artifacts/faults/, git-ignored):

- `sample_sr_tf.bag`: the sample run with (a) a 6 s gap in the odometry
  (chinook/odom -> chinook/base) around the drill report's stamp, and (c) every /tf
  message received 1.5 s after its header stamp (late TF);
- `sample_sr_tf.bag.artifacts`: the coded lines with (b) the report_frame of the fire extinguisher
  at t=...307.36 renamed to a frame that never appears, and (e) a second sighting of
  fiducial_5 at another (later) stamp, 0.3 m off the first, appended at the end;
- `sample_sr_outlier.bag.artifacts`: (f) fiducial_7's point moved 10 m (along the base x axis);
- `fiducials_collinear.txt`: (g) the surveyed fiducials with the three gate tags
  moved onto the line through tag 7 (x axis), so every fit is collinear;
- `faults.truth.json` (`faults_tf.truth.json` for the TF bag): the sample run's truth with a `reports` entry per variant
  (what the generator's truth says TF gives at each line: the gap report none, as the
  gap is wider than the default max_tf_gap (the pose tf2 would interpolate is kept as
  `T_odom_base_interpolated`), the renamed frame none)
  and the fault bag's duration; the rostest checkers compute their expectations
  from it as check_sample_run does from the sample truth.
"""

import argparse
import copy
import json
import os
import sys

import numpy as np
import rosbag
import rospy

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)

GAP_AROUND = 1566248250460000000          # the drill report
GAP_HALF_NS = 3 * 10 ** 9                 # odometry removed in [stamp - 3 s, stamp + 3 s]
TF_DELAY = rospy.Duration(1.5)            # late TF: received 1.5 s after its stamp
RENAMED_STAMP = 1566248307360000000       # the fire extinguisher whose frame is renamed
RENAMED_FRAME = 'chinook/never_published'
DUPLICATE_LABEL = 'fiducial_5'
DUPLICATE_STAMP = 1566248160000000000     # an odometry sample's stamp, after tag 7, before the reports
DUPLICATE_OFFSET = np.array([0.3, -0.2, 0.1])  # map-frame offset of the second sighting (m)
OUTLIER_LABEL = 'fiducial_7'
OUTLIER_SHIFT = np.array([10.0, 0.0, 0.0])     # in the report frame (m)
ODOM, BASE = 'chinook/odom', 'chinook/base'


def tq_matrix(t, q):
    x, y, z, w = q
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def msg_tq(tr):
    return (np.array([tr.translation.x, tr.translation.y, tr.translation.z]),
            np.array([tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w]))


def slerp(q0, q1, r):
    d = float(np.dot(q0, q1))
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9995:
        q = q0 + r * (q1 - q0)
    else:
        a = np.arccos(d)
        q = (np.sin((1 - r) * a) * q0 + np.sin(r * a) * q1) / np.sin(a)
    return q / np.linalg.norm(q)


def stamp_text(ns):
    return '%d.%06d' % (ns // 10 ** 9, (ns % 10 ** 9) // 1000)


def line_tokens(path):
    """(header lines, [token lists]) of a coded-artifacts file."""
    header, rows = [], []
    for raw in open(path):
        if raw.strip().startswith('#') or not raw.strip():
            header.append(raw.rstrip('\n'))
        else:
            rows.append(raw.split())
    return header, rows


def fmt_row(tokens):
    return ' '.join(tokens)


def write_lines(path, header, rows):
    tmp = path + '.tmp'
    with open(tmp, 'w') as f:
        f.write('\n'.join(header + [fmt_row(r) for r in rows]) + '\n')
    os.replace(tmp, path)


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--bag', default=os.path.join(REPO, 'artifacts', 'sample_sr.bag'))
    p.add_argument('--out-dir', default=os.path.join(REPO, 'artifacts', 'faults'))
    a = p.parse_args()
    os.makedirs(a.out_dir, exist_ok=True)
    art = os.path.join(os.path.dirname(a.bag), os.path.basename(a.bag) + '.artifacts')
    truth = json.load(open(os.path.join(os.path.dirname(a.bag), 'sample_sr.truth.json')))
    lines = truth['reports'][os.path.basename(art)]

    # --- (a) + (c): the TF bag; odometry samples kept for the expectations
    odom = {}            # stamp_ns -> (t, q)
    static_T = None
    out_bag = os.path.join(a.out_dir, 'sample_sr_tf.bag')
    tmp_bag = out_bag + '.tmp'
    lo, hi = GAP_AROUND - GAP_HALF_NS, GAP_AROUND + GAP_HALF_NS
    before_gap = after_gap = None
    removed = 0
    last_ns = None
    with rosbag.Bag(a.bag) as src, rosbag.Bag(tmp_bag, 'w') as dst:
        for topic, msg, t in src.read_messages():
            if topic == '/tf_static':
                for tr in msg.transforms:
                    static_T = tq_matrix(*msg_tq(tr.transform))
                dst.write(topic, msg, t)
                continue
            kept = []
            for tr in msg.transforms:
                ns = tr.header.stamp.to_nsec()
                if tr.header.frame_id == ODOM and tr.child_frame_id == BASE:
                    odom[ns] = msg_tq(tr.transform)
                    if lo <= ns <= hi:
                        removed += 1
                        continue
                    if ns < lo:
                        before_gap = ns
                    elif after_gap is None:
                        after_gap = ns
                kept.append(tr)
            if not kept:
                continue
            msg.transforms = kept
            stamp = max(tr.header.stamp for tr in kept)
            received = stamp + TF_DELAY
            last_ns = max(last_ns or 0, received.to_nsec())
            dst.write(topic, msg, received)
    os.replace(tmp_bag, out_bag)
    t0, q0 = odom[before_gap]
    t1, q1 = odom[after_gap]
    r = (GAP_AROUND - before_gap) / float(after_gap - before_gap)
    T_gap = tq_matrix(t0 + r * (t1 - t0), slerp(q0, q1, r))
    T_cam = static_T  # base <- optical camera frame

    header, rows = line_tokens(art)
    by_stamp = {}
    for row in rows:
        by_stamp.setdefault(row[1], row)

    def odom_T(ns):
        return tq_matrix(*odom[ns])

    # --- (b) + (e): tf.artifacts
    tf_rows = [list(r) for r in rows]
    tf_lines = copy.deepcopy(lines)
    for row in tf_rows:
        if row[1] == stamp_text(RENAMED_STAMP) and row[0] != DUPLICATE_LABEL:
            row[8] = RENAMED_FRAME
    for e in tf_lines:
        if e['stamp_ns'] == RENAMED_STAMP:
            e['T_odom_base'] = None
            e['fault'] = 'report_frame %s never appears' % RENAMED_FRAME
        if e['stamp_ns'] == GAP_AROUND:
            e['T_odom_base'] = None
            e['T_odom_base_interpolated'] = T_gap.tolist()
            e['fault'] = ('odometry gap %s..%s, wider than max_tf_gap: not interpolated'
                          % (stamp_text(before_gap), stamp_text(after_gap)))
    first = next(e for e in lines if e['label'] == DUPLICATE_LABEL)
    T_first = np.array(first['T_odom_base'])
    p_map = T_first[:3, :3].dot(first['point_report']) + T_first[:3, 3] + DUPLICATE_OFFSET
    T_dup = odom_T(DUPLICATE_STAMP)
    p_base = np.linalg.inv(T_dup).dot(np.append(p_map, 1.0))[:3]
    p_cam = np.linalg.inv(T_cam).dot(np.append(p_base, 1.0))[:3]
    src_row = next(r for r in rows if r[0] == DUPLICATE_LABEL)
    tf_rows.append([DUPLICATE_LABEL, stamp_text(DUPLICATE_STAMP), src_row[2], src_row[3],
                    src_row[4]] + ['%.6f' % v for v in p_cam] + [BASE] +
                   ['%.6f' % v for v in p_base])
    dup = copy.deepcopy(first)
    dup.update(line=max(e['line'] for e in lines) + 1, stamp_ns=DUPLICATE_STAMP,
               time=stamp_text(DUPLICATE_STAMP), point_report=[float('%.6f' % v) for v in p_base],
               point_image=[float('%.6f' % v) for v in p_cam], T_odom_base=T_dup.tolist(),
               fault='second sighting of %s, %s m off the first in the map frame'
               % (DUPLICATE_LABEL, DUPLICATE_OFFSET.tolist()))
    tf_lines.append(dup)
    write_lines(os.path.join(a.out_dir, 'sample_sr_tf.bag.artifacts'),
                header + ['# fault variant (make_fault_bags.py): %s renamed at %s; a second %s at %s'
                          % (RENAMED_FRAME, stamp_text(RENAMED_STAMP), DUPLICATE_LABEL,
                             stamp_text(DUPLICATE_STAMP))], tf_rows)

    # --- (f): outlier.artifacts
    out_rows = [list(r) for r in rows]
    out_lines = copy.deepcopy(lines)
    for row in out_rows:
        if row[0] == OUTLIER_LABEL:
            pb = np.array([float(v) for v in row[9:12]]) + OUTLIER_SHIFT
            pc = np.linalg.inv(T_cam).dot(np.append(pb, 1.0))[:3]
            row[5:8] = ['%.6f' % v for v in pc]
            row[9:12] = ['%.6f' % v for v in pb]
    for e in out_lines:
        if e['label'] == OUTLIER_LABEL:
            e['point_report'] = (np.array(e['point_report']) + OUTLIER_SHIFT).tolist()
            e['fault'] = 'outlier: moved %s m in the report frame' % OUTLIER_SHIFT.tolist()
    write_lines(os.path.join(a.out_dir, 'sample_sr_outlier.bag.artifacts'),
                header + ['# fault variant (make_fault_bags.py): %s moved %s m'
                          % (OUTLIER_LABEL, OUTLIER_SHIFT.tolist())], out_rows)

    # --- (g): collinear surveyed fiducials
    fid_path = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')
    fh, frows = line_tokens(fid_path)
    tag7 = next(r for r in frows if r[0] == 'fiducial_7')
    y7, z7 = tag7[2], tag7[3]
    gate_x = {'fiducial_4': '0.5821', 'fiducial_5': '1.5821', 'fiducial_6': '-0.4179'}
    for row in frows:
        if row[0] in gate_x:
            row[1:4] = [gate_x[row[0]], y7, z7]
    write_lines(os.path.join(a.out_dir, 'fiducials_collinear.txt'),
                fh + ['# fault variant (make_fault_bags.py): the gate tags moved onto the line '
                      'y = %s, z = %s through fiducial_7' % (y7, z7)], frows)

    # --- truth for the checkers
    t = copy.deepcopy(truth)
    t['reports'] = {'sample_sr_tf.bag.artifacts': tf_lines, 'sample_sr_outlier.bag.artifacts': out_lines,
                    'sample_sr.bag.artifacts': lines}
    t['faults'] = {'gap_report_ns': GAP_AROUND, 'renamed_ns': RENAMED_STAMP,
                   'renamed_frame': RENAMED_FRAME, 'duplicate': [DUPLICATE_LABEL, DUPLICATE_STAMP],
                   'outlier': OUTLIER_LABEL}
    with open(os.path.join(a.out_dir, 'faults.truth.json'), 'w') as f:
        json.dump(t, f, indent=1)  # for runs of sample_sr.bag
    t['bag'] = dict(truth['bag'], file='sample_sr_tf.bag',
                    duration_s=(last_ns - truth['bag']['first_stamp_ns']) / 1e9,
                    gap=[before_gap, after_gap], odometry_removed=removed,
                    tf_delay_s=TF_DELAY.to_sec())
    with open(os.path.join(a.out_dir, 'faults_tf.truth.json'), 'w') as f:
        json.dump(t, f, indent=1)  # for runs of sample_sr_tf.bag
    print('make_fault_bags: %s (%d odometry samples removed, TF 1.5 s late) and variants in %s'
          % (out_bag, removed, a.out_dir))


if __name__ == '__main__':
    sys.exit(main())
