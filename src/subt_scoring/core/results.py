"""The results contract (JSON), the per-report time series and the paper's Table I.

JSON keys, in this order (see doc/formats.md, key by key):
  run score reports rmse min_error max_error score_2d rmse_2d min_error_2d
  max_error_2d relative_rmse mode threshold duration_s length_m alignment
  reports_detail
then the extensions: thresholds (score and score_2d per threshold), duplicates,
report_limit, and `final`: the same summary, alignment and detail when every report
is rescored with the alignment from all fiducials (and, offline, a posterior
trajectory). The top level is the causal timeline, the paper's.
Statistics over no matched report are null.
"""

import json
import os
from typing import List, Optional, Sequence, Tuple

from .alignment import Alignment
from ..atomic import write_text_atomic
from ..errors import SubtScoringError
from ..formats import format_timeseries_row, timeseries_header
from .scoring import Scorer

SUMMARY_KEYS = ('score', 'reports', 'rmse', 'min_error', 'max_error', 'score_2d', 'rmse_2d',
                'min_error_2d', 'max_error_2d')


def run_name(artifacts_path):
    """`sr_B_route1` for `.../sr_B_route1.bag.artifacts` (or `.artifacts`)."""
    name = os.path.basename(os.fspath(artifacts_path))
    for suffix in ('.artifacts', '.bag'):
        if name.endswith(suffix):
            name = name[:-len(suffix)]
    return name


def alignment_json(alignment: Optional[Alignment]):
    """The contract's alignment block, plus its diagnostics (per-fiducial residuals,
    leave-one-out residuals, rejected outliers, geometry condition)."""
    if alignment is None:
        return {'fiducials': [], 'T_darpa_map': None, 'rms_residual': None}
    return {'fiducials': list(alignment.fiducials),
            'T_darpa_map': [[float(v) for v in row] for row in alignment.T_darpa_map],
            'rms_residual': float(alignment.rms_residual),
            'residuals': dict(zip(alignment.fiducials, map(float, alignment.residuals))),
            'leave_one_out': dict(zip(alignment.fiducials, alignment.leave_one_out)),
            'rejected': dict(zip(alignment.rejected, map(float, alignment.rejected_residuals))),
            'collinearity': alignment.collinearity,
            'planarity': alignment.planarity,
            'model': alignment.model}


def _timeline(scorer: Scorer, alignment: Optional[Alignment], relative_rmse):
    summary = scorer.summary()
    out = {key: summary[key] for key in SUMMARY_KEYS}
    out['relative_rmse'] = relative_rmse
    out['alignment'] = alignment_json(alignment)
    out['thresholds'] = scorer.by_threshold()
    out['reports_detail'] = [r.to_json() for r in sorted(scorer.results, key=lambda r: r.stamp_ns)]
    return out


def build_results(run, scorer: Scorer, alignment: Optional[Alignment], duration_s, length_m,
                  relative_rmse=None, final=None, length_reason=None, tf=None):
    """The results dictionary, key order as the contract gives it, then the extensions.

    `final`: (Scorer, Alignment, relative_rmse) of the final timeline, or None.
    `length_m` None (the length frames never appeared) goes with its `length_reason`;
    `tf`: what the TF source says about itself (`tf_repeated`, `tf_dropped`, ...),
    keys added as they are.
    """
    causal = _timeline(scorer, alignment, relative_rmse)
    out = {'run': run}
    for key in SUMMARY_KEYS:
        out[key] = causal[key]
    out['relative_rmse'] = relative_rmse
    out['mode'] = scorer.mode
    out['threshold'] = scorer.threshold
    out['duration_s'] = float(duration_s)
    out['length_m'] = None if length_m is None else float(length_m)
    out['alignment'] = causal['alignment']
    out['reports_detail'] = causal['reports_detail']
    out['thresholds'] = causal['thresholds']
    out['duplicates'] = scorer.summary()['duplicates']
    out['report_limit'] = scorer.report_limit or None
    out['length_reason'] = None if length_m is not None else (length_reason or 'not measured')
    out.update(tf or {})
    if final is not None:
        out['final'] = _timeline(*final)
    return out


def path_rows(samples, T_darpa_map) -> List[List[float]]:
    """The results' `path_darpa`: `[[t, x, y, z], ...]`, t the ROS time in seconds and
    x y z the robot's report frame in darpa (metres), from `samples` of
    (stamp_ns, position in the map frame) under the alignment `T_darpa_map` (4x4; the
    run's latest). [] without an alignment: the path is not yet in darpa."""
    if T_darpa_map is None:
        return []
    R = [[float(v) for v in row[:3]] for row in T_darpa_map[:3]]
    t = [float(row[3]) for row in T_darpa_map[:3]]
    out = []
    for stamp_ns, p in samples:
        x, y, z = (float(v) for v in p[:3])
        out.append([stamp_ns / 1e9] + [R[i][0] * x + R[i][1] * y + R[i][2] * z + t[i]
                                       for i in range(3)])
    return out


def write_json_atomic(path, data):
    """Write JSON so a reader (or a crash) never sees a half-written file."""
    write_text_atomic(path, json.dumps(data, indent=2) + '\n')


def read_results(path):
    """A results JSON file, checked to hold what Table I and the plot read.

    Raises SubtScoringError naming the file and the first key that is missing or of
    the wrong type (a hand-edited or foreign file must not end in a KeyError).
    """
    name = os.fspath(path) or "''"
    try:
        with open(path, 'r', encoding='utf-8') as f:
            data = json.load(f)
    except (OSError, ValueError) as e:  # UnicodeDecodeError and JSONDecodeError too
        raise SubtScoringError('%s: not a results JSON file (%s)' % (
            name, e.strerror if isinstance(e, OSError) and e.strerror else e)) from None
    problem = results_problem(data)
    if problem:
        raise SubtScoringError('%s: not a results JSON file (%s)' % (name, problem))
    return data


def _is_int(v):
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _detail_problem(detail, where):
    if not isinstance(detail, list):
        return '%s is not a list' % where
    for i, d in enumerate(detail):
        at = '%s[%d]' % (where, i)
        if not isinstance(d, dict):
            return '%s is not an object' % at
        checks = (('label', lambda v: isinstance(v, str), 'a string'),
                  ('time', _is_number, 'a number'),
                  ('position', lambda v: v is None or (isinstance(v, list) and len(v) == 3
                                                       and all(map(_is_number, v))),
                   'null or 3 numbers'),
                  ('gt_index', lambda v: v is None or (_is_int(v) and v >= 0),
                   'null or an integer >= 0'),
                  ('error', lambda v: v is None or _is_number(v), 'null or a number'),
                  ('scored', lambda v: isinstance(v, bool), 'true or false'))
        for key, ok, expected in checks:
            if key not in d:
                return '%s has no %r' % (at, key)
            if not ok(d[key]):
                return '%s.%s is %s, expected %s' % (at, key, json.dumps(d[key]), expected)
    return None


def results_problem(data) -> Optional[str]:
    """What keeps `data` from being a results dictionary Table I and the plot can read,
    or None."""
    if not isinstance(data, dict):
        return 'expected an object, got %s' % type(data).__name__
    checks = [('run', lambda v: isinstance(v, str), 'a string'),
              ('length_m', lambda v: v is None or _is_number(v), 'null or a number'),
              ('reports', lambda v: _is_int(v) and v >= 0, 'an integer >= 0')]
    checks += [(k, lambda v: _is_int(v) and v >= 0, 'an integer >= 0')
               for k in ('score', 'score_2d')]
    checks += [(k, lambda v: v is None or _is_number(v), 'null or a number')
               for k in SUMMARY_KEYS if k not in ('score', 'reports', 'score_2d')]
    for key, ok, expected in checks:
        if key not in data:
            return 'no %r' % key
        if not ok(data[key]):
            return '%r is %s, expected %s' % (key, json.dumps(data[key]), expected)
    if 'threshold' in data and not _is_number(data['threshold']):
        return "'threshold' is %s, expected a number" % json.dumps(data['threshold'])
    problem = _detail_problem(data.get('reports_detail'), 'reports_detail')
    if problem:
        return problem
    if 'map' in data:
        block = data['map']
        if not isinstance(block, dict):
            return "'map' is %s, expected an object" % json.dumps(block)
        for key in ('coverage', 'deviation'):
            if block.get(key) is not None and not _is_number(block.get(key)):
                return "'map.%s' is %s, expected null or a number" % (key, json.dumps(block[key]))
    blocks = [('path_darpa', data)]
    if isinstance(data.get('robots'), dict):
        blocks += [('robots.%s.path_darpa' % name, b) for name, b in data['robots'].items()
                   if isinstance(b, dict)]
    for where, block in blocks:
        rows = block.get('path_darpa')
        if rows is not None and not (isinstance(rows, list) and all(
                isinstance(r, list) and len(r) == 4 and all(_is_number(v) for v in r)
                for r in rows)):
            return '%r is not a list of [t, x, y, z], expected the robot\'s path' % where
    final = data.get('final')
    if final is not None:
        if not isinstance(final, dict):
            return "'final' is %s, expected an object" % json.dumps(final)
        problem = _detail_problem(final.get('reports_detail', []), 'final.reports_detail')
    return problem


class TimeseriesWriter:
    """Appends one line per matched report to the original's "rmse" file, synced each time."""

    def __init__(self, path):
        self.path = os.fspath(path)
        os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
        with open(self.path, 'w', encoding='utf-8') as f:
            f.write(timeseries_header() + '\n')

    def append(self, row: Sequence[Optional[float]]):
        with open(self.path, 'a', encoding='utf-8') as f:
            f.write(format_timeseries_row(row) + '\n')
            f.flush()
            os.fsync(f.fileno())


TABLE_COLUMNS = ('Run', 'Length', 'Algorithm', 'Score', 'RMSE', 'Min err', 'Max err')
#: With several robots in the table: a Robot column after Run (`team` for the team's row).
TEAM_TABLE_COLUMNS = ('Run', 'Robot', 'Length', 'Algorithm', 'Score', 'RMSE', 'Min err',
                      'Max err')
#: With a scored map in the table (results' "map" block): its coverage and deviation (%, at
#: the map's tolerance) after the other columns, on the 3-D row.
MAP_TABLE_COLUMNS = ('Coverage', 'Deviation')


def _metres(value):
    return '-' if value is None else '%.2f' % value


def _percent(value):
    return '-' if value is None else '%.1f%%' % value


def has_map(results: dict):
    """True when the results carry a scored map (a "map" block with its numbers)."""
    return isinstance(results.get('map'), dict)


def map_cells(results: dict):
    """[Coverage, Deviation] of a results dictionary's map ('-' without one)."""
    block = results.get('map') if has_map(results) else {}
    return [_percent(block.get('coverage')), _percent(block.get('deviation'))]


def _rows(results: dict, algorithm: str, run: str):
    length = '-' if results['length_m'] is None else '%.0f' % results['length_m']
    n = results['reports']
    return [
        [run, length, algorithm, '%d/%d' % (results['score'], n),
         _metres(results['rmse']), _metres(results['min_error']), _metres(results['max_error'])],
        [run, length, algorithm + '.2D', '%d/%d' % (results['score_2d'], n),
         _metres(results['rmse_2d']), _metres(results['min_error_2d']),
         _metres(results['max_error_2d'])],
    ]


def with_map_columns(rows_per_file: Sequence[Tuple[dict, List[List[str]]]]):
    """Every file's rows with the Coverage and Deviation columns added (the map's numbers
    on the first row of a file, '-' elsewhere) when any of the files scored a map; the rows
    unchanged otherwise."""
    if not any(has_map(results) for results, _ in rows_per_file):
        return [row for _, rows in rows_per_file for row in rows]
    out = []
    for results, rows in rows_per_file:
        for i, row in enumerate(rows):
            out.append(list(row) + (map_cells(results) if i == 0 else ['-', '-']))
    return out


def is_team(results: dict):
    """True for the results of several robots (see subt_scoring.core.team)."""
    return isinstance(results.get('robots'), dict) and 'team' in results


def table_rows(results: dict, algorithm: str, robot_column=None) -> List[List[str]]:
    """Table I rows for one results dictionary: the 3-D row and its `.2D` row; for a
    team, those of every robot and then the team's.

    `robot_column` (default: for a team) adds the Robot column after Run (`-` for a
    single robot's results, `team` for the team's rows); format them with
    `format_table(rows, fmt, TEAM_TABLE_COLUMNS)`.
    """
    team = is_team(results)
    if robot_column is None:
        robot_column = team
    if not team:
        rows = _rows(results, algorithm, results['run'])
        return [r[:1] + ['-'] + r[1:] for r in rows] if robot_column else rows
    rows = []
    for name, block in results['robots'].items():
        rows += [r[:1] + [name] + r[1:] for r in _rows(block, algorithm, results['run'])]
    rows += [r[:1] + ['team'] + r[1:] for r in _rows(results, algorithm, results['run'])]
    if not robot_column:
        rows = [[r[0] + ' (%s)' % r[1]] + r[2:] for r in rows]
    return rows


def format_table(rows: Sequence[Sequence[str]], fmt='markdown', columns=None):
    """Table I as Markdown (aligned columns), CSV or LaTeX (tabular body).

    `columns` defaults to TABLE_COLUMNS, or TEAM_TABLE_COLUMNS for rows with a Robot
    column."""
    if columns is None:
        width = len(rows[0]) if rows else len(TABLE_COLUMNS)
        for base in (TABLE_COLUMNS, TEAM_TABLE_COLUMNS):
            if width in (len(base), len(base) + len(MAP_TABLE_COLUMNS)):
                columns = base + (MAP_TABLE_COLUMNS if width > len(base) else ())
                break
        else:
            raise ValueError('table rows of %d cells match no Table I layout' % width)
    header = list(columns)
    if fmt == 'csv':
        return '\n'.join(','.join(r) for r in [header] + [list(r) for r in rows])
    if fmt == 'latex':
        spec = 'l' * (header.index('Score')) + 'r' * (len(header) - header.index('Score'))
        lines = [r'\begin{tabular}{%s}' % spec, r'\hline', ' & '.join(header) + r' \\',
                 r'\hline']
        lines += [' & '.join(c.replace('_', r'\_') for c in r) + r' \\' for r in rows]
        return '\n'.join(lines + [r'\hline', r'\end{tabular}'])
    if fmt != 'markdown':
        raise ValueError('table format must be markdown, csv or latex, not %r' % fmt)
    widths = [max(len(str(r[i])) for r in [header] + list(rows)) for i in range(len(header))]
    line = lambda cells: '| ' + ' | '.join(str(c).ljust(w) for c, w in zip(cells, widths)) + ' |'
    sep = '|' + '|'.join('-' * (w + 2) for w in widths) + '|'
    return '\n'.join([line(header), sep] + [line(r) for r in rows])
