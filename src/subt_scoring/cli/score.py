"""`subt_score score`: a recorded run scored offline (bags or a TUM file), or SubT Challenge
reports already in darpa."""

import os

from ..errors import SubtScoringError
from . import options
from .options import (aligner_options, map_given, map_options, map_outputs, robot_frames,
                      robot_specs, tf_options, thresholds)

NAME = 'score'
HELP = 'score a recorded run offline, from its bags or a TUM file'
DESCRIPTION = ('Score a recorded run offline, in seconds: the results JSON, time series and '
               'Table I of score.launch.')
EXAMPLE = ('subt_score score --bag artifacts/sample_sr.bag --odom-only --ground-truth '
           'ground_truth/gt_sr_B.txt --fiducials ground_truth/fiducials_sr.txt --artifacts '
           'artifacts/sample_sr.bag.artifacts --json results/sample_sr.json')


def add_arguments(p):
    options.add_tf_arguments(p, fiducials_required=False)
    p.add_argument('--trajectory', metavar='TUM',
                   help='TUM file of the report frame in the map frame, instead of bag TF')
    p.add_argument('--reports-bag', action='append', default=[], metavar='BAG',
                   help='SubT Challenge data: a bag of artifact reports already in darpa '
                   '(DARPA\'s scoring message, read with the bag\'s own definition; '
                   'repeatable): no TF, fiducials or coded artifacts')
    p.add_argument('--reports-topic', default='/subt/artifact_reports', metavar='TOPIC',
                   help='their topic (default /subt/artifact_reports)')
    p.add_argument('--reports-file', metavar='FILE', help='reports already in darpa as '
                   'text: type x y z or time type x y z lines (spaces, tabs or commas)')
    options.add_ground_truth(p, required=True, use='the reports are scored against')
    p.add_argument('--report-frame', help='frame whose travelled distance is the length '
                   '(default the --base-frame)')
    p.add_argument('--mode', help='paper (every report counts) or unique (each surveyed '
                   'artifact once); default paper, unique (DARPA\'s) for --reports-bag/-file')
    p.add_argument('--threshold', type=float, default=5.0, help='metres within which a '
                   'report scores')
    p.add_argument('--thresholds', nargs='+', default=[], metavar='M',
                   help='extra thresholds counted beside --threshold (e.g. 2.5,5)')
    p.add_argument('--posterior', metavar='TUM', help='final timeline: rescore with this final '
                   'trajectory of the report frame in the map frame (TUM)')
    p.add_argument('--posterior-topic', metavar='TOPIC', help='final timeline: the last '
                   'nav_msgs/Path on TOPIC in the bags (e.g. /sim_slam/path)')
    p.add_argument('--report-limit', type=int, default=0, metavar='N',
                   help='report budget (40 in the Tunnel Circuit); 0: none; several robots: '
                   'the team\'s')
    p.add_argument('--team-mode', default='unique', help="several robots: the team row's "
                   'mode (unique: an artifact found by two robots counts once; paper)')
    p.add_argument('--max-tf-gap', type=float, default=2.0, metavar='S',
                   help='a report whose TF samples either side are more than S seconds '
                   'apart is not placed (no_transform); 0: interpolate across any gap')
    p.add_argument('--json', metavar='OUT', help='results JSON (default ./results/<bag>.json)')
    p.add_argument('--rmse-file', metavar='OUT', help='time series (default: the JSON path '
                   'with .rmse.txt)')
    p.add_argument('--csv', metavar='OUT', help='per-report detail as CSV')
    p.add_argument('--run', help='run name (default: from the artifacts file)')
    p.add_argument('--algorithm', help="Table I's Algorithm column (Odometry/SLAM)")
    options.add_format(p)
    options.add_map_arguments(p, required=False)


def run(args):
    from ..offline import offline
    from ..core.config import ScoringConfig
    if args.reports_bag or args.reports_file:
        return score_given(args)
    if not args.fiducials:
        raise SubtScoringError('--fiducials: the surveyed fiducials are required (reports '
                               'already in darpa: --reports-bag or --reports-file)')
    specs = robot_specs(args)
    team = len(specs) > 1
    robot, _, robot_path = (specs[0] if specs else 'chinook').partition(':')
    if robot_path and not team:  # one robot given as NAME:ARTIFACTS: a single robot's run
        if args.artifacts and args.artifacts != robot_path:
            raise SubtScoringError('--artifacts %s and --robot %s: two coded-artifacts files '
                                   'for one robot' % (args.artifacts, specs[0]))
        args.artifacts = robot_path
    if team:
        problems = []
        if args.artifacts:
            problems.append('--artifacts: a team run takes each robot\'s coded artifacts as '
                            '--robot NAME:ARTIFACTS')
        for option, value in (('--map-frame', args.map_frame != 'map'),
                              ('--report-frame', args.report_frame),
                              ('--odom-frame', args.odom_frame),
                              ('--base-frame', args.base_frame)):
            if value:
                problems.append('%s: a team run uses each robot\'s NAME/map, NAME/odom and '
                                'NAME/base' % option)
        if problems:
            raise SubtScoringError('; '.join(problems))
    elif not args.artifacts:
        raise SubtScoringError('--artifacts: the coded artifacts of the run are required '
                               '(several robots: --robot NAME:ARTIFACTS, repeated)')
    tf = tf_options(args, robot)
    odom_frame, base_frame = robot_frames(args, robot)
    cfg = ScoringConfig(
        ground_truth=args.ground_truth, fiducials=args.fiducials,
        artifacts='' if team else args.artifacts,
        results=args.json or offline.default_results_path(tf), rmse_file=args.rmse_file or '',
        run=args.run or '', algorithm=args.algorithm or ('Odometry' if args.odom_only else 'SLAM'),
        map_frame=args.map_frame, odom_frame=odom_frame, base_frame=base_frame,
        report_frame=args.report_frame or '', threshold=args.threshold,
        mode='paper' if args.mode is None else args.mode,
        thresholds=thresholds(args.thresholds), report_limit=args.report_limit,
        use_optical_frame_report=args.use_optical_frame_report, max_tf_gap=args.max_tf_gap,
        robots=specs if team else [], team_mode=args.team_mode)
    opts = map_options(args) if args.ground_truth_cloud or map_given(args) else None
    if opts is None and (args.plot or args.export):
        raise SubtScoringError('--plot and --export are the map\'s: give --ground-truth-cloud and '
                               'a map (--cloud-bag/--cloud-topic, --cloud-file or '
                               '--scans-bag/--scan-topic); subt_score plot draws the results')
    if opts is not None:
        from ..maps import evaluation
        if team:
            raise SubtScoringError('--ground-truth-cloud: a map is scored for one robot\'s run')
        evaluation.check_options(opts)
    run = offline.score(cfg, tf, aligner_options(args), progress=offline.terminal_progress())
    if opts is not None:
        alignment = run.results['alignment']
        placement = evaluation.placement_from_alignment(
            alignment['T_darpa_map'] if alignment else None, cfg.map_frame, run.source,
            'the fiducials never aligned %s to darpa' % cfg.map_frame)
        scored_map = evaluation.score(opts, placement, alignment['fiducials'] if alignment else ())
        run.results['map'] = scored_map.json()
        map_outputs(args, scored_map, evaluation.darpa_path(run.source, placement, cfg.report_frame))
    offline.write_outputs(run, args.csv)
    print('Table I (%s): results in %s\n%s' % (cfg.run or run.results['run'], cfg.results,
                                               run.table(args.format)))


def score_given(args):
    """score with reports already in darpa (SubT Challenge data): no TF, no alignment."""
    from ..offline import darpa_reports, offline
    from ..core.config import ScoringConfig
    from ..maps import evaluation
    alone = [o for o, v in (('--bag', args.bag), ('--slam-bag', args.slam_bag),
                            ('--trajectory', args.trajectory), ('--odom-only', args.odom_only),
                            ('--fiducials', args.fiducials), ('--artifacts', args.artifacts),
                            ('--robot', args.robot), ('--posterior', args.posterior),
                            ('--posterior-topic', args.posterior_topic)) if v]
    if alone:
        raise SubtScoringError('%s: the reports are in darpa already (--reports-bag, '
                               '--reports-file): nothing is aligned, so %s not used; leave %s '
                               'out' % (', '.join(alone), 'it is' if len(alone) == 1 else
                                        'they are', 'it' if len(alone) == 1 else 'them'))
    run_name = args.run or darpa_reports.run_name(args.reports_bag, args.reports_file)
    cfg = ScoringConfig(ground_truth=args.ground_truth, results=args.json or os.path.join(
        os.getcwd(), 'results', run_name + '.json'), rmse_file=args.rmse_file or '',
        run=run_name, algorithm=args.algorithm or 'SLAM',
        mode='unique' if args.mode is None else args.mode, threshold=args.threshold,
        thresholds=thresholds(args.thresholds), report_limit=args.report_limit)
    opts = map_options(args) if args.ground_truth_cloud or map_given(args) else None
    if opts is None and (args.plot or args.export):
        raise SubtScoringError('--plot and --export are the map\'s: give --ground-truth-cloud '
                               'and a map (--cloud-bag/--cloud-topic or --cloud-file)')
    if opts is not None:
        evaluation.check_options(opts)
    run = darpa_reports.score_offline(cfg, args.reports_bag, args.reports_topic,
                                      args.reports_file)
    if opts is not None:
        scored_map = evaluation.score(opts)
        run.results['map'] = scored_map.json()
        map_outputs(args, scored_map)
    offline.write_outputs(run, args.csv)
    print('Table I (%s): results in %s\n%s' % (run_name, cfg.results, run.table(args.format)))
    for line in darpa_reports.differences_text(run.results):
        print(line)
