"""`subt_score report`: one self-contained HTML page of one or more runs."""

from . import options
from ..errors import SubtScoringError

NAME = 'report'
HELP = 'one self-contained HTML page of one or more runs'
DESCRIPTION = ('Write one self-contained HTML page: Table I, every report, the error over '
               'time, the path, the map; runs side by side.')
EXAMPLE = ('subt_score report results/last_good.json=before results/sr_B_loop.json=after '
           '--ground-truth ground_truth/gt_sr_B.txt -o report.html')


def add_arguments(p):
    p.add_argument('results', nargs='+', metavar='RESULTS.json[=LABEL]|SWEEP_DIR',
                   help='results files, each with its label after = (default: its algorithm), '
                   'side by side; or a sweep\'s output folder (its matrix)')
    p.add_argument('-o', '--output', required=True, metavar='report.html', help='the page written')
    options.add_ground_truth(p, use='drawn on the path')
    options.add_requirements(p, use=': their verdict on the last results goes at the top')
    p.add_argument('--title', help='the page\'s title')


def run(args):
    from ..offline.check import check as weigh
    from ..offline.report import split_spec, write_report
    verdict = None
    if args.require:  # on the last results given (a sweep: its folder)
        verdict = weigh(split_spec(args.results[-1])[0], args.require, args.baseline)
        print('\n'.join(verdict.lines()))
    elif args.baseline:
        raise SubtScoringError('report: --baseline goes with --require (the requirements '
                               'relative to it)')
    write_report(args.output, args.results, args.ground_truth, verdict, args.title)
    print(args.output)
