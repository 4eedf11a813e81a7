"""`subt_score sample`: a sample run written with no ROS (sim.samples)."""

NAME = 'sample'
HELP = 'write a sample run (bag, coded artifacts, ground truth) with no ROS'
DESCRIPTION = ("Write a sample run: its bag (the bytes make bags writes), coded artifacts, "
               "the SR course's surveyed artifacts and fiducials, and for sr_lidar the survey "
               "cloud; then print the command that scores it.")
EXAMPLE = 'subt_score sample sample_sr --out samples'


def add_arguments(p):
    from ..sim.samples import SAMPLES  # (a tuple of names: no numpy with it)
    p.add_argument('name', choices=SAMPLES, metavar='NAME',
                   help='sample_sr (4 minutes, odometry), sr_B_loop (10 minutes, a SLAM-like '
                   'estimate too), sr_lidar (2 minutes with a simulated Ouster, 140 MB)')
    p.add_argument('--out', required=True, metavar='DIR', help='the folder to write into')


def run(args):
    from ..sim.samples import write_sample
    if args.name == 'sr_lidar':
        print('sr_lidar: ray-casting 1230 LiDAR scans and the course\'s survey cloud (a few '
              'minutes of CPU)', flush=True)
    made = write_sample(args.name, args.out)
    for path in made.paths.values():
        print('wrote %s' % path)
    print('score it with:')
    for command in made.commands:
        print('  ' + command)
