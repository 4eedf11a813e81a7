"""`subt_score table`: the paper's Table I from results files."""

from . import options

NAME = 'table'
HELP = "print the paper's Table I from results files"
DESCRIPTION = ("Print the paper's Table I (a 3-D row and a .2D row per results file).")
EXAMPLE = ('subt_score table results/a.json=Odometry results/b.json=SLAM --format latex')


def add_arguments(p):
    p.add_argument('results', nargs='+', metavar='RESULT.json[=ALGORITHM]',
                   help='results files, each with its Algorithm column after =')
    options.add_format(p)


def run(args):
    from ..core.results import (format_table, is_team, read_results, table_rows,
                                with_map_columns)
    loaded = []
    for spec in args.results:
        path, _, algorithm = spec.partition('=')
        loaded.append((read_results(path), algorithm or '-'))
    # a Robot column as soon as one of the files is a team's (several robots)
    robot_column = any(is_team(results) for results, _ in loaded)
    rows = with_map_columns([(results, table_rows(results, algorithm, robot_column))
                             for results, algorithm in loaded])
    print(format_table(rows, args.format))
