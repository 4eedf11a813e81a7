"""Course-realistic sample runs with a SLAM-like estimate: `sr_B_loop` and `ex_B_drifts`.

Next to the original `sample_sr` (subt_scoring.sim.run, unchanged), these runs follow the
approximate drift centre-lines of `core.course` through the real SubT Tunnel Circuit
survey (configuration B): in through the entrance gate (tags seen from a few metres, the
distal tag about 30 m inside), past configuration-B artifacts (each coded from 2-8 m),
round a loop and back over places already seen. Everything comes from one seed.

The bag `<name>.bag` carries:

- `/tf`: wheel odometry `chinook/odom -> chinook/base` (50 Hz; `run.OdometryModel`:
  heading bias, scale, turn slip, noise) and the recording team's own
  `map -> chinook/odom` (10 Hz, fixed; tf_filter strips it); `/tf_static`: the camera.
- `/sim_slam/map_odom` (geometry_msgs/TransformStamped, 10 Hz, on the odometry's
  every 5th sample): a SLAM-like online estimate of `map -> chinook/odom`. Its `map` is
  the odometry's start frame; its error (a slowly turning drift of ~0.3 % of the distance,
  a small yaw drift and noise) is cut to a tenth at every loop closure (the robot back
  within a few metres of a place it passed at least 60 m of travel earlier).
  `slam_replay` puts it on /tf: it stands in for a user's SLAM node.
- `/sim_slam/path` (nav_msgs/Path, one message at the end): the posterior trajectory of
  `chinook/base` in `map` (1 Hz), with a few centimetres of smooth error.

Every coded stamp (fiducials and artifacts) is one of the SLAM samples (so also an
odometry sample): at it TF holds both transforms exactly, no interpolation.
`<name>.truth.json` has sample_sr.truth.json's schema plus, per line,
`T_map_odom_slam` and `map_odom_slam_tq` (as written in the bag), and the posterior path.
"""

import math
import os

import numpy as np

from .. import formats
from ..bags import ros1_messages
from . import bagwriting
from ..core import course, portable
from ..core.portable import matmul, mul
from . import run as base

GENERATOR = 'make_sample_run'
ROUTE_VERSION = 1

#: The SLAM estimate is published every SLAM_EVERY odometry samples (10 Hz).
SLAM_EVERY = 5
#: The posterior path has one pose every PATH_EVERY odometry samples (1 Hz).
PATH_EVERY = 50
SLAM_TOPIC = '/sim_slam/map_odom'
PATH_TOPIC = '/sim_slam/path'

LOOKAHEAD = 1.5      # m, along the current leg
SWITCH = 1.0         # m before a leg's end the next leg starts
ARRIVE = 0.3         # m, the last waypoint counts as reached
V_NOMINAL = 1.0
V_MAX_TURN = 0.6
ACCEL = 0.5
HEADING_GAIN = 1.5
HOLD_START_S = 1.0
HOLD_END_S = 2.0


class SlamModel:
    """The SLAM-like estimate's error, in the map frame, per SLAM sample.

    Between loop closures the position error grows by `drift_per_m` per metre travelled
    in a direction turning by `turn_per_m` rad per metre, plus a random walk
    (`noise_per_sqrt_m`); the yaw error by `yaw_per_m` rad per metre. At a loop closure
    both are multiplied by `closure_keep`. The posterior has `posterior_amplitude_m` of
    smooth error.
    """

    def __init__(self, drift_per_m=0.003, turn_per_m=1.0 / 150.0, noise_per_sqrt_m=0.003,
                 yaw_per_m=0.00004, closure_keep=0.1, closure_radius=3.0,
                 closure_min_travel=60.0, closure_gap=15.0, posterior_amplitude_m=0.05):
        self.drift_per_m = drift_per_m
        self.turn_per_m = turn_per_m
        self.noise_per_sqrt_m = noise_per_sqrt_m
        self.yaw_per_m = yaw_per_m
        self.closure_keep = closure_keep
        self.closure_radius = closure_radius
        self.closure_min_travel = closure_min_travel
        self.closure_gap = closure_gap
        self.posterior_amplitude_m = posterior_amplitude_m

    def as_dict(self):
        d = dict(vars(self))
        d['description'] = ('online: T_map_base_slam = (true T_map_base) with delta added to '
                            'its translation and Rz(theta) applied on the left of its '
                            'rotation; map = the odometry start frame; T_map_odom_slam = '
                            'T_map_base_slam inv(T_odom_base). Loop closure: true position '
                            'within closure_radius of one passed >= closure_min_travel m '
                            'earlier, >= closure_gap m after the last closure.')
        return d


class RunSpec:
    def __init__(self, name, course_name, description, waypoints, start_yaw_deg,
                 fiducials, gt, fiducial_plan, report_plan, odometry, seed_offset,
                 floor, t0_ns, max_minutes=20, speed=V_NOMINAL):
        self.name = name
        self.course = course_name
        self.description = description
        self.waypoints = waypoints
        self.start_yaw_deg = start_yaw_deg
        self.fiducials = fiducials
        self.gt = gt
        self.fiducial_plan = fiducial_plan
        self.report_plan = report_plan
        self.odometry = odometry
        self.seed_offset = seed_offset
        self.floor = floor
        self.t0_ns = t0_ns
        self.max_minutes = max_minutes
        self.speed = speed              # m/s on straight legs (modulated by +-10 %)


#: ground_truth/fiducials_ex.txt and gt_ex_B.txt (DARPA's survey; checked against the
#: files by test/unit/test_sample_runs.py).
FIDUCIALS_EX = {
    24: (0.6274, 1.4542, 0.6070),
    25: (0.6216, 0.2526, 2.5371),
    26: (0.6211, -1.4312, 1.1142),
    27: (29.5800, 0.9272, 1.1634),
}
GT_EX_B = (
    ('fire_extinguisher', (102.4725, 1.6599, 2.9190)),
    ('drill', (124.9583, -2.6966, 2.6640)),
    ('backpack', (155.0286, -6.2931, 2.8920)),
    ('cell_phone', (186.6733, 0.5259, 3.2610)),
    ('survivor', (245.1651, 3.0952, 3.5660)),
    ('fire_extinguisher', (313.2811, -12.7834, 3.2470)),
    ('cell_phone', (338.7930, -5.1868, 3.4660)),
    ('backpack', (282.6569, -17.7492, 2.9930)),
    ('fire_extinguisher', (153.8060, -10.8583, 2.9490)),
    ('cell_phone', (96.5399, -13.3765, 1.8600)),
    ('drill', (264.2647, 42.8206, 4.2000)),
    ('survivor', (249.2276, 66.0388, 4.0790)),
    ('drill', (224.1811, 66.2092, 4.8700)),
    ('cell_phone', (224.2354, 91.4027, 4.3570)),
    ('backpack', (269.1174, 116.7380, 4.9580)),
    ('survivor', (228.4379, 105.1600, 4.6260)),
    ('backpack', (189.4309, 116.4140, 4.4670)),
    ('fire_extinguisher', (201.3079, 103.0277, 4.7870)),
    ('drill', (206.6452, 73.6086, 4.5550)),
    ('backpack', (190.1052, 47.4403, 4.2610)),
)

#: Odometry tuned like the paper's Odometry rows: a few metres after a few hundred metres.
ODOMETRY = dict(heading_bias_rad_per_m=0.00012, scale_error=0.008, turn_scale_error=0.012,
                translation_noise=0.01, heading_noise=0.0005)

RUNS = {
    'sr_B_loop': RunSpec(
        name='sr_B_loop', course_name='sr',
        description='SR course, config B: gate, A Butt, B Butt, loop back over A Butt, out',
        waypoints=course.SR_B_LOOP, start_yaw_deg=5.0,
        fiducials=base.FIDUCIALS_SR, gt=base.GT_SR_B,
        # (tag, camera range of the coder's best sighting, last leg index)
        fiducial_plan=((5, 5.5, 0), (6, 4.3, 0), (4, 3.4, 0), (7, 4.0, 0)),
        # (label, gt index, first leg, last leg, camera range (m) at which it is coded)
        report_plan=(
            ('fire_extinguisher', 0, 0, 0, 7.5),
            ('cell_phone', 1, 1, 1, 6.0),
            ('backpack', 2, 1, 1, 6.0),
            ('survivor', 3, 1, 1, 6.5),
            ('drill', 4, 1, 1, 5.0),
            ('cell_phone', 6, 3, 3, 6.0),
            ('drill', 8, 4, 4, 6.0),
            ('drill', 15, 5, 5, 6.0),
            ('fire_extinguisher', 17, 6, 6, 6.0),
            ('fire_extinguisher', 0, 7, 7, 6.0),
            ('cell_phone', 1, 8, 8, 6.0),
            ('backpack', 2, 8, 8, 6.0),
        ),
        odometry=ODOMETRY, seed_offset=0, floor=base.floor_height,
        t0_ns=1566248111 * 1000000000 + 460000000),
    'ex_B_drifts': RunSpec(
        name='ex_B_drifts', course_name='ex',
        description='EX course, config B: gate, up Main 1, down Main 2, loop back up Main 1',
        waypoints=course.EX_B_DRIFTS, start_yaw_deg=-5.0,
        fiducials=FIDUCIALS_EX, gt=GT_EX_B,
        fiducial_plan=((25, 5.5, 0), (24, 4.3, 0), (26, 3.4, 0), (27, 4.0, 0)),
        report_plan=(
            ('fire_extinguisher', 0, 0, 0, 6.0),
            ('drill', 1, 0, 0, 6.0),
            ('cell_phone', 3, 0, 0, 6.0),
            ('survivor', 4, 0, 0, 6.5),
            ('fire_extinguisher', 5, 1, 1, 6.0),
            ('backpack', 7, 2, 2, 7.5),
            ('fire_extinguisher', 8, 2, 2, 6.0),
            ('cell_phone', 9, 2, 2, 6.0),
            ('fire_extinguisher', 0, 4, 4, 6.0),
            ('drill', 1, 4, 4, 6.0),
            ('backpack', 2, 5, 5, 6.0),
            ('fire_extinguisher', 8, 5, 5, 4.0),
        ),
        # 108, not 100, since the odometry's normal deviates are portable.standard_normal's:
        # with 100 its drift stayed under 4.4 m and no report was missed, as the run must
        odometry=ODOMETRY, seed_offset=108, floor=course.floor_height_ex,
        t0_ns=1566250803 * 1000000000 + 120000000),
}

NAMES = tuple(RUNS)


# --------------------------------------------------------------------------- motion

def simulate_route(spec):
    """True planar motion per 50 Hz sample: (x, y, yaw, leg index). A unicycle tracking
    the current leg with a look-ahead point; it turns almost in place at U-turns."""
    W = [np.array(w, dtype=float) for w in spec.waypoints]
    last_leg = len(W) - 2
    x, y = W[0]
    yaw = math.radians(spec.start_yaw_deg)
    v = 0.0
    leg = 0
    hold = int(round(HOLD_START_S / base.DT))
    states, k, arrived_at = [], 0, None
    while True:
        t = k * base.DT
        states.append((x, y, yaw, leg))
        omega = 0.0
        if arrived_at is not None:
            v = max(0.0, v - ACCEL * base.DT)
            if v == 0.0 and k - arrived_at >= int(round(HOLD_END_S / base.DT)) and \
                    k % SLAM_EVERY == 0:
                break
        elif k >= hold:
            while True:
                A, B = W[leg], W[leg + 1]
                d = B - A
                L = float(portable.norm(d))
                u = d / L
                s = float(portable.dot(np.array([x, y]) - A, u))
                if leg < last_leg and s >= L - SWITCH:
                    leg += 1
                    continue
                break
            dist_end = portable.hypot(B[0] - x, B[1] - y)
            if leg == last_leg and (dist_end < ARRIVE or s >= L):
                arrived_at = k
            else:
                target = A + u * min(L, max(0.0, s) + LOOKAHEAD)
                err = base._wrap(portable.atan2(target[1] - y, target[0] - x) - yaw)
                omega = max(-V_MAX_TURN, min(V_MAX_TURN, HEADING_GAIN * err))
                v_cmd = spec.speed * (1.0 + 0.1 * portable.sin(t / 7.0)) * max(0.0, portable.cos(err)) ** 3
                if leg == last_leg:
                    v_cmd = min(v_cmd, 0.5 * dist_end)
                v += max(-ACCEL * base.DT, min(ACCEL * base.DT, v_cmd - v))
        x += v * portable.cos(yaw + 0.5 * omega * base.DT) * base.DT
        y += v * portable.sin(yaw + 0.5 * omega * base.DT) * base.DT
        yaw = base._wrap(yaw + omega * base.DT)
        k += 1
        if k > spec.max_minutes * 60 * 50:
            raise RuntimeError('%s: the route did not finish within %d minutes'
                               % (spec.name, spec.max_minutes))
    return states


def true_poses(states, floor):
    """T_darpa_base per sample, as run.true_poses but on the given floor."""
    poses = []
    for k, (x, y, yaw, _) in enumerate(states):
        t = k * base.DT
        z, dzdx, dzdy = floor(x, y)
        c, s = portable.cos(yaw), portable.sin(yaw)
        along = dzdx * c + dzdy * s
        left = -dzdx * s + dzdy * c
        pitch = -portable.atan(along) + math.radians(0.5) * portable.sin(2 * math.pi * t / 3.7 + 0.4)
        roll = portable.atan(left) + math.radians(0.8) * portable.sin(2 * math.pi * t / 5.3 + 1.0)
        R = mul(base.rot_z(yaw), base.rot_y(pitch), base.rot_x(roll))
        poses.append(base.make_transform(R, (x, y, z)))
    return poses


# --------------------------------------------------------------------------- the SLAM

def slam_estimate(poses, T_darpa_odom, odom, model, seed):
    """Online T_map_odom per SLAM sample and the loop closures.

    Returns ({k: tq}, {k: 4x4 from tq}, [closure sample indices], {k: T_map_base_slam}).
    """
    rng = np.random.RandomState(seed + 7919)
    phi0 = rng.uniform(0.0, 2.0 * math.pi)
    yaw_sign = 1.0 if rng.uniform() < 0.5 else -1.0
    T_odom_darpa = base.invert(T_darpa_odom)
    P = np.array([T[:3, 3] for T in poses])
    s_all = np.concatenate([[0.0], np.cumsum(portable.norm(np.diff(P[:, :2], axis=0), axis=-1))])
    delta, theta = np.zeros(3), 0.0
    last_s, last_closure_s = 0.0, -math.inf
    tqs, mats, closures, est = {}, {}, [], {}
    slam_ks = list(range(0, len(poses), SLAM_EVERY))
    for k in slam_ks:
        s = float(s_all[k])
        ds = s - last_s
        last_s = s
        if ds > 0.0:
            phi = phi0 + model.turn_per_m * s
            n = portable.standard_normal(rng, 3)
            delta = delta + model.drift_per_m * ds * np.array([portable.cos(phi), portable.sin(phi), 0.1]) \
                + model.noise_per_sqrt_m * math.sqrt(ds) * np.array([n[0], n[1], 0.2 * n[2]])
            theta += yaw_sign * model.yaw_per_m * ds
        # loop closure: back near a place passed long enough ago
        if s - last_closure_s >= model.closure_gap:
            earlier = s_all[:k] <= s - model.closure_min_travel
            if np.any(earlier):
                d = portable.norm(P[:k][earlier, :2] - P[k, :2], axis=-1)
                if d.min() <= model.closure_radius:
                    delta = delta * model.closure_keep
                    theta *= model.closure_keep
                    closures.append(k)
                    last_closure_s = s
        M = matmul(T_odom_darpa, poses[k])
        E = M.copy()
        E[:3, :3] = matmul(base.rot_z(theta), M[:3, :3])
        E[:3, 3] = M[:3, 3] + delta
        est[k] = E
        tq = base.tq_from_matrix(matmul(E, base.invert(odom[k])))
        tqs[k] = tq
        mats[k] = base.matrix_from_tq(tq)
    return tqs, mats, closures, est


def posterior_path(poses, T_darpa_odom, model):
    """[(k, tq)] of the posterior T_map_base every PATH_EVERY samples (and the last one)."""
    T_odom_darpa = base.invert(T_darpa_odom)
    P = np.array([T[:3, 3] for T in poses])
    s_all = np.concatenate([[0.0], np.cumsum(portable.norm(np.diff(P[:, :2], axis=0), axis=-1))])
    ks = list(range(0, len(poses), PATH_EVERY))
    if ks[-1] != len(poses) - 1:
        ks.append(len(poses) - 1)
    a = model.posterior_amplitude_m
    out = []
    for k in ks:
        s = float(s_all[k])
        M = matmul(T_odom_darpa, poses[k])
        E = M.copy()
        E[:3, :3] = matmul(base.rot_z(0.002 * portable.sin(s / 70.0)), M[:3, :3])
        E[:3, 3] = M[:3, 3] + a * np.array([portable.sin(s / 40.0), portable.cos(s / 55.0) - 1.0,
                                            0.2 * portable.sin(s / 30.0)])
        out.append((k, base.tq_from_matrix(E)))
    return out


# --------------------------------------------------------------------------- the run

class CourseRun:
    """A course-realistic run, computed in memory; `write` puts it on disk."""

    def __init__(self, name, seed=1, odometry=None, slam=None):
        if name not in RUNS:
            raise KeyError('unknown run %r (known: %s)' % (name, ', '.join(NAMES)))
        self.name = name
        self._drive(RUNS[name], seed, odometry)
        spec = self.spec
        self.slam_model = slam or SlamModel()
        self.drifts = course.DRIFTS[spec.course]
        self.first_ns = self._stamp(0)
        self.last_ns = self._stamp(self.n - 1)
        self.slam_tq, self.slam, self.closures, self.slam_base = slam_estimate(
            self.poses, self.T_darpa_odom, self.odom, self.slam_model, seed + spec.seed_offset)
        self.path = posterior_path(self.poses, self.T_darpa_odom, self.slam_model)
        self._plan()

    def _drive(self, spec: RunSpec, seed, odometry=None, states=None):
        """The run's route (`states`, default simulated from `spec`), its true poses and
        its drifting odometry: what every generated run built on this one shares."""
        self.spec = spec
        self.seed = seed
        self.model = odometry or base.OdometryModel(**spec.odometry)
        self.states = simulate_route(spec) if states is None else states
        self.poses = true_poses(self.states, spec.floor)
        self.n = len(self.poses)
        self.odom_tq, self.odom = base.integrate_odometry(self.poses, self.model,
                                                          seed + spec.seed_offset)
        self.T_darpa_odom = self.poses[0]

    def _route_truth(self):
        """The truth file's route entries every run built on this one has."""
        return {
            'course_geometry': {'module': 'subt_scoring.core.course', 'approximate': True,
                                'drifts': [d.as_dict() for d in self.drifts],
                                'route_waypoints': [list(w) for w in self.spec.waypoints]},
            'start_pose': {'xy': list(self.spec.waypoints[0]),
                           'yaw_deg': self.spec.start_yaw_deg},
            'T_darpa_odom': base._mat(self.T_darpa_odom),
            'T_map_odom_recording': base._mat(base.recording_map_odom()),
        }

    def _stamp(self, k):
        return self.spec.t0_ns + k * base.DT_NS

    def _find(self, p, rng_m, first_k, leg_min, leg_max):
        """First SLAM sample >= first_k on a leg in [leg_min, leg_max] where p is within
        rng_m of the camera (and >= 2 m) and inside the image with a 10 px margin."""
        cam = base.camera_transform()
        k0 = first_k + (-first_k) % SLAM_EVERY
        for k in range(k0, self.n, SLAM_EVERY):
            leg = self.states[k][3]
            if leg < leg_min:
                continue
            if leg > leg_max:
                break
            r = portable.norm(base.apply(matmul(self.poses[k], cam), (0.0, 0.0, 0.0)) - np.asarray(p))
            if r > rng_m or r < 2.0:
                continue
            seen = base.observe(self.poses[k], p)
            if seen is None:
                continue
            u, v = seen[2]
            if 10.0 <= u < base.WIDTH - 10.0 and 10.0 <= v < base.HEIGHT - 10.0:
                return k
        raise RuntimeError('%s: no sighting of %s within %.1f m on legs %d-%d after sample %d'
                           % (self.name, p, rng_m, leg_min, leg_max, first_k))

    def _plan(self):
        fid = []
        for tag, rng_m, leg_max in self.spec.fiducial_plan:
            p = self.spec.fiducials[tag]
            k = self._find(p, rng_m, 0, 0, leg_max)
            fid.append({'kind': 'fiducial', 'label': 'fiducial_%d' % tag, 'k': k,
                        'fiducial_id': tag, 'gt_index': None, 'true_position': p,
                        'fault': None})
        self.fiducials = sorted(fid, key=lambda e: e['fiducial_id'])
        self.fiducials_by_time = sorted(fid, key=lambda e: e['k'])
        reports, k = [], 0
        for label, gt_index, leg_min, leg_max, rng_m in self.spec.report_plan:
            gt_label, xyz = self.spec.gt[gt_index]
            assert gt_label == label, (label, gt_label)
            k = self._find(xyz, rng_m, k + 1, leg_min, leg_max)
            reports.append({'kind': 'artifact', 'label': label, 'k': k, 'fiducial_id': None,
                            'gt_index': gt_index, 'true_position': xyz, 'fault': None})
        self.reports = reports

    def _coded(self, e):
        p_b, p_c, uv = base.observe(self.poses[e['k']], e['true_position'])
        return base._report(e['label'], self._stamp(e['k']), p_b, p_c, uv,
                            e['kind'] != 'fiducial')

    def lines(self):
        return [(e, self._coded(e)) for e in self.fiducials + self.reports]

    def true_path_length(self):
        p = np.array([T[:3, 3] for T in self.poses])
        return float(np.sum(portable.norm(np.diff(p, axis=0), axis=-1)))

    def odom_path_length(self):
        p = np.array([tq[:3] for tq in self.odom_tq])
        return float(np.sum(portable.norm(np.diff(p, axis=0), axis=-1)))

    def duration_s(self):
        return (self.last_ns - self.first_ns) * 1e-9

    # -- files
    def artifacts_header(self):
        return ["Coded artifacts of the sample run '%s' (robot %s, DARPA SubT Tunnel Circuit, "
                "%s course, configuration B): %s" % (self.name, base.ROBOT, self.spec.course,
                                                     self.spec.description),
                'Generated by %s --run %s (subt_scoring.sim.runs), route version %d, seed %d; '
                'deterministic' % (GENERATOR, self.name, ROUTE_VERSION, self.seed),
                'Columns: ' + formats.CODED_COLUMNS,
                'Fiducial lines first (best sighting of each tag), then artifact reports in '
                'time order; points are the true surveyed positions in the true %s frame'
                % base.BASE_FRAME]

    def write_artifacts(self, path):
        formats.write_coded_artifacts(path, [r for _, r in self.lines()],
                                      header=self.artifacts_header())

    def truth(self, filename):
        out = []
        for number, (e, r) in enumerate(self.lines(), start=1):
            k = e['k']
            entry = base.truth_entry(number, e, r, self.poses[k], self.odom[k], self.odom_tq[k])
            entry.update({
                'T_map_odom_slam': base._mat(self.slam[k]),
                'map_odom_slam_tq': self.slam_tq[k],
            })
            out.append(entry)
        gt_file = 'ground_truth/gt_%s_B.txt' % self.spec.course
        return {
            'generator': GENERATOR, 'route_version': ROUTE_VERSION, 'seed': self.seed,
            'name': self.name, 'robot': base.ROBOT, 'course': self.spec.course,
            'configuration': 'B', 'description': self.spec.description,
            'ground_truth': {'artifacts': gt_file,
                             'fiducials': 'ground_truth/fiducials_%s.txt' % self.spec.course,
                             'gt_index': '0-based index of the data lines of ' +
                                         os.path.basename(gt_file)},
            'frames': {'darpa': base.DARPA_FRAME, 'map': base.MAP_FRAME,
                       'odom': base.ODOM_FRAME, 'base': base.BASE_FRAME,
                       'camera': base.CAMERA_FRAME},
            'camera': base.camera_truth(),
            'odometry_model': self.model.as_dict(),
            'slam_model': self.slam_model.as_dict(),
            **self._route_truth(),
            'bag': {'file': self.name + '.bag', 'first_stamp_ns': self.first_ns,
                    'last_stamp_ns': self.last_ns, 'duration_s': self.duration_s(),
                    'odom_rate_hz': 50, 'map_odom_rate_hz': 50 // base.MAP_EVERY,
                    'slam_rate_hz': 50 // SLAM_EVERY, 'samples': self.n,
                    'topics': {'/tf': ['%s -> %s' % (base.ODOM_FRAME, base.BASE_FRAME),
                                       '%s -> %s (recording team; strip it)'
                                       % (base.MAP_FRAME, base.ODOM_FRAME)],
                               '/tf_static': ['%s -> %s' % (base.BASE_FRAME,
                                                            base.CAMERA_FRAME)],
                               SLAM_TOPIC: 'geometry_msgs/TransformStamped %s -> %s, '
                                           'online SLAM-like estimate'
                                           % (base.MAP_FRAME, base.ODOM_FRAME),
                               PATH_TOPIC: 'nav_msgs/Path in %s of %s, posterior, one '
                                           'message at the end' % (base.MAP_FRAME,
                                                                   base.BASE_FRAME)}},
            'true_path_length_m': self.true_path_length(),
            'odom_path_length_m': self.odom_path_length(),
            'slam_loop_closures': [{'sample_index': k, 'stamp_ns': self._stamp(k)}
                                   for k in self.closures],
            'posterior_path': {'frame': base.MAP_FRAME, 'child': base.BASE_FRAME,
                               'stamp_ns': self.last_ns,
                               'poses': [{'stamp_ns': self._stamp(k), 'tq': tq}
                                         for k, tq in self.path]},
            'reports': {filename: out},
        }

    def write_bag(self, path):
        with bagwriting.writing_bag(path) as bag:
            bagwriting.write_tf_static(bag, self.first_ns, [
                (base.BASE_FRAME, base.CAMERA_FRAME, base.tq_from_matrix(base.camera_transform()))])

            def slam_estimate(k, stamp):
                if k % SLAM_EVERY == 0:
                    bag.write(SLAM_TOPIC, bagwriting.tstamped(stamp, base.MAP_FRAME,
                                                              base.ODOM_FRAME, self.slam_tq[k]), stamp)
            base.write_odometry_tf(bag, self.n, self._stamp, self.odom_tq, slam_estimate)
            bag.write(PATH_TOPIC, ros1_messages.path(
                self.last_ns, base.MAP_FRAME, [(self._stamp(k), tq) for k, tq in self.path]),
                self.last_ns)

    def text_files(self):
        """(key, file name, text) of the coded artifacts and the truth."""
        art = self.name + '.bag.artifacts'
        return [('artifacts', art, formats.coded_artifacts_text(
                    [r for _, r in self.lines()], self.artifacts_header())),
                ('truth', self.name + '.truth.json', base.dumps(self.truth(art)) + '\n')]

    def write(self, out_dir, bag_only=False):
        """Write the bag (and unless bag_only the text files); returns the paths written."""
        return bagwriting.write_run(self, out_dir, bag_only)


def generate(out_dir, name, seed=1, bag_only=False):
    """Make the named run and write it to out_dir; returns (CourseRun, paths)."""
    r = CourseRun(name, seed=seed)
    return r, r.write(out_dir, bag_only=bag_only)
