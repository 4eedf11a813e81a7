"""`sr_team`: two robots in one run of the SR course, for scoring a team.

`chinook` and `husky` enter the SR course (configuration B) one after the other through
the gate: both see the gate's tags 5, 6, 4 from 3-6 m and the distal tag 7 from 4 m
near the start, each with its own camera. `chinook` drives up the entrance drift to the
A Butt junction (fire extinguisher (90.5, 3.8)) and right down A Butt past the cell
phone (94.7, -23.3) and the backpack (89.9, -65.8). `husky` waits 20 s at the portal,
follows up the entrance drift past the same fire extinguisher, turns left up A Butt to
Entry 2 and west along it to the cell phone (55.6, 15.9). So the fire extinguisher is
reported by both robots: the team finds it once.

Each robot has its own frames and its own odometry, drifting independently (its own
`run.OdometryModel` and seed): `<robot>/odom -> <robot>/base` (50 Hz, on one common
grid of stamps), `<robot>/odom` being the robot's start pose. The bag `sr_team.bag`:

- `/tf`: both robots' wheel odometry, and each recording team's own
  `<robot>/map -> <robot>/odom` (10 Hz, fixed, different for each robot; tf_filter
  strips them, the user's SLAM supplies its own);
- `/tf_static` (latched): both cameras `<robot>/base -> <robot>/multisense/left_camera_optical_frame`.

Text files: `sr_team.chinook.artifacts` and `sr_team.husky.artifacts` (each robot's
coded fiducials and reports, in its own base frame, at stamps that are odometry
samples), and `sr_team.truth.json`: per robot its settings and, per file, every coded
line with its true darpa position, true `T_darpa_base` and the `T_odom_base` written in
the bag (sample_sr.truth.json's line schema). The route, true poses, odometry and the
coding are `sim.runs`'s and `sim.run`'s; only the second robot is new.
"""

import math

from .. import formats
from . import bagwriting
from ..core import course
from . import run as base
from . import runs

NAME = 'sr_team'
GENERATOR = 'make_team_run'
ROUTE_VERSION = 1
ROBOTS = ('chinook', 'husky')
T0_NS = 1566251000 * 1000000000 + 100000000

#: husky waits this long at the portal before it drives (s), so it follows chinook
HUSKY_DELAY_S = 20.0

#: chinook's odometry is the course runs' (a few metres after a few hundred metres);
#: husky's drifts ten times faster in heading and slips 8 % in turns (a skid-steer on
#: rock): it still places the fire extinguisher within 5 m (so the team sees one artifact
#: reported twice) but misses its cell phone after the two turns
ODOMETRY = {
    'chinook': dict(runs.ODOMETRY),
    'husky': dict(heading_bias_rad_per_m=0.0012, scale_error=0.01, turn_scale_error=0.08,
                  translation_noise=0.01, heading_noise=0.0006),
}

#: each recording team's own <robot>/map -> <robot>/odom (any transform: it is stripped)
RECORDING_MAP_ODOM = {
    'chinook': {'yaw_deg': 30.0, 'xyz': (12.0, -4.0, 0.3)},
    'husky': {'yaw_deg': -75.0, 'xyz': (-3.0, 20.0, -0.5)},
}

FIDUCIAL_PLAN = ((5, 5.5, 0), (6, 4.3, 0), (4, 3.4, 0), (7, 4.0, 0))

SPECS = {
    'chinook': runs.RunSpec(
        name='chinook', course_name='sr',
        description='gate, entrance drift to A Butt, right down A Butt',
        waypoints=((-6.0, 0.0), (92.4, 0.0), (92.4, -72.0)), start_yaw_deg=2.0,
        fiducials=base.FIDUCIALS_SR, gt=base.GT_SR_B, fiducial_plan=FIDUCIAL_PLAN,
        # (label, gt index, first leg, last leg, camera range (m) at which it is coded)
        report_plan=(('fire_extinguisher', 0, 0, 0, 7.5),
                     ('cell_phone', 1, 1, 1, 6.0),
                     ('backpack', 2, 1, 1, 6.0)),
        odometry=ODOMETRY['chinook'], seed_offset=300, floor=base.floor_height,
        t0_ns=T0_NS, max_minutes=6),
    'husky': runs.RunSpec(
        name='husky', course_name='sr',
        description='gate, entrance drift to A Butt, left up A Butt, west along Entry 2',
        waypoints=((-12.0, 0.0), (92.4, 0.0), (92.4, 15.5), (45.0, 15.5)), start_yaw_deg=-2.0,
        fiducials=base.FIDUCIALS_SR, gt=base.GT_SR_B, fiducial_plan=FIDUCIAL_PLAN,
        report_plan=(('fire_extinguisher', 0, 0, 0, 7.5),
                     ('cell_phone', 19, 2, 3, 6.0)),
        odometry=ODOMETRY['husky'], seed_offset=400, floor=base.floor_height,
        t0_ns=T0_NS, max_minutes=6),
}


def frames(robot):
    """The robot's frames: map (its SLAM's), odom, base, camera."""
    return {'map': robot + '/map', 'odom': robot + '/odom', 'base': robot + '/base',
            'camera': robot + '/multisense/left_camera_optical_frame'}


def recording_map_odom(robot):
    c = RECORDING_MAP_ODOM[robot]
    return base.make_transform(base.rot_z(math.radians(c['yaw_deg'])), c['xyz'])


class TeamRobot(runs.CourseRun):
    """One robot of the team run: its states on the common grid, poses, odometry and
    coded lines (`runs.CourseRun`'s planning, with this robot's frames)."""

    def __init__(self, robot, states, seed):   # pylint: disable=super-init-not-called
        self.robot = robot
        self.name = NAME + '.' + robot
        self.frames = frames(robot)
        self._drive(SPECS[robot], seed, states=states)
        self.drifts = course.SR_DRIFTS
        self.first_ns = self._stamp(0)
        self.last_ns = self._stamp(self.n - 1)
        self._plan()

    def _coded(self, e):
        p_b, p_c, uv = base.observe(self.poses[e['k']], e['true_position'])
        integer = e['kind'] != 'fiducial'
        u, v = (float(round(uv[0])), float(round(uv[1]))) if integer else \
            (round(float(uv[0]), 6), round(float(uv[1]), 6))
        return formats.CodedReport(e['label'], self._stamp(e['k']), u, v, self.frames['camera'],
                                   tuple(float(c) for c in p_c), self.frames['base'],
                                   tuple(float(c) for c in p_b))

    def artifacts_filename(self):
        return '%s.%s.artifacts' % (NAME, self.robot)

    def artifacts_header(self):
        return ["Coded artifacts of robot %s in the two-robot run '%s' (DARPA SubT Tunnel "
                "Circuit, sr course, configuration B): %s" % (self.robot, NAME,
                                                             self.spec.description),
                'Generated by %s (subt_scoring.sim.team_run), route version %d, seed %d; '
                'deterministic' % (GENERATOR, ROUTE_VERSION, self.seed),
                'Columns: ' + formats.CODED_COLUMNS,
                'Fiducial lines first (best sighting of each tag), then artifact reports in '
                'time order; points are the true surveyed positions in the true %s frame'
                % self.frames['base']]

    def truth_lines(self):
        out = []
        for number, (e, r) in enumerate(self.lines(), start=1):
            k = e['k']
            out.append(base.truth_entry(number, e, r, self.poses[k], self.odom[k],
                                        self.odom_tq[k]))
        return out

    def truth_settings(self):
        return {'frames': self.frames, 'description': self.spec.description,
                'artifacts': self.artifacts_filename(),
                'odometry_model': self.model.as_dict(),
                'odometry_seed': self.seed + self.spec.seed_offset,
                'route_waypoints': [list(w) for w in self.spec.waypoints],
                'start_pose': {'xy': list(self.spec.waypoints[0]),
                               'yaw_deg': self.spec.start_yaw_deg},
                'T_darpa_odom': base._mat(self.T_darpa_odom),
                'T_map_odom_recording': base._mat(recording_map_odom(self.robot)),
                'T_base_camera': base._mat(base.camera_transform()),
                'true_path_length_m': self.true_path_length(),
                'odom_path_length_m': self.odom_path_length()}


def _team_states():
    """Both robots' true planar states on one grid of stamps: husky held at its start
    for HUSKY_DELAY_S, and the one that finishes first held parked until the other is."""
    states = {r: runs.simulate_route(SPECS[r]) for r in ROBOTS}
    delay = int(round(HUSKY_DELAY_S / base.DT))
    delay -= delay % runs.SLAM_EVERY
    states['husky'] = [states['husky'][0]] * delay + states['husky']
    n = max(len(s) for s in states.values())
    return {r: s + [s[-1]] * (n - len(s)) for r, s in states.items()}


class TeamRun:
    """The two-robot run in memory; `write` puts the bag and the text files on disk."""

    def __init__(self, seed=1):
        self.name = NAME
        self.seed = seed
        states = _team_states()
        self.robots = [TeamRobot(r, states[r], seed) for r in ROBOTS]
        self.n = self.robots[0].n
        self.first_ns = self.robots[0].first_ns
        self.last_ns = self.robots[0].last_ns
        self.reports = [e for r in self.robots for e in r.reports]
        self.fiducials = [e for r in self.robots for e in r.fiducials]

    def robot(self, name):
        return next(r for r in self.robots if r.robot == name)

    def duration_s(self):
        return (self.last_ns - self.first_ns) * 1e-9

    def true_path_length(self):
        return sum(r.true_path_length() for r in self.robots)

    def shared_artifacts(self):
        """gt indices reported by more than one robot, with who reported them."""
        by_gt = {}
        for r in self.robots:
            for e in r.reports:
                by_gt.setdefault(e['gt_index'], []).append(r.robot)
        return {gi: who for gi, who in sorted(by_gt.items()) if len(set(who)) > 1}

    def truth(self):
        return {
            'generator': GENERATOR, 'route_version': ROUTE_VERSION, 'seed': self.seed,
            'name': self.name, 'robots': list(ROBOTS), 'course': 'sr', 'configuration': 'B',
            'ground_truth': {'artifacts': 'ground_truth/gt_sr_B.txt',
                             'fiducials': 'ground_truth/fiducials_sr.txt',
                             'gt_index': '0-based index of the data lines of gt_sr_B.txt'},
            'darpa_frame': base.DARPA_FRAME,
            'camera': {'width': base.WIDTH, 'height': base.HEIGHT, 'fx': base.FX,
                       'fy': base.FY, 'cx': base.CX, 'cy': base.CY},
            'husky_delay_s': HUSKY_DELAY_S,
            'robot': {r.robot: r.truth_settings() for r in self.robots},
            'shared_artifacts': {str(gi): who for gi, who in self.shared_artifacts().items()},
            'bag': {'file': self.name + '.bag', 'first_stamp_ns': self.first_ns,
                    'last_stamp_ns': self.last_ns, 'duration_s': self.duration_s(),
                    'odom_rate_hz': 50, 'map_odom_rate_hz': 50 // base.MAP_EVERY,
                    'samples': self.n,
                    'topics': {'/tf': ['<robot>/odom -> <robot>/base',
                                       '<robot>/map -> <robot>/odom (recording team; strip it)'],
                               '/tf_static': ['<robot>/base -> <robot>/multisense/'
                                              'left_camera_optical_frame']}},
            'reports': {r.artifacts_filename(): r.truth_lines() for r in self.robots},
        }

    def write_bag(self, path):
        static = [(r.frames['base'], r.frames['camera'],
                   base.tq_from_matrix(base.camera_transform())) for r in self.robots]
        map_tq = {r.robot: base.tq_from_matrix(recording_map_odom(r.robot)) for r in self.robots}
        with bagwriting.writing_bag(path) as bag:
            bagwriting.write_tf_static(bag, self.first_ns, static)
            for k in range(self.n):
                for r in self.robots:
                    stamp = r._stamp(k)
                    f = r.frames
                    bag.write('/tf', bagwriting.tf_message(stamp, f['odom'], f['base'],
                                                           r.odom_tq[k]), stamp)
                    if k % base.MAP_EVERY == 0:
                        bag.write('/tf', bagwriting.tf_message(stamp, f['map'], f['odom'],
                                                               map_tq[r.robot]), stamp)

    def text_files(self):
        """(key, file name, text): each robot's coded artifacts, and the truth."""
        out = [(r.robot, r.artifacts_filename(), formats.coded_artifacts_text(
                   [c for _, c in r.lines()], r.artifacts_header())) for r in self.robots]
        return out + [('truth', self.name + '.truth.json', base.dumps(self.truth()) + '\n')]

    def write(self, out_dir, bag_only=False):
        """Write the bag (and unless bag_only the text files); returns the paths written."""
        return bagwriting.write_run(self, out_dir, bag_only)


def generate(out_dir, seed=1, bag_only=False):
    """Make the two-robot run and write it to out_dir; returns (TeamRun, paths)."""
    run = TeamRun(seed=seed)
    return run, run.write(out_dir, bag_only=bag_only)

