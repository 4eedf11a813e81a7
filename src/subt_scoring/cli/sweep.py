"""`subt_score sweep`: Table I of a manifest's runs x systems, a playback per cell, or a
recorded SLAM output scored offline per cell (no ROS)."""

import os

from ..errors import SubtScoringError

NAME = 'sweep'
HELP = ("Table I of a manifest's runs x systems, each cell a real-time playback in its own ROS "
        'master, or a recorded SLAM output scored offline')
DESCRIPTION = ("Run a manifest's runs x systems, each cell one score.launch in its own ROS "
               'master, or one subt_score score of a system\'s recorded output (system: '
               'recorded; no ROS), and write Table I.')
EXAMPLE = ('subt_score sweep examples/sweep.yaml --jobs 2 --out results/sweep')


def add_arguments(p):
    p.add_argument('manifest', metavar='MANIFEST.yaml', help='runs and systems (see '
                   'examples/sweep.yaml)')
    p.add_argument('--jobs', type=int, default=None, metavar='N',
                   help='cells at once (default: the number of cores; with --ray local, its CPUs)')
    p.add_argument('--ray', metavar='ADDRESS', help="run each cell as a Ray task on the "
                   "cluster at ADDRESS (ray start --head), or 'local' for a Ray instance here")
    p.add_argument('--out', metavar='DIR', help='output directory (default ./sweep_<manifest>)')
    p.add_argument('--resume', action='store_true',
                   help='skip the cells whose results are in DIR already')


def run(args):
    from ..core.results import format_table
    from ..offline.sweep import sweep as run_sweep
    from ..offline.sweep_manifest import read_manifest
    manifest = read_manifest(args.manifest)
    out = args.out or os.path.join(os.getcwd(), 'sweep_' + os.path.basename(
        args.manifest).rsplit('.', 1)[0])
    result = run_sweep(manifest, out, jobs=args.jobs, ray_address=args.ray, resume=args.resume)
    print('Table I (%d cells, %d failed): %s\n%s' % (
        len(manifest.cells()), len(result.failed), os.path.join(result.out_dir, 'table.md'),
        format_table(result.rows)))
    if result.failed:
        raise SubtScoringError('%d of %d cells failed (their logs are named in the table)'
                               % (len(result.failed), len(manifest.cells())))
