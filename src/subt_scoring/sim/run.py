"""The deterministic sample run: a SubT-Tunnel-like bag, its coded artifacts and its truth.

The robot `chinook` drives into the DARPA Tunnel Circuit's Safety Research course
(configuration B), sees the entrance gate's AprilTags 4, 5, 6 and the distal tag 7,
passes several surveyed artifacts, turns back and sees two of them again. Everything is
generated from one seed:

- `<name>.bag`: `/tf` with the wheel-odometry estimate `chinook/odom -> chinook/base`
  (50 Hz; integrated from the true motion with a heading bias, a scale error and small
  noise) and the recording team's own `map -> chinook/odom` (10 Hz, a fixed arbitrary
  transform that tf_filter must strip); `/tf_static` (latched) with the camera.
- `<name>.bag.artifacts`: coded fiducials (best sighting of each tag) and artifact
  reports; every point is the object's TRUE position in the TRUE base frame at a stamp
  that is exactly one of the 50 Hz odometry samples.
- `<name>_faults.bag.artifacts`: the same plus an `unaligned`, an `unknown_label` and a
  `no_transform` report.
- `<name>.truth.json`: what a test needs to compute expected scores independently.

Positions are from DARPA's survey (ground_truth/gt_sr_B.txt and fiducials_sr.txt, copied
below and checked against those files by test/unit/test_sample_run.py). Stamps are built
from integer nanoseconds, never from floats. No rospy here: rosbag and message classes
only, so this runs without a ROS master.
"""

import json
import math

import numpy as np

from .. import formats
from . import bagwriting
from ..core import portable
from ..core.portable import matmul, mul

ROUTE_VERSION = 1
GENERATOR = 'make_sample_run'

ROBOT = 'chinook'
MAP_FRAME = 'map'
ODOM_FRAME = 'chinook/odom'
BASE_FRAME = 'chinook/base'
CAMERA_FRAME = 'chinook/multisense/left_camera_optical_frame'
DARPA_FRAME = 'darpa'

#: First stamp, like the SubT-Tunnel bag sr_B_route1 (ROS time 1566248111.460000).
T0_NS = 1566248111 * 1000000000 + 460000000
#: The odometry period: 50 Hz.
DT_NS = 20000000
DT = DT_NS * 1e-9
#: The recording team's map -> odom is published every MAP_EVERY odometry samples (10 Hz).
MAP_EVERY = 5

#: Pinhole camera of the coded images (MultiSense left camera, as in the coding tool).
WIDTH, HEIGHT = 1024, 544
FX = FY = 600.0
CX, CY = 512.0, 272.0
#: The camera in the base frame: 0.2 m forward, 0.5 m up, optical axes (z forward,
#: x right, y down).
CAMERA_XYZ = (0.2, 0.0, 0.5)
CAMERA_R = np.array([[0.0, 0.0, 1.0],
                     [-1.0, 0.0, 0.0],
                     [0.0, -1.0, 0.0]])

#: The recording team's own map -> chinook/odom (30 degrees yaw and an offset); any
#: non-identity transform would do: the package's tf_filter must strip it.
RECORDING_MAP_ODOM = {'yaw_deg': 30.0, 'xyz': (12.0, -4.0, 0.3)}

#: ground_truth/gt_sr_B.txt in line order (DARPA sr course frame, metres; DARPA's survey,
#: subtchallenge/systems_tunnel_ground_truth, Tunnel_Artifact_Ground_Truth.xlsx).
GT_SR_B = (
    ('fire_extinguisher', (90.5276, 3.8439, 2.4010)),
    ('cell_phone', (94.6677, -23.2822, 1.7960)),
    ('backpack', (89.8570, -65.7730, 2.2820)),
    ('survivor', (95.1826, -95.4276, 1.5160)),
    ('drill', (91.5244, -130.9666, 1.3720)),
    ('survivor', (120.5863, -161.4360, 1.0230)),
    ('cell_phone', (117.1953, -97.2865, 1.0330)),
    ('backpack', (135.5515, -91.1330, 0.7680)),
    ('drill', (114.1621, -70.6865, 1.8990)),
    ('backpack', (133.3102, -35.0777, 2.2290)),
    ('survivor', (139.5487, -53.9305, 1.3670)),
    ('cell_phone', (155.5585, -43.3790, 1.0090)),
    ('drill', (181.4447, -54.0261, 0.5750)),
    ('fire_extinguisher', (166.8649, 19.4400, 1.9500)),
    ('backpack', (156.8302, -19.1021, 1.2600)),
    ('drill', (124.0403, -8.7747, 2.1820)),
    ('backpack', (128.6019, 24.3914, 2.4140)),
    ('fire_extinguisher', (105.7697, -5.9155, 2.7420)),
    ('fire_extinguisher', (67.7603, 63.2394, 3.3940)),
    ('cell_phone', (55.5992, 15.9185, 1.3130)),
)
#: ground_truth/fiducials_sr.txt (same source): gate tags 4, 5, 6 and the distal tag 7.
FIDUCIALS_SR = {
    4: (0.5821, 1.6848, 0.5010),
    5: (0.5746, 0.2644, 2.5562),
    6: (0.5829, -1.6740, 0.9853),
    7: (29.7281, 1.1241, 1.0932),
}

#: The route in the sr course frame (x, y), metres: start outside the gate, in through
#: the gate past tag 7, up to the cell phone's drift, east past two fire extinguishers to
#: the drill, back to the cell phone's dead end, and back west past the first fire
#: extinguisher to the first cell phone, where the robot parks.
START_XY = (-8.0, 0.5)
START_YAW_DEG = 15.0
WAYPOINTS = (
    (-8.0, 0.5),     # 0 start, outside the gate
    (0.0, 0.2),      # 1 through the gate (tags 4, 5, 6 at x ~ 0.58)
    (28.0, 0.0),     # 2 past the distal tag 7 (29.7, 1.1)
    (44.0, 1.0),     # 3
    (50.0, 9.0),     # 4 towards the cell phone (55.6, 15.9)
    (52.5, 12.0),    # 5
    (62.0, 2.5),     # 6 back to the main drift
    (84.0, 3.0),     # 7 fire extinguisher (90.5, 3.8) ahead
    (97.0, 1.0),     # 8
    (101.0, -2.0),   # 9 fire extinguisher (105.8, -5.9) ahead
    (104.0, -4.0),   # 10
    (120.0, -7.0),   # 11 drill (124.0, -8.8) ahead; turn back here
    (104.0, -9.0),   # 12
    (97.0, -14.0),   # 13 cell phone (94.7, -23.3) ahead
    (95.5, -17.5),   # 14
    (95.5, -18.5),   # 15 dead end; turn back
    (97.5, -8.0),    # 16
    (99.0, 0.5),     # 17
    (95.5, 2.8),     # 18 fire extinguisher (90.5, 3.8) again
    (70.0, 3.0),     # 19
    (62.0, 5.0),     # 20
    (58.0, 9.5),     # 21 park, cell phone (55.6, 15.9) in view
)
SWITCH_RADIUS = 1.5        # next waypoint when closer than this (m)
ARRIVE_RADIUS = 0.3        # the last waypoint counts as reached (m)
HOLD_START_S = 1.0         # standing still before driving (s)
HOLD_END_S = 2.0           # parked at the end of the bag (s)
V_NOMINAL = 1.0            # m/s, modulated by +-10 %
V_MAX_TURN = 0.6           # rad/s
ACCEL = 0.5                # m/s^2
HEADING_GAIN = 1.5         # rad/s per rad of heading error

#: Fiducial sightings: (tag id, camera range at which the coder's best sighting is taken,
#: the last waypoint index the robot may be heading to). Gate tags 5, 6, 4 are seen in
#: that order (not id order), tag 7 about 30 m inside.
FIDUCIAL_PLAN = ((5, 5.5, 1), (6, 4.3, 1), (4, 3.4, 1), (7, 4.0, 2))
#: Artifact reports: (label, index in gt_sr_B.txt, first waypoint index the robot must be
#: heading to, camera range (m) at which it is coded).
REPORT_PLAN = (
    ('cell_phone', 19, 4, 6.0),
    ('fire_extinguisher', 0, 7, 6.5),
    ('fire_extinguisher', 17, 9, 6.0),
    ('drill', 15, 11, 6.0),
    ('cell_phone', 1, 13, 6.0),
    ('fire_extinguisher', 0, 18, 5.5),
    ('cell_phone', 19, 21, 7.5),
)
#: The fault lines' settings (see `_fault_lines`).
FAULT_ROBOT_DOG_POINT = (4.0, 0.8, -0.3)      # in the base frame
FAULT_LATE_NS = 30 * 1000000000                # after the bag's last message


class OdometryModel:
    """Wheel odometry's systematic and random errors, applied per 50 Hz increment.

    heading_bias_rad_per_m: heading error added per metre travelled (unequal wheel
    radii); scale_error: relative error of the distance travelled; turn_scale_error:
    relative error of every heading change (skid-steer slip, wheelbase error: what keeps
    the error growing after a U-turn instead of unwinding); translation_noise:
    std of the lateral and longitudinal increment error per metre; heading_noise: std
    of the heading error, rad per sqrt(m). The start pose's noise is zero.
    """

    def __init__(self, heading_bias_rad_per_m=0.0006, scale_error=0.015,
                 turn_scale_error=0.05, translation_noise=0.01, heading_noise=0.0005):
        self.heading_bias_rad_per_m = heading_bias_rad_per_m
        self.scale_error = scale_error
        self.turn_scale_error = turn_scale_error
        self.translation_noise = translation_noise
        self.heading_noise = heading_noise

    def as_dict(self):
        return {'heading_bias_rad_per_m': self.heading_bias_rad_per_m,
                'scale_error': self.scale_error,
                'turn_scale_error': self.turn_scale_error,
                'translation_noise_per_m': self.translation_noise,
                'heading_noise_rad_per_sqrt_m': self.heading_noise,
                'description': 'per 50 Hz step with true body-frame increment (dR, dp), '
                               'ds = |dp|: dp_est = (1 + scale_error) dp + '
                               'translation_noise ds (n1, n2, 0); dR_est = dR Rz(e), '
                               'e = heading_bias ds + turn_scale_error dyaw + '
                               'heading_noise sqrt(ds) n3, dyaw = atan2(dR[1,0], dR[0,0]); n ~ N(0, 1) '
                               'by Box-Muller from numpy RandomState(seed) uniforms (core.portable), three per step'}


# --------------------------------------------------------------------------- geometry

def rot_x(a):
    c, s = portable.cos(a), portable.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a):
    c, s = portable.cos(a), portable.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a):
    c, s = portable.cos(a), portable.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def make_transform(R, t):
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def invert(T):
    R, t = T[:3, :3], T[:3, 3]
    return make_transform(R.T, -matmul(R.T, t))


def apply(T, p):
    return matmul(T[:3, :3], np.asarray(p, dtype=float)) + T[:3, 3]


def quaternion_from_matrix(R):
    """Unit quaternion (x, y, z, w), w >= 0, of a rotation matrix."""
    m = R
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2.0
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2.0
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2.0
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    q = np.array(q)
    if q[3] < 0.0:
        q = -q
    return q / portable.norm(q)


def matrix_from_tq(tq):
    """4x4 from (tx, ty, tz, qx, qy, qz, qw); the quaternion is normalised first."""
    t = np.asarray(tq[:3], dtype=float)
    x, y, z, w = np.asarray(tq[3:], dtype=float) / portable.norm(tq[3:])
    R = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    return make_transform(R, t)


def tq_from_matrix(T):
    return [float(v) for v in T[:3, 3]] + [float(v) for v in quaternion_from_matrix(T[:3, :3])]


def camera_transform():
    """T_base_camera: the optical frame in the base frame."""
    return make_transform(CAMERA_R, CAMERA_XYZ)


def recording_map_odom():
    c = RECORDING_MAP_ODOM
    return make_transform(rot_z(math.radians(c['yaw_deg'])), c['xyz'])


def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


# --------------------------------------------------------------------------- the course

def floor_height(x, y):
    """The tunnel floor's z (sr frame), m: flat at the gate, rising ~1.6 m into the course,
    with a cross slope and gentle undulations. Returns (z, dz/dx, dz/dy)."""
    def rise(u):
        return 1.6 / (1.0 + portable.exp(-(u - 55.0) / 14.0))

    def drise(u):
        r = rise(u)
        return r * (1.0 - r / 1.6) / 14.0

    g, dg = rise(x) - rise(0.0), drise(x)
    wave, dwave = 0.1 * portable.sin(x / 8.0), 0.1 * portable.cos(x / 8.0) / 8.0
    env, denv = rise(x) / 1.6, drise(x) / 1.6
    z = g + 0.015 * y + wave * env
    dzdx = dg + dwave * env + wave * denv
    dzdy = 0.015
    return z, dzdx, dzdy


def simulate_route():
    """The true planar motion, one state per 50 Hz sample: (x, y, yaw, target waypoint).

    A unicycle following WAYPOINTS with bounded turn rate and acceleration; it slows in
    sharp turns and turns almost in place for the U-turns. Deterministic (no noise).
    """
    x, y = START_XY
    yaw = math.radians(START_YAW_DEG)
    v = 0.0
    target = 1
    last = len(WAYPOINTS) - 1
    hold = int(round(HOLD_START_S / DT))
    states = []
    k = 0
    arrived_at = None
    while True:
        t = k * DT
        states.append((x, y, yaw, target))
        if arrived_at is not None:
            v = max(0.0, v - ACCEL * DT)
            if v == 0.0 and k - arrived_at >= int(round(HOLD_END_S / DT)) and (k % MAP_EVERY) == 0:
                break
            omega = 0.0
        elif k < hold:
            omega = 0.0
        else:
            tx, ty = WAYPOINTS[target]
            dist = portable.hypot(tx - x, ty - y)
            while target < last and dist < SWITCH_RADIUS:
                target += 1
                tx, ty = WAYPOINTS[target]
                dist = portable.hypot(tx - x, ty - y)
            if target == last and dist < ARRIVE_RADIUS:
                arrived_at = k
                omega = 0.0
                v = max(0.0, v - ACCEL * DT)
            else:
                err = _wrap(portable.atan2(ty - y, tx - x) - yaw)
                omega = max(-V_MAX_TURN, min(V_MAX_TURN, HEADING_GAIN * err))
                v_cmd = V_NOMINAL * (1.0 + 0.1 * portable.sin(t / 7.0)) * max(0.0, portable.cos(err)) ** 3
                if target == last:
                    v_cmd = min(v_cmd, 0.5 * dist)
                v += max(-ACCEL * DT, min(ACCEL * DT, v_cmd - v))
        x += v * portable.cos(yaw + 0.5 * omega * DT) * DT
        y += v * portable.sin(yaw + 0.5 * omega * DT) * DT
        yaw = _wrap(yaw + omega * DT)
        k += 1
        if k > 10 * 60 * 50:
            raise RuntimeError('the route did not finish within 10 minutes')
    return states


def true_poses(states):
    """T_darpa_base per sample: planar state + floor height, slope-following roll and
    pitch and a little deterministic rocking (so the alignment is genuinely 3-D)."""
    poses = []
    for k, (x, y, yaw, _) in enumerate(states):
        t = k * DT
        z, dzdx, dzdy = floor_height(x, y)
        c, s = portable.cos(yaw), portable.sin(yaw)
        along = dzdx * c + dzdy * s
        left = -dzdx * s + dzdy * c
        pitch = -portable.atan(along) + math.radians(0.5) * portable.sin(2 * math.pi * t / 3.7 + 0.4)
        roll = portable.atan(left) + math.radians(0.8) * portable.sin(2 * math.pi * t / 5.3 + 1.0)
        R = mul(rot_z(yaw), rot_y(pitch), rot_x(roll))
        poses.append(make_transform(R, (x, y, z)))
    return poses


def integrate_odometry(poses, model, seed):
    """T_odom_base per sample: the dead-reckoned estimate, identity at the start pose.

    Returns (list of (tx, ty, tz, qx, qy, qz, qw) as written to the bag, list of 4x4).
    """
    rng = np.random.RandomState(seed)
    T = np.eye(4)
    estimates = [T]
    for k in range(len(poses) - 1):
        D = matmul(invert(poses[k]), poses[k + 1])
        dp = D[:3, 3]
        ds = float(portable.norm(dp))
        n = portable.standard_normal(rng, 3)
        dp_est = dp * (1.0 + model.scale_error) + \
            model.translation_noise * ds * np.array([n[0], n[1], 0.0])
        dyaw = portable.atan2(D[1, 0], D[0, 0])
        e = (model.heading_bias_rad_per_m * ds + model.turn_scale_error * dyaw +
             model.heading_noise * math.sqrt(ds) * n[2])
        T = matmul(T, make_transform(matmul(D[:3, :3], rot_z(e)), dp_est))
        estimates.append(T)
    tqs = [tq_from_matrix(E) for E in estimates]
    return tqs, [matrix_from_tq(tq) for tq in tqs]


# --------------------------------------------------------------------------- observations

def observe(T_darpa_base, p_darpa):
    """(point in base, point in camera, (u, v)) of a darpa point, or None when it is
    behind the camera or outside the image."""
    p_b = apply(invert(T_darpa_base), p_darpa)
    p_c = apply(invert(camera_transform()), p_b)
    if p_c[2] <= 0.1:
        return None
    u = CX + FX * p_c[0] / p_c[2]
    v = CY + FY * p_c[1] / p_c[2]
    if not (0.0 <= u < WIDTH and 0.0 <= v < HEIGHT):
        return None
    return p_b, p_c, (u, v)


def _find_sighting(poses, states, p_darpa, rng_m, first_k, waypoint_min=0, waypoint_max=None,
                   margin=10.0):
    """The first sample >= first_k, heading to a waypoint in [waypoint_min, waypoint_max],
    where the point is within rng_m of the camera and inside the image (with margin)."""
    cam = camera_transform()
    for k in range(first_k, len(poses)):
        target = states[k][3]
        if target < waypoint_min or (waypoint_max is not None and target > waypoint_max):
            continue
        cam_pos = apply(matmul(poses[k], cam), (0.0, 0.0, 0.0))
        if portable.norm(cam_pos - np.asarray(p_darpa)) > rng_m:
            continue
        seen = observe(poses[k], p_darpa)
        if seen is None:
            continue
        u, v = seen[2]
        if margin <= u < WIDTH - margin and margin <= v < HEIGHT - margin:
            return k
    raise RuntimeError('no sighting of %s within %.1f m after sample %d' % (p_darpa, rng_m, first_k))


def write_odometry_tf(bag, n, stamp, odom_tq, each=None):
    """The /tf of a one-robot sample run, step by step: odom -> base at each of the `n`
    odometry stamps `stamp(k)` (ns), the recording team's fixed map -> odom
    (recording_map_odom) every MAP_EVERY steps, then `each(k, stamp_ns)` for whatever
    else step k writes (a SLAM estimate, a scan)."""
    map_tq = tq_from_matrix(recording_map_odom())
    for k in range(n):
        s = stamp(k)
        bag.write('/tf', bagwriting.tf_message(s, ODOM_FRAME, BASE_FRAME, odom_tq[k]), s)
        if k % MAP_EVERY == 0:
            bag.write('/tf', bagwriting.tf_message(s, MAP_FRAME, ODOM_FRAME, map_tq), s)
        if each is not None:
            each(k, s)


def _stamp(k):
    return T0_NS + k * DT_NS


def _report(label, stamp_ns, p_b, p_c, uv, integer_pixels):
    if integer_pixels:
        u, v = float(round(uv[0])), float(round(uv[1]))
    else:
        u, v = round(float(uv[0]), 6), round(float(uv[1]), 6)
    return formats.CodedReport(label, stamp_ns, u, v, CAMERA_FRAME,
                               tuple(float(c) for c in p_c), BASE_FRAME,
                               tuple(float(c) for c in p_b))


class SampleRun:
    """The whole run, computed in memory; `write` puts it on disk."""

    def __init__(self, name='sample_sr', seed=1, model=None):
        self.name = name
        self.seed = seed
        self.model = model or OdometryModel()
        self.states = simulate_route()
        self.poses = true_poses(self.states)
        self.odom_tq, self.odom = integrate_odometry(self.poses, self.model, seed)
        self.n = len(self.poses)
        self.first_ns = _stamp(0)
        self.last_ns = _stamp(self.n - 1)
        self.T_darpa_odom = self.poses[0]
        self._plan()

    # -- what the coder saw
    def _plan(self):
        fid = []
        for tag, rng_m, wp_max in FIDUCIAL_PLAN:
            k_tag = _find_sighting(self.poses, self.states, FIDUCIALS_SR[tag], rng_m, 0,
                                   waypoint_max=wp_max)
            fid.append({'kind': 'fiducial', 'label': 'fiducial_%d' % tag, 'k': k_tag,
                        'fiducial_id': tag, 'gt_index': None,
                        'true_position': FIDUCIALS_SR[tag], 'fault': None})
        by_time = sorted(fid, key=lambda e: e['k'])
        if [e['fiducial_id'] for e in by_time] == sorted(e['fiducial_id'] for e in fid):
            raise RuntimeError('fiducials were seen in id order')
        self.fiducials = sorted(fid, key=lambda e: e['fiducial_id'])
        self.fiducials_by_time = by_time

        reports = []
        k = 0
        for label, gt_index, wp_min, rng_m in REPORT_PLAN:
            gt_label, xyz = GT_SR_B[gt_index]
            assert gt_label == label
            k = _find_sighting(self.poses, self.states, xyz, rng_m, k + 1, waypoint_min=wp_min)
            reports.append({'kind': 'artifact', 'label': label, 'k': k, 'fiducial_id': None,
                            'gt_index': gt_index, 'true_position': xyz, 'fault': None})
        self.reports = reports
        self.faults = self._fault_lines()

    def _fault_lines(self):
        f2, f3 = self.fiducials_by_time[1]['k'], self.fiducials_by_time[2]['k']
        # 1. An artifact coded before the third fiducial: the darpa frame cannot exist yet.
        #    The far cell phone (55.6, 15.9) is in view through the gate.
        k_un = (f2 + f3) // 2
        if not f2 < k_un < f3:
            raise RuntimeError('no sample between the 2nd and 3rd fiducial sightings')
        label, xyz = GT_SR_B[19]
        if observe(self.poses[k_un], xyz) is None:
            raise RuntimeError('the unaligned report is not in view')
        unaligned = {'kind': 'artifact', 'label': label, 'k': k_un, 'fiducial_id': None,
                     'gt_index': 19, 'true_position': xyz, 'fault': 'unaligned'}
        # 2. A label that is not a surveyed type, between the 2nd and 3rd reports.
        k_dog = (self.reports[1]['k'] + self.reports[2]['k']) // 2
        dog_xyz = tuple(float(c) for c in apply(self.poses[k_dog], FAULT_ROBOT_DOG_POINT))
        dog = {'kind': 'artifact', 'label': 'robot_dog', 'k': k_dog, 'fiducial_id': None,
               'gt_index': None, 'true_position': dog_xyz, 'fault': 'unknown_label'}
        # 3. A report 30 s after the bag's last message: the robot is parked (its pose is
        #    the last one), but no TF will ever cover that stamp.
        last = self.reports[-1]
        late = {'kind': 'artifact', 'label': last['label'], 'k': None,
                'stamp_ns': self.last_ns + FAULT_LATE_NS, 'fiducial_id': None,
                'gt_index': last['gt_index'], 'true_position': last['true_position'],
                'fault': 'no_transform'}
        if observe(self.poses[-1], late['true_position']) is None:
            raise RuntimeError('the late report is not in view from the parked pose')
        return [unaligned, dog, late]

    def _entry_pose(self, entry):
        return self.poses[entry['k']] if entry['k'] is not None else self.poses[-1]

    def _coded(self, entry):
        stamp = entry.get('stamp_ns', _stamp(entry['k']) if entry['k'] is not None else None)
        p_b, p_c, uv = observe(self._entry_pose(entry), entry['true_position'])
        return _report(entry['label'], stamp, p_b, p_c, uv, entry['kind'] != 'fiducial')

    def lines(self, faults=False):
        """(entry, CodedReport) in file order: fiducials by id, then reports in time order."""
        arts = list(self.reports)
        if faults:
            arts = sorted(arts + self.faults, key=lambda e: self._stamp_of(e))
        return [(e, self._coded(e)) for e in self.fiducials + arts]

    def _stamp_of(self, entry):
        return entry['stamp_ns'] if entry.get('stamp_ns') is not None else _stamp(entry['k'])

    # -- lengths
    def true_path_length(self):
        p = np.array([T[:3, 3] for T in self.poses])
        return float(np.sum(portable.norm(np.diff(p, axis=0), axis=-1)))

    def odom_path_length(self):
        p = np.array([tq[:3] for tq in self.odom_tq])
        return float(np.sum(portable.norm(np.diff(p, axis=0), axis=-1)))

    # -- files
    def artifacts_header(self, faults=False):
        h = ["Coded artifacts of the sample run '%s' (robot %s, DARPA SubT Tunnel Circuit, "
             "sr course, configuration B)" % (self.name, ROBOT),
             'Generated by %s (subt_scoring.sim.run), route version %d, seed %d; '
             'deterministic' % (GENERATOR, ROUTE_VERSION, self.seed),
             'Columns: ' + formats.CODED_COLUMNS,
             'Fiducial lines first (best sighting of each tag), then artifact reports in '
             'time order; points are the true surveyed positions in the true %s frame'
             % BASE_FRAME]
        if faults:
            h.append('Fault lines added: an artifact before the 3rd fiducial (unaligned), '
                     "a 'robot_dog' (unknown_label), a report 30 s after the bag ends "
                     '(no_transform)')
        return h

    def write_artifacts(self, path, faults=False):
        formats.write_coded_artifacts(path, [r for _, r in self.lines(faults)],
                                      header=self.artifacts_header(faults))

    def truth(self, files):
        """The truth document: run settings, bag facts, and per file every coded line with
        its true darpa position, T_darpa_base (true) and T_odom_base (as in the bag)."""
        entries = {}
        for filename, faults in files:
            out = []
            for number, (e, r) in enumerate(self.lines(faults), start=1):
                in_bag = e['k'] is not None
                out.append(truth_entry(number, e, r, self._entry_pose(e),
                                       self.odom[e['k']] if in_bag else None,
                                       self.odom_tq[e['k']] if in_bag else None))
            entries[filename] = out
        return {
            'generator': GENERATOR,
            'route_version': ROUTE_VERSION,
            'seed': self.seed,
            'name': self.name,
            'robot': ROBOT,
            'course': 'sr',
            'configuration': 'B',
            'ground_truth': {'artifacts': 'ground_truth/gt_sr_B.txt',
                             'fiducials': 'ground_truth/fiducials_sr.txt',
                             'gt_index': '0-based index of the data lines of gt_sr_B.txt'},
            'frames': {'darpa': DARPA_FRAME, 'map': MAP_FRAME, 'odom': ODOM_FRAME,
                       'base': BASE_FRAME, 'camera': CAMERA_FRAME},
            'camera': camera_truth(),
            'odometry_model': self.model.as_dict(),
            'start_pose': {'xy': list(START_XY), 'yaw_deg': START_YAW_DEG},
            'T_darpa_odom': _mat(self.T_darpa_odom),
            'T_map_odom_recording': _mat(recording_map_odom()),
            'bag': {'file': self.name + '.bag', 'first_stamp_ns': self.first_ns,
                    'last_stamp_ns': self.last_ns,
                    'duration_s': (self.last_ns - self.first_ns) * 1e-9,
                    'odom_rate_hz': 50, 'map_odom_rate_hz': 50 // MAP_EVERY,
                    'samples': self.n,
                    'topics': {'/tf': ['%s -> %s' % (ODOM_FRAME, BASE_FRAME),
                                       '%s -> %s (recording team; strip it)'
                                       % (MAP_FRAME, ODOM_FRAME)],
                               '/tf_static': ['%s -> %s' % (BASE_FRAME, CAMERA_FRAME)]}},
            'true_path_length_m': self.true_path_length(),
            'odom_path_length_m': self.odom_path_length(),
            'reports': entries,
        }

    def write_bag(self, path):
        with bagwriting.writing_bag(path) as bag:
            bagwriting.write_tf_static(bag, self.first_ns, [
                (BASE_FRAME, CAMERA_FRAME, tq_from_matrix(camera_transform()))])
            write_odometry_tf(bag, self.n, _stamp, self.odom_tq)

    def text_files(self):
        """(key, file name, text) of the coded artifacts, the faults variant and the truth."""
        art = self.name + '.bag.artifacts'
        faults = self.name + '_faults.bag.artifacts'
        return [('artifacts', art, formats.coded_artifacts_text(
                    [r for _, r in self.lines(False)], self.artifacts_header(False))),
                ('faults', faults, formats.coded_artifacts_text(
                    [r for _, r in self.lines(True)], self.artifacts_header(True))),
                ('truth', self.name + '.truth.json',
                 dumps(self.truth([(art, False), (faults, True)])) + '\n')]

    def write(self, out_dir, bag_only=False):
        """Write the bag (and unless bag_only the text files); returns the paths written."""
        return bagwriting.write_run(self, out_dir, bag_only)


def camera_truth():
    """The camera's intrinsics and mount, as every generated run's truth file has them."""
    return {'width': WIDTH, 'height': HEIGHT, 'fx': FX, 'fy': FY, 'cx': CX, 'cy': CY,
            'T_base_camera': _mat(camera_transform())}


def _mat(T):
    return [[float(v) for v in row] for row in np.asarray(T)]


def truth_entry(number, e, r, T_darpa_base, T_odom_base, odom_tq):
    """The truth record of coded line `number` (entry `e`, report `r`) of any generated
    run: its true darpa position and pose, and the odometry pose as written in the bag
    (`T_odom_base`/`odom_tq` None for a line whose stamp is not in the bag)."""
    text = formats.format_coded_report(r).split()
    return {
        'line': number, 'label': r.label, 'kind': e['kind'], 'fault': e.get('fault'),
        'time': formats.format_stamp(r.stamp_ns), 'stamp_ns': r.stamp_ns,
        'sample_index': e['k'], 'in_bag': e['k'] is not None, 'u': r.u, 'v': r.v,
        'point_image': [float(c) for c in text[5:8]],
        'point_report': [float(c) for c in text[9:12]],
        'fiducial_id': e['fiducial_id'], 'gt_index': e['gt_index'],
        'true_position_darpa': [float(c) for c in e['true_position']],
        'T_darpa_base': _mat(T_darpa_base),
        'T_odom_base': _mat(T_odom_base) if T_odom_base is not None else None,
        'odom_base_tq': odom_tq,
    }


def dumps(obj, indent=0):
    """JSON with lists of numbers (and lists of such lists, i.e. matrices) kept on one line."""
    pad = '  ' * indent
    if isinstance(obj, dict):
        if not obj:
            return '{}'
        items = ['%s  %s: %s' % (pad, json.dumps(k), dumps(v, indent + 1)) for k, v in obj.items()]
        return '{\n' + ',\n'.join(items) + '\n' + pad + '}'
    if isinstance(obj, (list, tuple)):
        if all(not isinstance(v, (dict, list, tuple)) for v in obj) or \
                all(isinstance(v, (list, tuple)) and
                    all(not isinstance(w, (dict, list, tuple)) for w in v) for v in obj):
            return json.dumps(obj)
        items = ['%s  %s' % (pad, dumps(v, indent + 1)) for v in obj]
        return '[\n' + ',\n'.join(items) + '\n' + pad + ']'
    return json.dumps(obj)


def generate(out_dir, name='sample_sr', seed=1, bag_only=False):
    """Make the sample run and write it to out_dir; returns (SampleRun, paths)."""
    run = SampleRun(name=name, seed=seed)
    return run, run.write(out_dir, bag_only=bag_only)
