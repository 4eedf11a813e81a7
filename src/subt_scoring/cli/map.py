"""`subt_score map`: a SLAM's map scored against the surveyed point cloud (coverage,
deviation)."""

from . import options
from .options import (aligner_options, map_options, map_outputs, robot_frames, single_robot,
                      tf_options)

NAME = 'map'
HELP = 'score a SLAM map against the surveyed point cloud (coverage, deviation)'
DESCRIPTION = ("Score a SLAM's map against the surveyed point cloud: coverage and deviation "
               "(the paper's Fig. 6).")
EXAMPLE = ('subt_score map --scans-bag artifacts/sr_lidar.bag --scan-topic '
           '/chinook/ouster/points --bag artifacts/sr_lidar.bag --odom-only --fiducials '
           'ground_truth/fiducials_sr.txt --artifacts artifacts/sr_lidar.bag.artifacts '
           '--ground-truth-cloud artifacts/sr_course_cloud.pcd --plot fig6.png')


def add_arguments(p):
    options.add_tf_arguments(p, fiducials_required=False)
    options.add_map_arguments(p, required=True)
    options.add_ground_truth(p, use='drawn on --plot')
    p.add_argument('--json', metavar='OUT', help='write {"map": {...}} here')


def run(args):
    from ..offline import offline
    from ..core.config import ScoringConfig
    from ..maps import evaluation
    opts = map_options(args)
    evaluation.check_options(opts)
    placement, aligned_on, path = None, (), None
    tf_given = bool(args.bag or args.slam_bag)
    # without the run's TF only a map in darpa is scored (evaluation.score names the frame
    # of any other)
    if tf_given:
        robot = single_robot(args, 'map')
        tf = tf_options(args, robot)
        odom_frame, base_frame = robot_frames(args, robot)
        cfg = ScoringConfig(fiducials=args.fiducials or '', artifacts=args.artifacts or '',
                            map_frame=args.map_frame, odom_frame=odom_frame,
                            base_frame=base_frame,
                            use_optical_frame_report=args.use_optical_frame_report)
        source = offline.load_tf(cfg, tf, offline.terminal_progress())
        placement, aligned_on = evaluation.run_placement(cfg, tf, aligner_options(args), source)
        path = evaluation.darpa_path(source, placement, base_frame)
    scored = evaluation.score(opts, placement, aligned_on)
    print(scored.summary())
    if args.json:
        from ..core.results import write_json_atomic
        write_json_atomic(args.json, {'map': scored.json()})
        print(args.json)
    map_outputs(args, scored, path)
