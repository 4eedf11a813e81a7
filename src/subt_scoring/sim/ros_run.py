"""`ros_robot`: a run whose TF is shaped like a ROS robot's, not like SubT's.

A robot with the frames of a ROS navigation stack (REP 105, a TurtleBot-like tree),
unprefixed: `map -> odom -> base_footprint -> base_link -> camera_link ->
camera_optical_frame`. It drives into the SR course (configuration B) through the gate,
up the entrance drift past the fire extinguisher at the A Butt junction and right into
A Butt, where it parks with the cell phone ahead. The route, true poses, odometry and
localization are `sim.runs`'s; the coding is `sim.run`'s. What is different is what real
recorders of real robots write, each of it something the scorer must take:

- the frames: `odom` and `base_link`, not `<robot>/odom` and `<robot>/base`;
- the bag's own localization `map -> odom` (10 Hz, `runs.slam_estimate`: drift cut at
  loop closures), the system under test for `bag_map:=true` / `--slam-bag`, to be
  stripped with `odom_only`;
- repeated TF: every `odom -> base_footprint` sample is written twice with the same
  stamp (a node on sim time publishing twice per clock step): tf2 would warn twice per
  sample; the scorer counts them (`tf_repeated`);
- stamps with nanoseconds, through `Time.from_sec` (as a rospy node stamps them), while
  the coded-artifacts file keeps microseconds (`%.6f`): a line is up to 0.5 us off its
  TF sample. The first fiducial is coded at the first TF sample with the file's time
  0.3 us before it, the last report at the last TF sample with the file's time 0.3 us
  after it: both ends of the edge rule;
- the reports coded in the optical frame (`report_frame` is `camera_optical_frame`).

`ros_robot.truth.json` has sample_sr.truth.json's line schema (`T_odom_base` is
`base_footprint` in `odom`, `point_report` is in the optical frame) plus per line
`T_map_odom_slam` (the bag's localization at the line's sample), and `T_base_report`
(the optical frame in `base_footprint`), `tf_repeated` and the frames at the top.
"""

import numpy as np

from .. import formats
from . import bagwriting
from ..core import course
from . import run as base
from . import runs

NAME = 'ros_robot'
GENERATOR = 'make_sample_run'
ROUTE_VERSION = 1

FRAMES = {'map': 'map', 'odom': 'odom', 'footprint': 'base_footprint', 'base': 'base_link',
          'camera_link': 'camera_link', 'camera': 'camera_optical_frame'}
#: The static mounts: base_footprint -> base_link -> camera_link -> camera_optical_frame,
#: whose product is `run.camera_transform()` (the coding's camera in the body frame).
T_FOOTPRINT_BASE = base.make_transform(np.eye(3), (0.0, 0.0, 0.1))
T_BASE_CAMERA_LINK = base.make_transform(np.eye(3), (0.2, 0.0, 0.4))
T_CAMERA_LINK_OPTICAL = base.make_transform(base.CAMERA_R, (0.0, 0.0, 0.0))

#: Sim time at the first sample (s), and the nanoseconds the stamps carry past the
#: 50 Hz grid: random in [0, 1000) ns, except at the first sample (300 ns: the file's
#: %.6f rounds it down, 0.3 us before the TF sample) and the last (700 ns: rounded up)
T0_NS = 1200 * 1000000000
FIRST_EXTRA_NS = 300
LAST_EXTRA_NS = 700

SPEC = runs.RunSpec(
    name=NAME, course_name='sr',
    description='ROS frames: gate, entrance drift to A Butt, right into A Butt, parks '
                'facing the cell phone',
    waypoints=((-10.0, 0.6), (92.4, 0.0), (92.4, -16.5)), start_yaw_deg=2.0,
    fiducials=base.FIDUCIALS_SR, gt=base.GT_SR_B,
    # tag 5 from the start pose (about 10.6 m), then 6, 4 and the distal tag 7
    fiducial_plan=((5, 11.5, 0), (6, 4.3, 0), (4, 3.4, 0), (7, 4.0, 0)),
    report_plan=(('fire_extinguisher', 0, 0, 0, 7.5),),
    odometry=runs.ODOMETRY, seed_offset=500, floor=base.floor_height,
    t0_ns=T0_NS, max_minutes=5)
#: the report coded at the last sample: the cell phone ahead of the parked robot
LAST_REPORT = ('cell_phone', 1)


class RosRobotRun(runs.CourseRun):
    """The run in memory (`runs.CourseRun`'s route, odometry, localization and coding
    with ROS frames and real-robot stamps); `write` puts it on disk."""

    def __init__(self, seed=1):   # pylint: disable=super-init-not-called
        self.name = NAME
        self._drive(SPEC, seed)
        spec = self.spec
        self.slam_model = runs.SlamModel()
        self.drifts = course.SR_DRIFTS
        extra = np.random.RandomState(seed + spec.seed_offset).randint(0, 1000, self.n)
        extra[0], extra[-1] = FIRST_EXTRA_NS, LAST_EXTRA_NS
        self.extra_ns = [int(e) for e in extra]
        self.first_ns = self.tf_stamp_ns(0)
        self.last_ns = self.tf_stamp_ns(self.n - 1)
        self.slam_tq, self.slam, self.closures, self.slam_base = runs.slam_estimate(
            self.poses, self.T_darpa_odom, self.odom, self.slam_model, seed + spec.seed_offset)
        self._plan()
        k_last = self.n - 1
        label, gt_index = LAST_REPORT
        if base.observe(self.poses[k_last], spec.gt[gt_index][1]) is None:
            raise RuntimeError('%s: the %s is not in view from the parked pose' % (NAME, label))
        self.reports.append({'kind': 'artifact', 'label': label, 'k': k_last,
                             'fiducial_id': None, 'gt_index': gt_index,
                             'true_position': spec.gt[gt_index][1], 'fault': None})
        if self.fiducials_by_time[0]['k'] != 0:
            raise RuntimeError('%s: the first fiducial is not seen from the start' % NAME)

    # -- stamps
    def _exact_ns(self, k):
        return T0_NS + k * base.DT_NS + self.extra_ns[k]

    def tf_stamp_ns(self, k):
        """The TF stamp of sample k: the robot's time through `Time.from_sec` (a rospy
        node's stamp), so nanoseconds as a double carries them: genpy's from_sec, whole
        seconds by int(), the rest times 1e9 by int()."""
        t = self._exact_ns(k) / 1e9
        secs = int(t)
        return secs * 1000000000 + int((t - secs) * 1000000000)

    def _stamp(self, k):
        """The coded-artifacts file's time of sample k: the robot's time to the
        microsecond, as `%.6f` writes it."""
        return (self._exact_ns(k) + 500) // 1000 * 1000

    # -- coding
    def _coded(self, e):
        _, p_c, uv = base.observe(self.poses[e['k']], e['true_position'])
        integer = e['kind'] != 'fiducial'
        u, v = (float(round(uv[0])), float(round(uv[1]))) if integer else \
            (round(float(uv[0]), 6), round(float(uv[1]), 6))
        p = tuple(float(c) for c in p_c)
        return formats.CodedReport(e['label'], self._stamp(e['k']), u, v, FRAMES['camera'], p,
                                   FRAMES['camera'], p)

    def artifacts_header(self):
        return ["Coded artifacts of the sample run '%s' (a ROS robot's frames, DARPA SubT "
                "Tunnel Circuit, sr course, configuration B): %s" % (NAME, SPEC.description),
                'Generated by %s --run %s (subt_scoring.sim.ros_run), route version %d, seed '
                '%d; deterministic' % (GENERATOR, NAME, ROUTE_VERSION, self.seed),
                'Columns: ' + formats.CODED_COLUMNS,
                'Fiducial lines first (best sighting of each tag), then artifact reports in '
                'time order; points are the true surveyed positions in the true %s frame'
                % FRAMES['camera']]

    def repeated(self):
        """{"parent -> child": repeated samples} as the bag carries them."""
        return {'%s -> %s' % (FRAMES['odom'], FRAMES['footprint']): self.n}

    def truth(self, filename):
        out = []
        for number, (e, r) in enumerate(self.lines(), start=1):
            k = e['k']
            entry = base.truth_entry(number, e, r, self.poses[k], self.odom[k], self.odom_tq[k])
            entry.update({'T_map_odom_slam': base._mat(self.slam[k]),
                          'map_odom_slam_tq': self.slam_tq[k],
                          'tf_stamp_ns': self.tf_stamp_ns(k)})
            out.append(entry)
        return {
            'generator': GENERATOR, 'route_version': ROUTE_VERSION, 'seed': self.seed,
            'name': self.name, 'robot': None, 'course': 'sr', 'configuration': 'B',
            'description': SPEC.description,
            'ground_truth': {'artifacts': 'ground_truth/gt_sr_B.txt',
                             'fiducials': 'ground_truth/fiducials_sr.txt',
                             'gt_index': '0-based index of the data lines of gt_sr_B.txt'},
            'frames': dict(FRAMES, darpa=base.DARPA_FRAME),
            'T_base_report': base._mat(base.camera_transform()),
            'odometry_model': self.model.as_dict(),
            'slam_model': self.slam_model.as_dict(),
            'T_darpa_odom': base._mat(self.T_darpa_odom),
            'bag': {'file': self.name + '.bag', 'first_stamp_ns': self.first_ns,
                    'last_stamp_ns': self.last_ns,
                    'duration_s': (self.last_ns - self.first_ns) * 1e-9,
                    'odom_rate_hz': 50, 'map_odom_rate_hz': 50 // runs.SLAM_EVERY,
                    'samples': self.n,
                    'topics': {'/tf': ['odom -> base_footprint (every sample twice)',
                                       'map -> odom (the bag\'s own localization)'],
                               '/tf_static': ['base_footprint -> base_link',
                                              'base_link -> camera_link',
                                              'camera_link -> camera_optical_frame']}},
            'tf_repeated': self.repeated(),
            'true_path_length_m': self.true_path_length(),
            'odom_path_length_m': self.odom_path_length(),
            'reports': {filename: out},
        }

    def write_bag(self, path, **options):
        f = FRAMES
        with bagwriting.writing_bag(path, **options) as bag:
            bagwriting.write_tf_static(bag, self.first_ns, [
                (f['footprint'], f['base'], base.tq_from_matrix(T_FOOTPRINT_BASE)),
                (f['base'], f['camera_link'], base.tq_from_matrix(T_BASE_CAMERA_LINK)),
                (f['camera_link'], f['camera'], base.tq_from_matrix(T_CAMERA_LINK_OPTICAL))])
            for k in range(self.n):
                stamp = self.tf_stamp_ns(k)
                odom = bagwriting.tf_message(stamp, f['odom'], f['footprint'], self.odom_tq[k])
                bag.write('/tf', odom, stamp)
                bag.write('/tf', odom, stamp)  # the same stamp again
                if k % runs.SLAM_EVERY == 0:
                    bag.write('/tf', bagwriting.tf_message(stamp, f['map'], f['odom'],
                                                           self.slam_tq[k]), stamp)

    def write(self, out_dir, bag_only=False, **bag_options):
        """Write the bag (and unless bag_only the text files); returns the paths written."""
        return bagwriting.write_run(self, out_dir, bag_only, **bag_options)


def generate(out_dir, seed=1, bag_only=False):
    """Make the run and write it to out_dir; returns (RosRobotRun, paths)."""
    run = RosRobotRun(seed=seed)
    return run, run.write(out_dir, bag_only=bag_only)
