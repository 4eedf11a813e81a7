"""The options several subcommands share, defined once, and what they turn into (TF
options, aligner options, map options, thresholds).

No heavy import here: subt_score --help loads this module.
"""

from ..errors import SubtScoringError


def add_format(p):
    """Table I's format (table, score)."""
    p.add_argument('--format', choices=('markdown', 'csv', 'latex'), default='markdown',
                   help='Table I format')


def add_ground_truth(p, required=False, use='scored against'):
    """--ground-truth: the surveyed artifacts file (darpa frame), `use` saying what the
    subcommand does with it (score, plot: required; map, report: only drawn)."""
    p.add_argument('--ground-truth', required=required, metavar='G',
                   help='surveyed artifacts (darpa frame), %s' % use)


def add_requirements(p, required=False, use=''):
    """--require and --baseline, as check defines them (check, report)."""
    p.add_argument('--require', action='append', required=required,
                   default=None if required else [], metavar='EXPR',
                   help='KEY OP LIMIT, e.g. "rmse <= 1.5", "map.coverage >= 25", "rmse <= '
                   'baseline * 1.1" (repeatable; the keys: doc/ci.md)' + use)
    p.add_argument('--baseline', metavar='OLD.json', help='an earlier run\'s results (or sweep '
                   'folder): the value of `baseline` in a requirement')


def add_tf_arguments(p, slam=True, fiducials_required=True):
    p.add_argument('--bag', action='append', default=[], metavar='BAG',
                   help='recorded run (repeatable): a ROS 1 .bag, a rosbag2 directory, an .mcap '
                   'or a .db3; its map frames are stripped as tf_filter does')
    if slam:
        p.add_argument('--slam-bag', action='append', default=[], metavar='BAG',
                       help='recorded SLAM output (repeatable), TF taken as it is')
    p.add_argument('--robot', action='append', metavar='NAME[:ARTIFACTS]',
                   help='robot name (frames <robot>/odom, /base; default chinook); for several '
                   'robots in one run repeat it as NAME:ARTIFACTS (score only)')
    p.add_argument('--map-frame', default='map', help='the SLAM frame aligned to darpa')
    p.add_argument('--odom-frame', metavar='FRAME',
                   help='the robot\'s odometry frame (default <robot>/odom, e.g. odom): '
                   '--odom-only\'s identity parent, the run length\'s frame')
    p.add_argument('--base-frame', metavar='FRAME',
                   help='the robot\'s body frame (default <robot>/base, e.g. base_link): '
                   'whose travelled distance is the run length')
    p.add_argument('--odom-only', action='store_true',
                   help='identity map -> the odometry frame (the paper\'s Odometry row)')
    p.add_argument('--initialize-flat', action='store_true', help='zero roll and pitch')
    p.add_argument('--yaw-only', action='store_true', help='exact 4-DoF (x, y, z, yaw) fit')
    p.add_argument('--reject-outliers', type=float, default=0.0, metavar='M',
                   help='drop a fiducial whose leave-one-out residual exceeds M metres')
    p.add_argument('--use-optical-frame-report', action='store_true',
                   help='place reports from their image-frame point')
    p.add_argument('--fiducials', required=fiducials_required,
                   help='surveyed fiducials (darpa frame)')
    p.add_argument('--artifacts', help='coded artifacts of the run (one robot)')


def add_map_arguments(p, required):
    """The map's options: where it comes from and how it is compared."""
    g = p.add_argument_group('map (the paper\'s Fig. 6, DARPA\'s coverage and deviation)')
    g.add_argument('--ground-truth-cloud', required=required, metavar='GT.pcd|GT.ply',
                   help='the surveyed point cloud, darpa frame (PCD ascii/binary/'
                   'binary_compressed, PLY)')
    g.add_argument('--cloud-bag', action='append', default=[], metavar='BAG',
                   help='a bag with the SLAM\'s map topic (ROS 1 or ROS 2; repeatable)')
    g.add_argument('--cloud-topic', metavar='TOPIC', help='its sensor_msgs/PointCloud2 map '
                   'topic: every message adds points (partial maps), or see --last')
    g.add_argument('--last', action='store_true', help='each map message is the whole map: '
                   'only the last one counts')
    g.add_argument('--cloud-file', metavar='FILE', help='a map the SLAM saved (PCD, PLY)')
    g.add_argument('--cloud-frame', metavar='FRAME', help='the frame of --cloud-file (default '
                   'the --map-frame) or of the --cloud-topic clouds (default their headers\'); '
                   'darpa for a map already aligned, which needs no TF')
    g.add_argument('--scans-bag', action='append', default=[], metavar='BAG',
                   help='rebuild the map from this bag\'s LiDAR scans, each placed by TF at '
                   'its stamp (repeatable)')
    g.add_argument('--scan-topic', metavar='TOPIC', help='the scans\' sensor_msgs/PointCloud2 '
                   'topic (e.g. /chinook/ouster/points)')
    g.add_argument('--tolerance', type=float, default=1.0, metavar='M',
                   help='coverage and deviation distance (default 1.0 m, map_analysis\'s)')
    g.add_argument('--voxel', type=float, default=0.05, metavar='M', help='voxel filter leaf, '
                   'applied to map and ground truth alike (default 0.05 m; 0: none)')
    g.add_argument('--crop', type=float, nargs=6, metavar=('XMIN', 'YMIN', 'ZMIN', 'XMAX', 'YMAX',
                                                          'ZMAX'),
                   help='compare only inside this darpa box (both clouds)')
    g.add_argument('--plot', metavar='OUT.png', help='the paper\'s Fig. 6: the map on the '
                   'surveyed cloud, top-down and side views')
    g.add_argument('--export', metavar='OUT.pcd|OUT.ply', help='the map in darpa, for '
                   'CloudCompare')


def robot_specs(args):
    """The --robot options: [] for the default robot, else their NAME[:ARTIFACTS] specs."""
    return list(args.robot or [])


def single_robot(args, command):
    """The one robot of a single-robot command (default chinook)."""
    specs = robot_specs(args)
    if len(specs) > 1 or any(':' in s for s in specs):
        raise SubtScoringError('%s: --robot takes one robot name here, got %s'
                               % (command, ' '.join(specs)))
    return specs[0] if specs else 'chinook'


def robot_frames(args, robot):
    """(odometry frame, body frame): --odom-frame and --base-frame, default
    <robot>/odom and <robot>/base."""
    return args.odom_frame or robot + '/odom', args.base_frame or robot + '/base'


def tf_options(args, robot):
    from ..offline.offline import TfOptions
    return TfOptions(bags=args.bag, slam_bags=getattr(args, 'slam_bag', []),
                     trajectory=getattr(args, 'trajectory', None), robot=robot,
                     odom_only=args.odom_only, posterior=getattr(args, 'posterior', None),
                     posterior_topic=getattr(args, 'posterior_topic', None))


def thresholds(values):
    """--thresholds 2.5,5 or --thresholds 2.5 5 -> [2.5, 5.0]."""
    out = []
    for text in values:
        for part in text.split(','):
            try:
                out.append(float(part))
            except ValueError:
                raise SubtScoringError('--thresholds: %r is not a number of metres' % part)
    return out


def aligner_options(args):
    from ..offline.offline import AlignerOptions
    return AlignerOptions(args.initialize_flat, args.yaw_only, args.reject_outliers)


def map_given(args):
    return bool(args.cloud_bag or args.cloud_topic or args.cloud_file or args.scans_bag
                or args.scan_topic)


def map_options(args):
    from ..maps.evaluation import MapOptions
    return MapOptions(ground_truth_cloud=args.ground_truth_cloud or '',
                      cloud_bags=args.cloud_bag, cloud_topic=args.cloud_topic, last=args.last,
                      cloud_file=args.cloud_file, cloud_frame=args.cloud_frame,
                      scans_bags=args.scans_bag, scan_topic=args.scan_topic,
                      tolerance=args.tolerance, voxel=args.voxel, crop=args.crop)


def map_outputs(args, scored_map, path=None):
    """--export and --plot of a scored map; `path`: the robot's darpa path, N x 3."""
    if args.export:
        from ..maps.cloud_io import write_point_cloud
        write_point_cloud(args.export, scored_map.built.cloud)
        print('%s: the map in darpa, %d points' % (args.export, len(scored_map.built.cloud)))
    if args.plot:
        from ..formats import read_ground_truth
        from ..offline.plots import plot_map
        artifacts = read_ground_truth(args.ground_truth) if args.ground_truth else ()
        c = scored_map.comparison
        plot_map(c.map_points, c.map_distances, scored_map.ground_truth_points,
                 c.metrics.tolerance_m, args.plot, path=path, artifacts=artifacts,
                 metrics=c.metrics)
        print(args.plot)
