"""`subt_score check`: a CI verdict on a run's numbers (exit 0, 1 or 2)."""

from . import options

NAME = 'check'
HELP = 'a verdict on a run: exit 1 when a requirement fails (CI)'
DESCRIPTION = ("Check a run's numbers against requirements: exit 0 when all hold, 1 when one "
               'fails, 2 when one cannot be checked.')
EXAMPLE = ('subt_score check results/sr_B_loop.json --require "rmse <= 1.5" --require "score '
           '>= baseline - 1" --baseline results/last_good.json --junit gate.xml')


def add_arguments(p):
    p.add_argument('results', metavar='RESULTS.json|SWEEP_DIR', help='a results file (a team\'s '
                   'too) or a sweep\'s output folder')
    options.add_requirements(p, required=True)
    p.add_argument('--junit', metavar='FILE', help='write the verdict as JUnit XML, a test case '
                   'per requirement')
    p.add_argument('--markdown', metavar='FILE', help='write the verdict and Table I as Markdown '
                   '(a CI step summary)')


def run(args):
    from ..atomic import write_text_atomic
    from ..offline.check import check as weigh
    verdict = weigh(args.results, args.require, args.baseline)
    print('\n'.join(verdict.lines()))
    if args.junit:
        write_text_atomic(args.junit, verdict.junit())
    if args.markdown:
        write_text_atomic(args.markdown, verdict.markdown())
    return verdict.code
