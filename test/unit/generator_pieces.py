"""Print the md5 of a small piece of each sample-bag generator's output, as JSON.

    generator_pieces.py [PIECE ...]

test_portable_bytes runs it in subprocesses under different processor features (numpy's
SIMD dispatch, glibc's FMA variants, OpenBLAS's kernels) and compares: the pieces are what
the bags are made of (routes, poses, odometry and SLAM-like TF, coded lines, LiDAR scans
with their raw float64 ranges, camera frames as JPEG and depth, course-cloud points), cut
short so that the whole set takes seconds, not the minutes of the bags.
"""

import hashlib
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__)))), 'src'))

import numpy as np  # noqa: E402


def _md5(*parts):
    m = hashlib.md5()
    for p in parts:
        m.update(p if isinstance(p, bytes) else
                 repr(p).encode() if not isinstance(p, np.ndarray) else
                 np.ascontiguousarray(p).tobytes())
    return m.hexdigest()


def _run_parts(run):
    return [np.array(run.poses[::25]), np.array(run.odom_tq), repr([r for _, r in run.lines()])]


def sample_sr():
    from subt_scoring.sim import run
    r = run.SampleRun()
    return _md5(*_run_parts(r), repr([rep for _, rep in r.lines(faults=True)]))


def course_runs():
    """sr_B_loop's and ex_B_drifts' routes, odometry and SLAM-like TF, the first 60 s."""
    from subt_scoring.sim import runs
    out = []
    for name in ('sr_B_loop', 'ex_B_drifts'):
        spec = runs.RUNS[name]
        states = runs.simulate_route(spec)[:3000]
        poses = runs.true_poses(states, spec.floor)
        model = runs.base.OdometryModel(**spec.odometry)
        odom_tq, odom = runs.base.integrate_odometry(poses, model, 1 + spec.seed_offset)
        slam_tq = runs.slam_estimate(poses, poses[0], odom, runs.SlamModel(),
                                     1 + spec.seed_offset)[0]
        path = runs.posterior_path(poses, poses[0], runs.SlamModel())
        out += [np.array(states), np.array(odom_tq), repr(sorted(slam_tq.items())), repr(path)]
    return _md5(*out)


def sr_team():
    from subt_scoring.sim import team_run
    states = team_run._team_states()
    return _md5(*[np.array(s[:3000]) for s in states.values()])


def sr_lidar():
    """The LiDAR run's first 20 s of route and odometry, and three scans (points, rings
    and the caster's float64 ranges before noise and millimetres)."""
    from subt_scoring.sim import lidar_run, runs
    from subt_scoring.core import portable
    spec = lidar_run.SPEC
    states = runs.simulate_route(spec)[:1000]
    poses = runs.true_poses(states, spec.floor)
    odom_tq, _ = runs.base.integrate_odometry(
        poses, runs.base.OdometryModel(**spec.odometry), 1 + spec.seed_offset)
    run = lidar_run.LidarRun.__new__(lidar_run.LidarRun)
    run.poses = poses
    tunnel = lidar_run.tunnel_mod.sr_tunnel(1)
    lidar = lidar_run.lidar_mod.Lidar(tunnel, seed=1)
    parts = [np.array(poses), np.array(odom_tq)]
    for k in (0, 505, 995):
        T = run.sensor_pose(k)
        parts.append(tunnel.cast(T[:3, 3], portable.matmul(lidar.dirs, T[:3, :3].T)))
        pts, rings, _ = lidar.scan(T, index=k)
        parts += [pts, rings]
    return _md5(*parts)


def camera():
    """Two rendered frames (JPEG bytes and depth) of the sample run's first window."""
    from subt_scoring.sim import camera as cam
    from subt_scoring.sim import run
    r = run.SampleRun()
    win = cam.windows(r)[0]
    tunnel = cam._window_tunnel(r, win)
    parts = []
    for k in win['reports'][:2]:
        img, depth = cam.render_frame(cam.camera_pose(r.poses[k]), None, tunnel)
        parts += [cam.encode_colour(img, 'jpeg')[1], img, depth,
                  cam.quantise_depth(depth)]
    return _md5(*parts)


def course_cloud():
    """The SR course cloud over a piece of the course (its bends and a junction)."""
    from subt_scoring.sim import tunnel, tunnel_cloud
    return _md5(tunnel_cloud.surface_points(tunnel.sr_tunnel(1), 0.1,
                                            region=(60.0, -40.0, 100.0, 10.0)))


def subt_challenge():
    """The SubT Challenge run whole: its survey, map updates and reports (as serialized)."""
    from subt_scoring.sim import challenge_run
    run = challenge_run.ChallengeRun()
    reports, (definition, md5) = run.report_messages()
    return _md5(run.survey, *[m[1] for m in run.maps], *[data for _, data in reports], md5,
                run.artifacts_csv(), run.reports_csv())


PIECES = {'sample_sr': sample_sr, 'course_runs': course_runs, 'sr_team': sr_team,
          'sr_lidar': sr_lidar, 'camera': camera, 'course_cloud': course_cloud,
          'subt_challenge': subt_challenge}


def main(argv):
    names = argv or sorted(PIECES)
    print(json.dumps({name: PIECES[name]() for name in names}, sort_keys=True))


if __name__ == '__main__':
    main(sys.argv[1:])
