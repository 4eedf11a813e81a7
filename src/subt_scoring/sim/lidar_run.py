"""LiDAR runs with a simulated Ouster, for scoring real LiDAR odometry and SLAM.

`sr_lidar` (odometry):
About two minutes in the SR course, configuration B: in through the gate (tags 5, 6, 4
from 3-6 m, the distal tag 7 from 4 m), up the entrance drift to the A Butt junction
(fire extinguisher (90.5, 3.8)) and right into A Butt past the cell phone
(94.7, -23.3). The route, true poses, odometry integration and the coding of fiducials
and reports are `sim.runs`'s (`simulate_route`, `true_poses`, `CourseRun._plan`); what
is new is the LiDAR (`sim.lidar`, cast against `sim.tunnel.sr_tunnel`) and a wheel
odometry made deliberately poor (SLIPPY_ODOMETRY: 2 mrad/m heading bias, 3 % scale,
5 % turn slip), so that LiDAR odometry clearly beats it.

`sr_lidar_loop` (`--run sr_lidar_loop`, loop closure): the same start and odometry, then
round the smallest loop of the SR drifts from the A Butt junction: down A Butt past the
cell phone, through the cross-cut at y = -31 to B Butt, up B Butt past the drill, back
along the entry's continuation past the fire extinguisher (105.8, -5.9) to the junction
(the loop closes: the fire extinguisher (90.5, 3.8) is reported again) and down A Butt
once more (the cell phone again), far enough that a SLAM splitting its map into 20 m
pieces finishes the piece that holds the revisit. 1.5 m/s on the straight legs (1.0 in
sr_lidar) keeps the bag small. Its truth adds the true path (`true_path`, 1 Hz), against
which a SLAM's causal and final trajectories are measured.

The bag `sr_lidar.bag`: `/chinook/ouster/points` (sensor_msgs/PointCloud2, 10 Hz, on the
odometry's every 5th sample, cast from the true pose at that stamp), `/tf` (wheel
odometry `chinook/odom -> chinook/base`, 50 Hz, and the recording team's fixed
`map -> chinook/odom`, 10 Hz), `/tf_static` (camera and ouster mounts).
`sr_lidar.bag.artifacts` and `sr_lidar.truth.json` (sample_sr.truth.json's schema, plus
the LiDAR and tunnel parameters) are committed.
"""

import multiprocessing
import time

import numpy as np

from .. import formats
from . import bagwriting
from ..core import course, portable
from . import lidar as lidar_mod
from . import run as base
from . import runs
from . import tunnel as tunnel_mod

NAME = 'sr_lidar'
GENERATOR = 'make_lidar_run'
ROUTE_VERSION = 1
CLOUD_EVERY = runs.SLAM_EVERY          # 10 Hz on the 50 Hz odometry grid
#: the true path in the loop run's truth: one pose a second
TRUE_PATH_EVERY = runs.PATH_EVERY

#: in through the gate, up the entrance drift to A Butt, right into A Butt
SR_LIDAR_ROUTE = ((-6.0, 0.0), (92.4, 0.0), (92.4, -19.0))
#: the same way in, round the loop A Butt -> cross-cut -31 -> B Butt -> the entry's
#: continuation -> A Butt junction, and down A Butt again
SR_LIDAR_LOOP_ROUTE = ((-6.0, 0.0), (92.4, 0.0), (92.4, -31.0), (120.5, -31.0),
                       (123.4, -5.0), (100.0, -4.0), (92.4, 0.0), (92.4, -30.0))

SLIPPY_ODOMETRY = dict(heading_bias_rad_per_m=0.002, scale_error=0.03,
                       turn_scale_error=0.05, translation_noise=0.01, heading_noise=0.0008)

SPEC = runs.RunSpec(
    name=NAME, course_name='sr',
    description='SR course, config B, simulated Ouster: gate, entrance drift, into A Butt',
    waypoints=SR_LIDAR_ROUTE, start_yaw_deg=3.0,
    fiducials=base.FIDUCIALS_SR, gt=base.GT_SR_B,
    fiducial_plan=((5, 5.5, 0), (6, 4.3, 0), (4, 3.4, 0), (7, 4.0, 0)),
    report_plan=(('fire_extinguisher', 0, 0, 1, 7.5),
                 ('cell_phone', 1, 1, 1, 6.0)),
    odometry=SLIPPY_ODOMETRY, seed_offset=200, floor=base.floor_height,
    t0_ns=1566249000 * 1000000000 + 250000000, max_minutes=5)

LOOP_SPEC = runs.RunSpec(
    name='sr_lidar_loop', course_name='sr',
    description='SR course, config B, simulated Ouster: gate, entrance drift, the loop '
                'A Butt - cross-cut - B Butt - back to A Butt, into A Butt again',
    waypoints=SR_LIDAR_LOOP_ROUTE, start_yaw_deg=3.0,
    fiducials=base.FIDUCIALS_SR, gt=base.GT_SR_B,
    fiducial_plan=((5, 5.5, 0), (6, 4.3, 0), (4, 3.4, 0), (7, 4.0, 0)),
    # (label, gt index, first leg, last leg, camera range (m) at which it is coded)
    report_plan=(('fire_extinguisher', 0, 0, 1, 7.5),
                 ('cell_phone', 1, 1, 1, 6.0),
                 ('drill', 15, 3, 3, 6.0),
                 ('fire_extinguisher', 17, 4, 4, 6.0),
                 ('fire_extinguisher', 0, 5, 6, 6.0),
                 ('cell_phone', 1, 6, 6, 6.0)),
    odometry=SLIPPY_ODOMETRY, seed_offset=200, floor=base.floor_height,
    t0_ns=1566249400 * 1000000000 + 250000000, max_minutes=6, speed=1.5)

SPECS = {spec.name: spec for spec in (SPEC, LOOP_SPEC)}

_WORKER = {}


def _scan_worker(args):
    k, T = args
    pts, rings, _ = _WORKER['lidar'].scan(T, index=k)
    return k, pts, rings


class LidarRun(runs.CourseRun):
    """The run in memory (poses, odometry, coded lines); `write` casts the scans."""

    def __init__(self, seed=1, name=NAME):     # pylint: disable=super-init-not-called
        self.name = name
        self._drive(SPECS[name], seed)
        self.drifts = course.SR_DRIFTS
        self.first_ns = self._stamp(0)
        self.last_ns = self._stamp(self.n - 1)
        self.tunnel = tunnel_mod.sr_tunnel(seed)
        self.lidar = lidar_mod.Lidar(self.tunnel, seed=seed)
        self.cloud_ks = list(range(0, self.n, CLOUD_EVERY))
        self._plan()

    def sensor_pose(self, k):
        return portable.matmul(self.poses[k], lidar_mod.mount_transform())

    def artifacts_header(self):
        return ["Coded artifacts of the LiDAR run '%s' (robot %s, DARPA SubT Tunnel Circuit, "
                "sr course, configuration B): %s" % (self.name, base.ROBOT,
                                                     self.spec.description),
                'Generated by %s%s (subt_scoring.sim.lidar_run), route version %d, seed %d; '
                'deterministic' % (GENERATOR, '' if self.name == NAME else ' --run ' + self.name,
                                   ROUTE_VERSION, self.seed),
                'Columns: ' + formats.CODED_COLUMNS,
                'Fiducial lines first (best sighting of each tag), then artifact reports in '
                'time order; points are the true surveyed positions in the true %s frame'
                % base.BASE_FRAME]

    def truth(self, filename):
        out = []
        for number, (e, r) in enumerate(self.lines(), start=1):
            k = e['k']
            out.append(base.truth_entry(number, e, r, self.poses[k], self.odom[k],
                                        self.odom_tq[k]))
        t = self.tunnel
        truth = {
            'generator': GENERATOR, 'route_version': ROUTE_VERSION, 'seed': self.seed,
            'name': self.name, 'robot': base.ROBOT, 'course': 'sr', 'configuration': 'B',
            'description': self.spec.description,
            'ground_truth': {'artifacts': 'ground_truth/gt_sr_B.txt',
                             'fiducials': 'ground_truth/fiducials_sr.txt',
                             'gt_index': '0-based index of the data lines of gt_sr_B.txt'},
            'frames': {'darpa': base.DARPA_FRAME, 'map': base.MAP_FRAME,
                       'odom': base.ODOM_FRAME, 'base': base.BASE_FRAME,
                       'camera': base.CAMERA_FRAME, 'lidar': lidar_mod.FRAME},
            'camera': base.camera_truth(),
            'lidar': dict(self.lidar.as_dict(),
                          T_base_lidar=base._mat(lidar_mod.mount_transform())),
            'tunnel': {'module': 'subt_scoring.sim.tunnel', 'seed': self.seed,
                       'height_m': t.height, 'drift_widths_m': t.drift_widths,
                       'free_pieces': len(t.rects), 'timber_boxes': len(t.boxes),
                       'roughness_rms_m': tunnel_mod.ROUGHNESS_RMS},
            'odometry_model': self.model.as_dict(),
            **self._route_truth(),
            'bag': {'file': self.name + '.bag', 'first_stamp_ns': self.first_ns,
                    'last_stamp_ns': self.last_ns, 'duration_s': self.duration_s(),
                    'odom_rate_hz': 50, 'map_odom_rate_hz': 50 // base.MAP_EVERY,
                    'cloud_rate_hz': 50 // CLOUD_EVERY, 'clouds': len(self.cloud_ks),
                    'samples': self.n,
                    'topics': {'/tf': ['%s -> %s' % (base.ODOM_FRAME, base.BASE_FRAME),
                                       '%s -> %s (recording team; strip it)'
                                       % (base.MAP_FRAME, base.ODOM_FRAME)],
                               '/tf_static': ['%s -> %s' % (base.BASE_FRAME, base.CAMERA_FRAME),
                                              '%s -> %s' % (base.BASE_FRAME, lidar_mod.FRAME)],
                               lidar_mod.TOPIC: 'sensor_msgs/PointCloud2 in %s'
                                                % lidar_mod.FRAME}},
            'true_path_length_m': self.true_path_length(),
            'odom_path_length_m': self.odom_path_length(),
            'reports': {filename: out},
        }
        if self.spec is LOOP_SPEC:
            truth['true_path'] = {
                'frame': base.DARPA_FRAME, 'of': base.BASE_FRAME,
                'every_s': TRUE_PATH_EVERY * base.DT,
                'poses': [{'stamp_ns': self._stamp(k), 'T_darpa_base': base._mat(self.poses[k]),
                           'T_odom_base': base._mat(self.odom[k])}
                          for k in range(0, self.n, TRUE_PATH_EVERY)]}
        return truth

    def scans(self, workers=2):
        """Yield (k, points, rings) for every cloud sample, in order."""
        jobs = [(k, self.sensor_pose(k)) for k in self.cloud_ks]
        _WORKER['lidar'] = self.lidar
        if workers <= 1:
            for job in jobs:
                yield _scan_worker(job)
            return
        with multiprocessing.get_context('fork').Pool(workers) as pool:
            for item in pool.imap(_scan_worker, jobs, chunksize=8):
                yield item

    def write_bag(self, path, workers=2):
        scans = self.scans(workers)
        with bagwriting.writing_bag(path) as bag:
            bagwriting.write_tf_static(bag, self.first_ns, [
                (base.BASE_FRAME, base.CAMERA_FRAME, base.tq_from_matrix(base.camera_transform())),
                (base.BASE_FRAME, lidar_mod.FRAME, base.tq_from_matrix(lidar_mod.mount_transform()))])

            def scan(k, stamp):
                if k % CLOUD_EVERY == 0:
                    kk, pts, rings = next(scans)
                    assert kk == k
                    bag.write(lidar_mod.TOPIC, lidar_mod.point_cloud2(pts, rings, stamp), stamp)
            base.write_odometry_tf(bag, self.n, self._stamp, self.odom_tq, scan)

    def write(self, out_dir, bag_only=False, workers=2):
        """Write the bag (and unless bag_only the text files); returns the paths written."""
        return bagwriting.write_run(self, out_dir, bag_only, workers=workers)


def generate(out_dir, seed=1, bag_only=False, workers=2, name=NAME):
    t0 = time.time()
    r = LidarRun(seed=seed, name=name)
    paths = r.write(out_dir, bag_only=bag_only, workers=workers)
    return r, paths, time.time() - t0
