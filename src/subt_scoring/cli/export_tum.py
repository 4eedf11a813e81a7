"""`subt_score export-tum`: the report frame's darpa trajectory as a TUM file."""

from ..errors import SubtScoringError
from . import options
from .options import aligner_options, robot_frames, single_robot, tf_options

NAME = 'export-tum'
HELP = 'the darpa-frame trajectory as a TUM file'
DESCRIPTION = ("Write the report frame's trajectory in the darpa frame as a TUM file (for evo).")
EXAMPLE = ('subt_score export-tum --bag artifacts/sample_sr.bag --odom-only --fiducials '
           'ground_truth/fiducials_sr.txt --artifacts artifacts/sample_sr.bag.artifacts -o '
           'run.tum')


def add_arguments(p):
    options.add_tf_arguments(p)
    p.add_argument('-o', '--output', required=True, metavar='OUT.tum', help='the TUM file '
                   'written (t x y z qx qy qz qw, darpa frame)')
    p.add_argument('--frame', help='frame to export (default the --base-frame)')
    p.add_argument('--rate', type=float, default=10.0, help='samples per second of the run')


def run(args):
    from ..offline import offline
    robot = single_robot(args, 'export-tum')
    if not args.artifacts:
        raise SubtScoringError('--artifacts: the coded artifacts of the run are required')
    frame = args.frame or robot_frames(args, robot)[1]
    out = offline.export_tum(tf_options(args, robot), args.fiducials, args.artifacts, args.output,
                             frame=frame, rate=args.rate,
                             map_frame=args.map_frame, aligner=aligner_options(args),
                             use_optical_frame_report=args.use_optical_frame_report,
                             progress=offline.terminal_progress(),
                             odom_frame=robot_frames(args, robot)[0])
    print('%s: %d poses of %s in darpa (%d samples without TF left out)'
          % (out.path, out.poses, frame, out.skipped))
