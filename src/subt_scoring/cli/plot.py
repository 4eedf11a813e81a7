"""`subt_score plot`: a results file drawn (darpa-frame map, errors over time)."""

from . import options
from ..errors import SubtScoringError

NAME = 'plot'
HELP = 'draw a results file: darpa-frame map and error over time'
DESCRIPTION = ('Draw a results file: the darpa-frame map (course, robot path, reports) and the '
               'errors over time.')
EXAMPLE = ('subt_score plot results/sample_sr.json --ground-truth ground_truth/gt_sr_B.txt '
           '--fiducials ground_truth/fiducials_sr.txt -o sample_sr.png')


def add_arguments(p):
    p.add_argument('results', metavar='RESULT.json', help='a results file (score.launch, '
                   'subt_score score)')
    options.add_ground_truth(p, required=True, use='drawn on the map')
    p.add_argument('--fiducials', metavar='F', help='surveyed fiducials file')
    p.add_argument('--trajectory', metavar='T.tum',
                   help='darpa-frame trajectory to draw (e.g. from export-tum; default: the '
                   'path the results carry, path_darpa)')
    p.add_argument('--recording', metavar='REC.bag', help='draw the robot\'s path the scoring '
                   'node drew, from the run\'s recording (score.launch record:=)')
    p.add_argument('--course', help='draw this course\'s outline (sr, ex; default: from the '
                   'ground truth\'s name gt_<course>_<config>.txt; \'\' for none)')
    p.add_argument('-o', '--output', required=True, metavar='OUT.png', help='the PNG written')


def run(args):
    from ..core.results import read_results
    from ..formats import read_fiducials, read_ground_truth
    from ..offline.plots import course_of, plot_results, recorded_path
    if args.trajectory and args.recording:
        raise SubtScoringError('plot: --trajectory and --recording both give the robot\'s '
                               'path: choose one')
    results = read_results(args.results)
    trajectory = None
    if args.trajectory:
        from ..offline.tf_source import read_tum
        trajectory = read_tum(args.trajectory, 'trajectory', 'darpa').positions
    elif args.recording:
        trajectory = recorded_path(args.recording)
    course = args.course if args.course is not None else course_of(args.ground_truth)
    plot_results(results, read_ground_truth(args.ground_truth), args.output,
                 read_fiducials(args.fiducials) if args.fiducials else (), trajectory,
                 course=course)
    print(args.output)
