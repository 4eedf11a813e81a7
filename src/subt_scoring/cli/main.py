"""subt_score: score a SLAM run the SubT-Tunnel way, offline: Table I, plots, maps, sweeps.

  subt_score table RESULT.json[=ALGORITHM] ... [--format markdown|csv|latex]
      print the paper's Table I (a 3-D row and a .2D row per results file)

  subt_score score --bag B [--bag B2 ...] [--slam-bag S ...] | --trajectory T.tum
                   --ground-truth G --fiducials F --artifacts A [options]
      score a recorded run offline (no playback, no roscore): the same results
      JSON, time series and Table I as score.launch, in seconds; a bag is a ROS 1
      .bag, a rosbag2 directory (sqlite3 or MCAP) or a bare .mcap or .db3 file

  subt_score score --reports-bag B [--reports-topic T] | --reports-file F --ground-truth G
      SubT Challenge data: reports already in darpa (DARPA's scoring message, with its
      verdicts checked, or a type x y z file), DARPA's rules by default; no TF, no fiducials

  subt_score score --bag B --robot NAME:ARTIFACTS --robot NAME2:ARTIFACTS2 ...
                   --ground-truth G --fiducials F [options]
      several robots in one run: a row per robot and the team's row (as score.launch
      robots:="NAME NAME2"); each robot's frames are NAME/map, NAME/odom, NAME/base

  A robot's own frame names: --odom-frame odom --base-frame base_link (default
  <robot>/odom and <robot>/base) on score and export-tum.

  subt_score export-tum --bag B ... [--odom-only] --fiducials F --artifacts A -o OUT.tum
      the report frame's trajectory in the darpa frame, as a TUM file (for evo)

  subt_score map --cloud-bag BAG --cloud-topic TOPIC [--last] | --cloud-file FILE |
                 --scans-bag BAG --scan-topic TOPIC --ground-truth-cloud GT.pcd|GT.ply
                 [--tolerance 1.0] [--voxel 0.05] [--crop XMIN YMIN ZMIN XMAX YMAX ZMAX]
                 [--bag B | --slam-bag S | --odom-only ... --fiducials F --artifacts A]
                 [--json OUT] [--plot OUT.png] [--export OUT.pcd|OUT.ply]
      score the SLAM's map against the surveyed point cloud (the paper's Fig. 6, DARPA's
      coverage and deviation); moved into darpa by the run's fiducial alignment, or
      taken as it is when its clouds are in darpa (or --cloud-frame darpa): no TF

  subt_score plot RESULT.json --ground-truth G [--fiducials F] [--trajectory T.tum |
                  --recording REC.bag] [--course sr|ex] -o OUT.png
      a top-down darpa-frame map (course outline, robot path, reports) and the errors
      over time; the path is the one the results carry unless a file gives another

  subt_score sweep MANIFEST.yaml [--jobs N] [--ray ADDRESS|local] [--out DIR] [--resume]
      the paper's Table I: every run of the manifest with every system, each cell one
      score.launch (recorded) in its own ROS master, on this machine or a Ray cluster;
      a system already run (system: recorded) is its recorded outputs scored offline,
      with no ROS

  subt_score check RESULTS.json|SWEEP_DIR --require "EXPR" ... [--baseline OLD.json]
                   [--junit FILE] [--markdown FILE]
      a verdict for CI: exit 0 when every requirement holds, 1 when one fails, 2 when one
      cannot be checked (a bad file, a key not in it, a malformed expression)

  subt_score report RESULTS.json[=LABEL] ... | SWEEP_DIR -o report.html [--ground-truth G]
      one self-contained HTML page (no script, plots as inline SVG): Table I, every
      report, the error over time, the path, the map; several files side by side

  subt_score sample NAME --out DIR
      write a sample run (sample_sr, sr_B_loop, sr_lidar): DIR/NAME.bag, its coded
      artifacts, the surveyed artifacts and fiducials (and sr_lidar's survey cloud), the
      same bytes as make bags writes, with no ROS; prints the command that scores it

Bad input ends with one line, `subt_score: <file>: <problem>`, and exit code 1.
"""

import argparse
import importlib
import sys

from ..errors import SubtScoringError

#: The subcommands, in the order --help lists them: each is the module of its name
#: (export-tum: export_tum) with NAME, HELP, DESCRIPTION, EXAMPLE, add_arguments(p), run(args).
COMMANDS = ('table', 'score', 'map', 'export-tum', 'plot', 'sweep', 'check', 'report',
            'sample')


def one_line(text):
    """`text` as one printable line: a file or frame name holding a CR, LF or other
    control character (all legal on Linux) must not split the error in two."""
    return ''.join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))


def fail(text):
    print('subt_score: %s' % one_line(text), file=sys.stderr)
    return 1


class OneLineParser(argparse.ArgumentParser):
    """argparse's usage errors as the CLI's other errors: one line and exit code 1
    (argparse prints the whole usage and exits 2)."""

    def error(self, message):
        command = self.prog.partition(' ')[2]
        sys.exit(fail('%s%s (see %s --help)' % (command + ': ' if command else '', message,
                                                self.prog)))


class _Version(argparse.Action):
    """--version: `subt_score X.Y.Z`, the version read (only when asked) from the built
    C++ modules, which carry package.xml's."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        from .. import __version__
        print('subt_score %s' % __version__)
        parser.exit()


def build_parser():
    """The whole command line; each subcommand's --help opens with what it does and ends
    with an example."""
    parser = OneLineParser(prog='subt_score', description=__doc__,
                           epilog='example:\n  subt_score score --bag artifacts/sample_sr.bag '
                           '--odom-only --ground-truth ground_truth/gt_sr_B.txt --fiducials '
                           'ground_truth/fiducials_sr.txt --artifacts '
                           'artifacts/sample_sr.bag.artifacts',
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('-v', '--verbose', action='store_true', help='log every decision')
    parser.add_argument('--version', action=_Version,
                        help="print the version (package.xml's) and exit")
    sub = parser.add_subparsers(dest='command', required=True)
    for name in COMMANDS:
        command = importlib.import_module('.' + name.replace('-', '_'), __package__)
        p = sub.add_parser(name, help=command.HELP, description=command.DESCRIPTION,
                           epilog='example:\n  ' + command.EXAMPLE,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        command.add_arguments(p)
        p.set_defaults(func=command.run)
    return parser


def parse_args(argv):
    return build_parser().parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    import logging  # (here: --help and a usage error end in parse_args, without it)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format='%(levelname)s: %(message)s')
    try:
        code = args.func(args)
    except SubtScoringError as e:
        return fail(e)
    except OSError as e:  # writing an output file
        where = e.filename or 'output'
        return fail('%s: %s' % (where, e.strerror or e))
    except KeyboardInterrupt:
        print('\nsubt_score: interrupted', file=sys.stderr)
        return 130
    return code or 0
