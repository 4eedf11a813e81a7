"""`subt_score report`: a run's numbers as one HTML page a CI job keeps as an artifact.

One self-contained file: nothing is loaded from the network or from another file (no
script, no font, no image file: the plots are inline SVG). Everything needed to read it
is plain HTML tables and SVG drawn with presentation attributes (`fill`, `stroke`), so
it stays readable under the Content-Security-Policy Jenkins serves archived files with
(`sandbox; default-src 'none'; img-src 'self'; style-src 'self'`): that policy blocks
the page's one `<style>` element, which only arranges and colours, and a scored report
is told from a missed one by its shape and its words as well as by its colour.

What it shows for each results file: Table I's rows, every report (label, time, status,
distance to its surveyed artifact, the final timeline's distance), the error over time,
the robot's darpa-frame path with the reports (and the surveyed artifacts when given),
and with a scored map its top view on the survey (`map.top_view`) and coverage curve.
Two or more files: the same side by side after a comparison (each number, the change
from the first); a sweep's output folder: the runs x systems matrix first. A verdict
(`check.Verdict`) goes at the top. The provenance (tool version, the results' input
files and their SHA-256, the requirements) at the bottom. No ROS here.
"""

import html
import math
import os
from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

from .. import __version__
from .check import algorithm_of
from ..errors import SubtScoringError
from ..core.top_view import INLIER, OUTLIER, SURVEY, runs as top_view_runs
from ..core.results import (MAP_TABLE_COLUMNS, TABLE_COLUMNS, TEAM_TABLE_COLUMNS, has_map, is_team,
                            map_cells, read_results, table_rows, with_map_columns)

SCORED = '#17a317'
MISSED = '#d81b1b'
SURVEYED = '#2659ff'
PATH = '#404040'
GRID = '#dddddd'
TOP_VIEW = {SURVEY: '#c4c4c4', INLIER: '#4a78e8', OUTLIER: '#e03030'}
SERIES = ('#1f77b4', '#ff7f0e', '#2ca02c', '#9467bd', '#8c564b', '#e377c2')
WIDTH = 480          # SVG user units across every plot (it scales to the page: a phone
FONT = 16            # shows it at 3/4, a desktop at 3/2, so its text stays readable on both)

STYLE = """
body{font-family:system-ui,sans-serif;margin:0 auto;padding:0 .8rem 2rem;max-width:84rem;
color:#222;line-height:1.35}
h1{font-size:1.4rem}h2{font-size:1.2rem;margin-top:1.6rem}h3{font-size:1.05rem}
.scroll{overflow-x:auto}
table{border-collapse:collapse;margin:.4rem 0;font-variant-numeric:tabular-nums}
th,td{border:1px solid #ccc;padding:.2rem .45rem;text-align:right;white-space:nowrap}
th:first-child,td:first-child{text-align:left}
td.text{text-align:left;white-space:normal;min-width:14rem}
td.label{text-align:left}
td.wrap{white-space:normal;text-align:left}
.scored{color:#0f7a0f}.missed,.fail,.error{color:#b31212;font-weight:600}.pass{color:#0f7a0f}
svg{max-width:46rem;width:100%;height:auto;display:block}
.side{display:grid;grid-template-columns:repeat(auto-fit,minmax(min(100%,30rem),1fr));gap:1.2rem}
.verdict-fail{border-left:.4rem solid #b31212;padding-left:.6rem}
.verdict-pass{border-left:.4rem solid #0f7a0f;padding-left:.6rem}
footer{margin-top:2rem;font-size:.85rem;color:#555;word-break:break-all}
details{margin:.6rem 0}summary{cursor:pointer;font-weight:600}
"""


def _e(text):
    return html.escape(str(text), quote=True)


def _m(v, digits=2):
    return '-' if v is None else '%.*f' % (digits, v)


def _pct(v):
    return '-' if v is None else '%.1f%%' % v


def _n(v):
    """A coordinate in SVG user units, short."""
    return ('%.1f' % v).rstrip('0').rstrip('.')


@dataclass
class Entry:
    """One results file in the report: its `label` (Table I's Algorithm), the results,
    where it came from, and its anchor in the page."""
    label: str
    results: dict
    path: str
    anchor: str = ''
    title: str = ''


@dataclass
class SweepMatrix:
    """A sweep's output: its folder and cells (`sweep.read_output`)."""
    path: str
    cells: list = field(default_factory=list)


# ---------------------------------------------------------------------- plots

def nice_ticks(lo, hi, n=5):
    """Round tick values covering [lo, hi], about n of them."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        hi = lo + 1.0
    raw = (hi - lo) / max(1, n)
    mag = 10 ** math.floor(math.log10(raw))
    step = next(s * mag for s in (1, 2, 2.5, 5, 10) if s * mag >= raw)
    first = math.ceil(lo / step - 1e-9) * step
    out, v = [], first
    while v <= hi + step * 1e-9:
        out.append(round(v, 10))
        v += step
    return out


def _tick_text(v):
    return ('%.6g' % v) if abs(v) >= 1e-9 else '0'


class Plot:
    """An SVG plot: data (x, y) to user units, axes with ticks, and what is drawn."""

    def __init__(self, x_range, y_range, title, x_label, y_label, equal=False,
                 height=280, left=58, right=12, top=34, bottom=46):
        (x0, x1), (y0, y1) = x_range, y_range
        if x1 <= x0:
            x0, x1 = x0 - 1, x1 + 1
        if y1 <= y0:
            y0, y1 = y0 - 1, y1 + 1
        self.left, self.top = left, top
        pw = WIDTH - left - right
        if equal:  # one metre is as long across as up, the taller side within bounds
            ph = pw * (y1 - y0) / (x1 - x0)
            if ph > 2.2 * pw or ph < 0.45 * pw:
                ph = min(max(ph, 0.45 * pw), 2.2 * pw)
                scale = min(pw / (x1 - x0), ph / (y1 - y0))
                cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
                x0, x1 = cx - pw / scale / 2, cx + pw / scale / 2
                y0, y1 = cy - ph / scale / 2, cy + ph / scale / 2
            height = ph + top + bottom
        self.pw, self.ph = pw, height - top - bottom
        self.height = height
        self.xr, self.yr = (x0, x1), (y0, y1)
        self.title, self.x_label, self.y_label = title, x_label, y_label
        self.body: List[str] = []
        self.legend: List[Tuple[str, str]] = []

    def x(self, v):
        return self.left + (v - self.xr[0]) / (self.xr[1] - self.xr[0]) * self.pw

    def y(self, v):
        return self.top + (self.yr[1] - v) / (self.yr[1] - self.yr[0]) * self.ph

    def add(self, element):
        self.body.append(element)

    def polyline(self, points, colour, width=1.6, dash=None):
        if len(points) < 2:
            return
        pts = ' '.join('%s,%s' % (_n(self.x(a)), _n(self.y(b))) for a, b in points)
        self.add('<polyline points="%s" fill="none" stroke="%s" stroke-width="%g"%s/>' % (
            pts, colour, width, ' stroke-dasharray="%s"' % dash if dash else ''))

    def marker(self, x, y, kind, colour, tip='', size=5.5):
        """A point: `circle` (scored), `cross` (missed), `diamond` (surveyed), `ring`."""
        cx, cy = self.x(x), self.y(y)
        title = '<title>%s</title>' % _e(tip) if tip else ''
        if kind == 'circle':
            shape = '<circle cx="%s" cy="%s" r="%g" fill="%s" stroke="#000" stroke-width="0.6">' \
                    '%s</circle>' % (_n(cx), _n(cy), size, colour, title)
        elif kind == 'ring':
            shape = '<circle cx="%s" cy="%s" r="%g" fill="none" stroke="%s" stroke-width="1.4">' \
                    '%s</circle>' % (_n(cx), _n(cy), size, colour, title)
        elif kind == 'diamond':
            s = size
            shape = '<polygon points="%s,%s %s,%s %s,%s %s,%s" fill="%s">%s</polygon>' % (
                _n(cx), _n(cy - s), _n(cx + s), _n(cy), _n(cx), _n(cy + s), _n(cx - s), _n(cy),
                colour, title)
        else:
            s = size
            shape = '<path d="M%s %sL%s %sM%s %sL%s %s" stroke="%s" stroke-width="2.6">%s</path>' % (
                _n(cx - s), _n(cy - s), _n(cx + s), _n(cy + s), _n(cx - s), _n(cy + s),
                _n(cx + s), _n(cy - s), colour, title)
        self.add(shape)

    def text(self, x, y, text, colour='#222', size=FONT - 3, dx=6, dy=-5):
        """A label beside the point (x, y), or left of it when it would run off the plot."""
        px, anchor = self.x(x) + dx, ''
        if px + 0.6 * size * len(str(text)) > self.left + self.pw:
            px, anchor = self.x(x) - dx, ' text-anchor="end"'
        self.add('<text x="%s" y="%s" font-size="%g" fill="%s"%s>%s</text>' % (
            _n(px), _n(self.y(y) + dy), size, colour, anchor, _e(text)))

    def rect(self, x, y, w, h, colour):
        """A rectangle of data coordinates (x, y its lowest corner), a little larger than
        its cell so that neighbours leave no anti-aliased seam between them."""
        x0, x1, y1, y0 = self.x(x), self.x(x + w), self.y(y), self.y(y + h)
        self.add('<rect x="%s" y="%s" width="%s" height="%s" fill="%s"/>' % (
            _n(x0 - 0.2), _n(y0 - 0.2), _n(max(x1 - x0, 0.6) + 0.4), _n(max(y1 - y0, 0.6) + 0.4),
            colour))

    def _legend_rows(self):
        """The legend's items in rows that fit the plot's width: [[(x, label, swatch)]]."""
        rows, row, x = [], [], self.left
        for label, swatch in self.legend:
            width = 0.56 * (FONT - 3) * len(label) + 26
            if row and x + width > self.left + self.pw:
                rows.append(row)
                row, x = [], self.left
            row.append((x, label, swatch))
            x += width
        return rows + ([row] if row else [])

    def svg(self, caption):
        """The plot as an inline <svg>, the legend in rows under the axis label."""
        legend = self._legend_rows()
        height = self.height + 20 * len(legend)
        out = ['<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 %d %s" width="100%%" '
               'role="img" font-family="sans-serif">' % (WIDTH, _n(height)),
               '<title>%s</title>' % _e(caption),
               '<rect x="0" y="0" width="%d" height="%s" fill="#ffffff"/>' % (WIDTH, _n(height))]
        x0, y0, x1, y1 = self.left, self.top, self.left + self.pw, self.top + self.ph
        for v in nice_ticks(*self.xr, n=5):
            if self.xr[0] <= v <= self.xr[1]:
                px = self.x(v)
                out.append('<line x1="%s" y1="%s" x2="%s" y2="%s" stroke="%s"/>' % (
                    _n(px), _n(y0), _n(px), _n(y1), GRID))
                out.append('<text x="%s" y="%s" font-size="%d" text-anchor="middle" '
                           'fill="#333">%s</text>' % (_n(px), _n(y1 + 17), FONT - 3, _tick_text(v)))
        for v in nice_ticks(*self.yr, n=5):
            if self.yr[0] <= v <= self.yr[1]:
                py = self.y(v)
                out.append('<line x1="%s" y1="%s" x2="%s" y2="%s" stroke="%s"/>' % (
                    _n(x0), _n(py), _n(x1), _n(py), GRID))
                out.append('<text x="%s" y="%s" font-size="%d" text-anchor="end" '
                           'fill="#333">%s</text>' % (_n(x0 - 5), _n(py + 5), FONT - 3,
                                                      _tick_text(v)))
        out.append('<svg x="%s" y="%s" width="%s" height="%s" viewBox="%s %s %s %s" '
                   'overflow="hidden">' % (_n(x0), _n(y0), _n(self.pw), _n(self.ph), _n(x0),
                                           _n(y0), _n(self.pw), _n(self.ph)))
        out += self.body
        out.append('</svg>')
        out.append('<rect x="%s" y="%s" width="%s" height="%s" fill="none" stroke="#888"/>' % (
            _n(x0), _n(y0), _n(self.pw), _n(self.ph)))
        out.append('<text x="%s" y="%s" font-size="%d" text-anchor="middle" fill="#222">%s'
                   '</text>' % (_n((x0 + x1) / 2), _n(self.height - 10), FONT - 1,
                                _e(self.x_label)))
        out.append('<text x="14" y="%s" font-size="%d" text-anchor="middle" fill="#222" '
                   'transform="rotate(-90 14 %s)">%s</text>' % (
                       _n((y0 + y1) / 2), FONT - 1, _n((y0 + y1) / 2), _e(self.y_label)))
        out.append('<text x="%s" y="24" font-size="%d" font-weight="bold" fill="#222">%s'
                   '</text>' % (_n(x0), FONT, _e(self.title)))
        for k, row in enumerate(legend):
            y = self.height + 20 * k + 6
            for x, label, swatch in row:
                out.append(swatch.replace('{X}', _n(x + 6)).replace('{Y}', _n(y - 5)))
                out.append('<text x="%s" y="%s" font-size="%d" fill="#222">%s</text>' % (
                    _n(x + 15), _n(y), FONT - 3, _e(label)))
        out.append('</svg>')
        return '\n'.join(out)


def _swatch(kind, colour):
    """A legend's sample of a marker; {X} {Y} are replaced by its place."""
    shape = {
        'circle': '<circle r="4.5" fill="%s" stroke="#000" stroke-width="0.6"/>',
        'cross': '<path d="M-4 -4L4 4M-4 4L4 -4" stroke="%s" stroke-width="2.4"/>',
        'diamond': '<polygon points="0,-5 5,0 0,5 -5,0" fill="%s"/>',
        'rect': '<rect x="-4.5" y="-4.5" width="9" height="9" fill="%s"/>',
        'line': '<line x1="-6" y1="0" x2="6" y2="0" stroke="%s" stroke-width="2.5"/>',
    }[kind] % colour
    return '<g transform="translate({X} {Y})">%s</g>' % shape


def _detail(results):
    return [d for d in results.get('reports_detail') or [] if isinstance(d, dict)]


def _t0(results):
    """The run's first time in the results (s): its first path sample or report."""
    times = [d['time'] for d in _detail(results)]
    for path in _paths(results):
        if path:
            times.append(path[0][0])
    return min(times) if times else 0.0


def _paths(results):
    """The robot paths (lists of [t, x, y, z]): every robot's for a team."""
    blocks = list(results['robots'].values()) if is_team(results) else [results]
    return [b.get('path_darpa') or [] for b in blocks if isinstance(b, dict)]


def error_plot(series: Sequence[Tuple[str, dict]], title='error of each report over time'):
    """Each matched report's distance to its surveyed artifact against time since the
    run began: a filled circle when scored, a cross when missed, the threshold dashed;
    several results: one colour each."""
    pts = []
    for label, results in series:
        t0 = _t0(results)
        pts.append([(d['time'] - t0, d['error'], bool(d['scored']), i + 1, d['label'])
                    for i, d in enumerate(_detail(results)) if d.get('error') is not None])
    thresholds = [r.get('threshold') for _, r in series if r.get('threshold') is not None]
    t_max = max([p[0] for ps in pts for p in ps] + [1.0])
    e_max = max([p[1] for ps in pts for p in ps] + [max(thresholds or [5.0])])
    plot = Plot((0.0, t_max * 1.04), (0.0, e_max * 1.1), title, 'time since the run began (s)',
                'error (m)')
    for th in sorted(set(thresholds)):
        plot.polyline([(0.0, th), (plot.xr[1], th)], '#888', 1.2, dash='6 4')
        plot.text(0.0, th, 'threshold %g m' % th, '#666', dx=4, dy=-4)
    several = len(series) > 1
    for k, ps in enumerate(pts):
        colour_of = (lambda scored: SERIES[k % len(SERIES)]) if several else \
            (lambda scored: SCORED if scored else MISSED)
        for t, err, scored, index, label in ps:
            plot.marker(t, err, 'circle' if scored else 'cross', colour_of(scored),
                        '#%d %s at %.1f s: %.2f m, %s' % (index, label, t, err,
                                                         'scored' if scored else 'missed'))
            if not several:
                plot.text(t, err, '%d' % index, dy=-7)
    if several:
        for k, (label, _) in enumerate(series):
            plot.legend.append((label, _swatch('circle', SERIES[k % len(SERIES)])))
        plot.legend.append(('cross: missed', _swatch('cross', '#444')))
    else:
        plot.legend = [('scored', _swatch('circle', SCORED)), ('missed', _swatch('cross', MISSED))]
    return plot.svg(title)


def path_plot(results: dict, ground_truth=(), title='darpa frame, from above'):
    """The robot's path in darpa with the reports (numbered as in the table), the
    surveyed artifacts when given (a line from each report to its artifact), and the
    map's top view under them when the run scored one."""
    xs, ys = [], []
    paths = _paths(results)
    for path in paths:
        xs += [p[1] for p in path]
        ys += [p[2] for p in path]
    placed = [(i + 1, d) for i, d in enumerate(_detail(results)) if d.get('position')]
    xs += [d['position'][0] for _, d in placed]
    ys += [d['position'][1] for _, d in placed]
    gt = list(ground_truth)
    xs += [p.position[0] for p in gt]
    ys += [p.position[1] for p in gt]
    top = (results.get('map') or {}).get('top_view') if has_map(results) else None
    cells = top_view_runs(top) if top else []
    if top and not xs:
        xs += [c[1] for c in cells] + [c[1] + c[3] for c in cells]
        ys += [c[2] for c in cells] + [c[2] + c[4] for c in cells]
    if not xs:
        return ''
    pad = max(4.0, 0.05 * max(max(xs) - min(xs), max(ys) - min(ys)))
    plot = Plot((min(xs) - pad, max(xs) + pad), (min(ys) - pad, max(ys) + pad), title,
                'x (darpa, m)', 'y (darpa, m)', equal=True)
    for char, x, y, w, h in cells:
        plot.rect(x, y, w, h, TOP_VIEW[char])
    for path in paths:
        plot.polyline([(p[1], p[2]) for p in path], PATH, 1.4)
    for p in gt:
        plot.marker(p.position[0], p.position[1], 'diamond', SURVEYED, 'surveyed %s' % p.label)
    for index, d in placed:
        x, y = d['position'][0], d['position'][1]
        colour = SCORED if d['scored'] else MISSED
        if d.get('gt_index') is not None and d['gt_index'] < len(gt):
            q = gt[d['gt_index']].position
            plot.polyline([(x, y), (q[0], q[1])], colour, 1.2)
        err = d.get('error')
        plot.marker(x, y, 'circle' if d['scored'] else 'cross', colour,
                    '#%d %s: %s' % (index, d['label'], (d.get('status') or '') + (
                        ', %.2f m' % err if err is not None else '')))
        plot.text(x, y, '%d' % index)
    plot.legend = [('path', _swatch('line', PATH)), ('scored', _swatch('circle', SCORED)),
                   ('missed', _swatch('cross', MISSED))]
    if gt:
        plot.legend.append(('surveyed', _swatch('diamond', SURVEYED)))
    if cells:
        plot.legend += [('survey', _swatch('rect', TOP_VIEW[SURVEY])),
                        ('map', _swatch('rect', TOP_VIEW[INLIER])),
                        ('map astray', _swatch('rect', TOP_VIEW[OUTLIER]))]
    return plot.svg(title)


def coverage_plot(block: dict):
    """The map's coverage and deviation (%) against the tolerance (m)."""
    curve = [c for c in block.get('curve') or [] if isinstance(c, dict)]
    if not curve:
        return ''
    t_max = max(c['tolerance_m'] for c in curve)
    plot = Plot((0.0, t_max * 1.05), (0.0, 100.0), 'coverage and deviation by tolerance',
                'tolerance (m)', '% of points', height=260)
    for name, colour, kind in (('coverage', TOP_VIEW[INLIER], 'circle'),
                               ('deviation', TOP_VIEW[OUTLIER], 'cross')):
        pts = [(c['tolerance_m'], c[name]) for c in curve if c.get(name) is not None]
        plot.polyline(pts, colour, 1.8)
        for t, v in pts:
            plot.marker(t, v, kind, colour, '%s at %g m: %.1f%%' % (name, t, v), size=4.5)
            plot.text(t, v, '%.1f' % v, colour, dy=-8)
        plot.legend.append((name, _swatch(kind, colour)))
    tol = block.get('tolerance_m')
    if tol is not None:
        plot.polyline([(tol, 0.0), (tol, 100.0)], '#888', 1.2, dash='6 4')
    return plot.svg('coverage and deviation by tolerance')


# ---------------------------------------------------------------------- tables

def _table(header, rows, classes=None, caption=''):
    out = ['<div class="scroll"><table>']
    if caption:
        out.append('<caption>%s</caption>' % _e(caption))
    out.append('<thead><tr>%s</tr></thead><tbody>' % ''.join('<th>%s</th>' % _e(h)
                                                            for h in header))
    for i, row in enumerate(rows):
        cls = (classes or {}).get(i, {})
        out.append('<tr>%s</tr>' % ''.join(
            '<td%s>%s</td>' % (' class="%s"' % cls[j] if j in cls else '', cell)
            for j, cell in enumerate(row)))
    out.append('</tbody></table></div>')
    return '\n'.join(out)


def table_i(entries: Sequence[Entry]):
    """Table I's rows of every results file (HTML)."""
    robot_column = any(is_team(e.results) for e in entries)
    rows = with_map_columns([(e.results, table_rows(e.results, e.label, robot_column))
                             for e in entries])
    columns = list(TEAM_TABLE_COLUMNS if robot_column else TABLE_COLUMNS)
    if rows and len(rows[0]) > len(columns):
        columns += list(MAP_TABLE_COLUMNS)
    return _table(columns, [[_e(c) for c in r] for r in rows])


def reports_table(results: dict):
    """Every report: number, label, time, status, distance (3D, 2D, final), its
    surveyed artifact, the reason it did not score."""
    detail = _detail(results)
    final = _detail(results['final']) if isinstance(results.get('final'), dict) else []
    team = is_team(results)
    t0 = _t0(results)
    header = ['#', 'label'] + (['robot'] if team else []) + [
        'time (s)', 'verdict', 'error (m)', '2D error (m)', 'final error (m)', 'surveyed #',
        'reason']
    rows, classes = [], {}
    for i, d in enumerate(detail):
        status = d.get('status') or ('scored' if d.get('scored') else 'missed')
        verdict = 'scored' if d.get('scored') else status
        f = final[i] if i < len(final) else {}
        row = [str(i + 1), _e(d['label'])] + ([_e(d.get('robot', ''))] if team else []) + [
            '%.1f' % (d['time'] - t0), _e(verdict), _m(d.get('error')), _m(d.get('error_2d')),
            _m(f.get('error')), '-' if d.get('gt_index') is None else str(d['gt_index']),
            _e(d.get('reason') or '')]
        col = 4 if team else 3            # the verdict, then the error
        verdict_class = 'scored' if d.get('scored') else 'missed'
        classes[i] = {1: 'label', col: verdict_class, col + 1: verdict_class,
                      len(row) - 1: 'text'}
        rows.append(row)
    return _table(header, rows, classes)


def summary_list(results: dict):
    """The headline numbers of one results file, as a small table."""
    n = results['reports']
    rows = [('score', '%d/%d' % (results['score'], n)), ('RMSE', _m(results['rmse']) + ' m'),
            ('min / max error', '%s / %s m' % (_m(results['min_error']),
                                               _m(results['max_error']))),
            ('2D score, RMSE', '%d/%d, %s m' % (results['score_2d'], n, _m(results['rmse_2d']))),
            ('relative RMSE', _m(results.get('relative_rmse')) + ' m'),
            ('length, duration', '%s m, %s s' % (_m(results.get('length_m'), 0),
                                                 _m(results.get('duration_s'), 0))),
            ('mode, threshold', '%s, %s m' % (results.get('mode', '-'),
                                              _m(results.get('threshold'), 1)))]
    if isinstance(results.get('final'), dict):
        f = results['final']
        rows.append(('final timeline', '%d/%d, RMSE %s m' % (f.get('score', 0), n,
                                                             _m(f.get('rmse')))))
    if has_map(results):
        cov, dev = map_cells(results)
        rows.append(('map coverage, deviation', '%s, %s at %s m' % (
            cov, dev, _m(results['map'].get('tolerance_m'), 1))))
    if isinstance(results.get('slam_input'), dict):
        s = results['slam_input']
        rows.append(('SLAM input dropped', '%s of %s scans' % (s.get('dropped', '-'),
                                                               s.get('scans', '-'))))
    if 'tf_dropped' in results:
        rows.append(('TF dropped', {True: 'yes', False: 'no', None: 'unknown'}.get(
            results['tf_dropped'], str(results['tf_dropped']))))
    return _table(['', results.get('run', '')], [[_e(a), _e(b)] for a, b in rows],
                  {i: {1: 'wrap'} for i in range(len(rows))})


COMPARED = (('score', 'score', '%d'), ('reports', 'reports', '%d'), ('RMSE (m)', 'rmse', '%.2f'),
            ('min error (m)', 'min_error', '%.2f'), ('max error (m)', 'max_error', '%.2f'),
            ('2D score', 'score_2d', '%d'), ('2D RMSE (m)', 'rmse_2d', '%.2f'),
            ('relative RMSE (m)', 'relative_rmse', '%.2f'), ('length (m)', 'length_m', '%.0f'),
            ('duration (s)', 'duration_s', '%.0f'))


def comparison_table(entries: Sequence[Entry]):
    """The headline numbers of every file side by side, and each one's change from the
    first (the baseline)."""
    def value(results, key):
        if key.startswith('map.'):
            block = results.get('map') if has_map(results) else None
            return None if block is None else block.get(key[4:])
        v = results.get(key)
        return v if isinstance(v, (int, float)) and not isinstance(v, bool) else None
    keys = list(COMPARED)
    if any(has_map(e.results) for e in entries):
        keys += [('coverage (%)', 'map.coverage', '%.1f'), ('deviation (%)', 'map.deviation',
                                                             '%.1f')]
    header = [''] + ['%s: %s' % (e.label, e.results.get('run', '')) for e in entries] + [
        'change (%s - %s)' % (entries[-1].label, entries[0].label)]
    rows = []
    for name, key, fmt in keys:
        vals = [value(e.results, key) for e in entries]
        first, last = vals[0], vals[-1]
        change = '-' if first is None or last is None else (fmt.replace('%', '%+') % (last - first))
        rows.append([_e(name)] + ['-' if v is None else fmt % v for v in vals] + [change])
    return _table(header, rows)


def report_comparison(entries: Sequence[Entry]):
    """Report by report, when every file holds the same reports (same labels in the
    same order): each one's error and verdict in every file."""
    details = [_detail(e.results) for e in entries]
    labels = [[d['label'] for d in ds] for ds in details]
    if not details[0] or any(ls != labels[0] for ls in labels):
        return ''
    header = ['#', 'label'] + ['%s error (m)' % e.label for e in entries]
    rows, classes = [], {}
    for i, d in enumerate(details[0]):
        row = [str(i + 1), _e(d['label'])]
        classes[i] = {}
        for k, ds in enumerate(details):
            r = ds[i]
            row.append('%s %s' % (_m(r.get('error')), 'scored' if r.get('scored') else _e(
                r.get('status') or 'missed')))
            classes[i][k + 2] = 'scored' if r.get('scored') else 'missed'
        rows.append(row)
    return _table(header, rows, classes)


def verdict_section(verdict):
    code = verdict.code
    cls = 'verdict-pass' if code == 0 else 'verdict-fail'
    head = {0: 'passed', 1: 'FAILED', 2: 'NOT CHECKED'}[code]
    rows, classes = [], {}
    for i, o in enumerate(verdict.outcomes):
        rows.append([{'pass': 'ok', 'fail': 'FAIL', 'error': 'ERROR'}[o.status], _e(o.name),
                     _e(o.message)])
        classes[i] = {0: o.status, 2: 'wrap'}
    return '<section id="verdict" class="%s"><h2>Verdict: %s</h2>\n%s\n</section>' % (
        cls, head, _table(['', 'requirement', 'value, limit, margin'], rows, classes))


def matrix_table(sweep: SweepMatrix, anchors):
    """A sweep's runs x systems: each cell's score, RMSE (and map coverage), or why it
    failed; a cell links to its section below."""
    runs, systems = [], []
    for c in sweep.cells:
        if c.run not in runs:
            runs.append(c.run)
        if c.system not in systems:
            systems.append(c.system)
    by = {(c.run, c.system): c for c in sweep.cells}
    rows, classes = [], {}
    for i, run in enumerate(runs):
        row, classes[i] = [_e(run)], {}
        for j, system in enumerate(systems):
            c = by.get((run, system))
            if c is None:
                row.append('')
            elif c.results is None:
                row.append('failed: %s' % _e(c.problem))
                classes[i][j + 1] = 'fail text'
            else:
                r = c.results
                text = '%d/%d, %s m' % (r['score'], r['reports'], _m(r['rmse']))
                if has_map(r):
                    text += ', %s' % map_cells(r)[0]
                row.append('<a href="#%s">%s</a>' % (anchors[(run, system)], _e(text)))
        rows.append(row)
    return _table(['run'] + [_e(s) for s in systems], rows, classes,
                  caption='score, RMSE (and map coverage) of every run with every system')


# ---------------------------------------------------------------------- the page

def run_section(entry: Entry, ground_truth=()):
    r = entry.results
    parts = ['<section class="run" id="%s">' % entry.anchor,
             '<h2>%s</h2>' % _e(entry.title or '%s: %s' % (entry.label, r.get('run', ''))),
             summary_list(r), '<h3>Reports</h3>', reports_table(r),
             '<h3>Error over time</h3>', error_plot([(entry.label, r)]),
             '<h3>Path and reports</h3>', path_plot(r, ground_truth) or
             '<p>No path and no placed report in the results.</p>']
    if has_map(r):
        block = r['map']
        parts += ['<h3>Map on the survey</h3>',
                  '<p>%s: coverage %s and deviation %s at %s m (%s map points, %s surveyed '
                  'points).</p>' % (_e(block.get('source', 'map')), *[_e(c) for c in map_cells(r)],
                                    _m(block.get('tolerance_m'), 1), block.get('points', '-'),
                                    block.get('ground_truth_points', '-')),
                  coverage_plot(block),
                  _table(['tolerance (m)', 'coverage', 'deviation'], [
                      ['%g' % c['tolerance_m'], _pct(c.get('coverage')), _pct(c.get('deviation'))]
                      for c in block.get('curve') or [] if isinstance(c, dict)])]
        if not block.get('top_view'):
            parts.append('<p>(These results carry no top view of the map: scored before '
                         'the results had one.)</p>')
    parts.append('</section>')
    return '\n'.join(parts)


def provenance_footer(entries: Sequence[Entry], verdict=None, sweep=None):
    lines = ['<footer id="provenance"><h2>Provenance</h2>',
             '<p>This page: subt_scoring %s (subt_score report).</p><ul>' % _e(__version__)]
    if sweep is not None:
        lines.append('<li>sweep output %s</li>' % _e(sweep.path))
    for e in entries:
        prov = e.results.get('provenance')
        if isinstance(prov, dict):
            files = ''.join('<li>%s: %s, sha256 %s</li>' % (
                _e(f.get('role', '')), _e(f.get('name', '')), _e(f.get('sha256') or 'unreadable'))
                for f in prov.get('files') or [] if isinstance(f, dict))
            lines.append('<li>%s: written by %s %s<ul>%s</ul></li>' % (
                _e(e.path), _e(prov.get('tool', '')), _e(prov.get('version', '')), files))
        else:
            lines.append('<li>%s: no provenance (written before results carried it)</li>'
                         % _e(e.path))
    lines.append('</ul>')
    if verdict is not None:
        lines.append('<p>Requirements applied%s:</p><ul>%s</ul>' % (
            ' (baseline %s)' % _e(verdict.baseline.path) if verdict.baseline else '',
            ''.join('<li><code>%s</code></li>' % _e(t) for t in verdict.texts)))
    else:
        lines.append('<p>Requirements applied: none.</p>')
    lines.append('</footer>')
    return '\n'.join(lines)


def render(entries: Sequence[Entry], ground_truth=(), verdict=None,
           sweep: Optional[SweepMatrix] = None, title=None) -> str:
    """The whole page: the verdict, Table I, the comparison (two or more files) or the
    sweep's matrix, every file's section, the provenance."""
    entries = list(entries)
    for i, e in enumerate(entries):
        e.anchor = e.anchor or 'run-%d' % (i + 1)
    runs = sorted({e.results.get('run', '') for e in entries})
    title = title or 'SLAM score report: %s' % ', '.join(runs)
    body = ['<header><h1>%s</h1><p>%s</p></header>' % (_e(title), _e(
        ' | '.join('%s on %s' % (e.label, e.results.get('run', '')) for e in entries)))]
    if verdict is not None:
        body.append(verdict_section(verdict))
    if sweep is not None:
        anchors = {(c.run, c.system): 'cell-%d' % i for i, c in enumerate(sweep.cells)}
        body += ['<section id="matrix"><h2>Runs x systems</h2>',
                 matrix_table(sweep, anchors), '</section>']
    if entries:
        body += ['<section id="table-i"><h2>Table I</h2>', table_i(entries), '</section>']
    if len(entries) > 1 and sweep is None:
        body += ['<section id="compare"><h2>Side by side (change from the first)</h2>',
                 comparison_table(entries), report_comparison(entries),
                 error_plot([(e.label, e.results) for e in entries],
                            'error of each report over time, every file'), '</section>']
    if sweep is not None:
        for e in entries:
            body.append('<details><summary>%s</summary>\n%s\n</details>' % (
                _e(e.title), run_section(e, ground_truth)))
    elif len(entries) > 1:
        body.append('<div class="side">%s</div>' % '\n'.join(run_section(e, ground_truth)
                                                            for e in entries))
    elif entries:
        body.append(run_section(entries[0], ground_truth))
    body.append(provenance_footer(entries, verdict, sweep))
    return ('<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            '<meta name="generator" content="subt_scoring %s">\n<title>%s</title>\n'
            '<style>%s</style>\n</head>\n<body>\n%s\n</body>\n</html>\n' % (
                _e(__version__), _e(title), STYLE, '\n'.join(body)))


def split_spec(spec):
    """RESULTS[=LABEL] -> (path, label): a path that exists is taken whole."""
    if os.path.exists(spec) or '=' not in spec:
        return spec, ''
    path, _, label = spec.rpartition('=')
    return path, label


def entries_of(specs: Sequence[str]):
    """(entries, sweep) of the command line's RESULTS[=LABEL] arguments: results files,
    or one sweep's output folder. SubtScoringError naming a file that cannot be read."""
    specs = [split_spec(s) for s in specs]
    folders = [path for path, _ in specs if os.path.isdir(path)]
    if not folders:
        entries = []
        for path, label in specs:
            results = read_results(path)
            stem = os.path.basename(path)
            stem = stem[:-5] if stem.endswith('.json') else stem
            entries.append(Entry(label or algorithm_of(results, stem), results, path))
        return entries, None
    if len(specs) > 1:
        raise SubtScoringError('%s: a sweep\'s output folder is reported alone' % folders[0])
    from .sweep import read_output
    path = folders[0]
    cells = read_output(path)
    entries = [Entry(c.system, c.results, os.path.join(path, 'cells', c.run, c.directory,
                                                       'results.json'),
                     anchor='cell-%d' % i, title='%s with %s' % (c.run, c.system))
               for i, c in enumerate(cells) if c.results is not None]
    return entries, SweepMatrix(path, cells)


def write_report(out_path, specs: Sequence[str], ground_truth=None, verdict=None, title=None):
    """Read the results (`entries_of`), the surveyed artifacts file `ground_truth` (or
    None) and write the page to `out_path` atomically; returns the entries drawn."""
    from ..atomic import write_text_atomic
    from ..formats import read_ground_truth
    entries, sweep = entries_of(specs)
    gt = read_ground_truth(ground_truth) if ground_truth else ()
    write_text_atomic(out_path, render(entries, gt, verdict, sweep, title))
    return entries
