"""`subt_score report`: one self-contained HTML page (subt_scoring.offline.report).

The page is parsed here (html.parser) and held to what the CSP Jenkins serves archived
files with lets through: no script, no event handler, no style attribute, nothing
fetched (no src, no link but to the page's own anchors, no data: URL). Its numbers are
the results files' (read here with json and formatted here) and the plots hold one
marker per report. test_report_browser.py renders it in Chromium.
"""

import json
import os
import re
import subprocess
import sys
from html.parser import HTMLParser

import pytest

from subt_scoring import __version__
from subt_scoring.offline.report import nice_ticks, render, Entry
from subt_scoring.core.top_view import runs as top_view_runs, top_view

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(REPO, 'scripts', 'subt_score')
ART = os.path.join(REPO, 'artifacts')
GT = os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt')
FIDUCIALS = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')
BAGS = [os.path.join(ART, n) for n in ('sample_sr.bag', 'sample_sr_map.bag', 'sr_course_cloud.pcd',
                                       'sr_team.bag')]

needs_bags = pytest.mark.skipif(not all(map(os.path.exists, BAGS)),
                                reason='the sample bags are made by make bags')


def cli(*args):
    return subprocess.run([sys.executable, SCRIPT] + [str(a) for a in args],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=300)


class Page(HTMLParser):
    """Every element (tag, attributes), the text outside <style>, and each table's rows."""

    def __init__(self, text):
        super().__init__(convert_charrefs=True)
        self.elements, self.texts, self.tables = [], [], []
        self._in_style = False
        self._row = None
        self._cell = None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        self.elements.append((tag, dict(attrs)))
        self._in_style = tag == 'style'
        if tag == 'table':
            self.tables.append([])
        elif tag == 'tr':
            self._row = []
        elif tag in ('td', 'th'):
            self._cell = []

    def handle_endtag(self, tag):
        if tag in ('td', 'th') and self._cell is not None:
            self._row.append(''.join(self._cell).strip())
            self._cell = None
        elif tag == 'tr' and self._row is not None:
            self.tables[-1].append(self._row)
            self._row = None
        elif tag == 'style':
            self._in_style = False

    def handle_data(self, data):
        if not self._in_style:
            self.texts.append(data)
            if self._cell is not None:
                self._cell.append(data)

    def tags(self, name):
        return [a for t, a in self.elements if t == name]

    def rows_with(self, first_cell):
        return [r for t in self.tables for r in t if r and r[0] == first_cell]


def assert_csp_safe(text):
    """What the CSP `sandbox; default-src 'none'; img-src 'self'; style-src 'self'` blocks
    or what would fetch something is not in the page."""
    page = Page(text)
    tags = {t for t, _ in page.elements}
    assert not tags & {'script', 'img', 'iframe', 'object', 'embed', 'link', 'image', 'use',
                       'foreignobject', 'video', 'audio', 'form', 'base'}, tags
    for tag, attrs in page.elements:
        assert 'style' not in attrs, (tag, attrs)
        assert not any(a.startswith('on') for a in attrs), (tag, attrs)
        assert 'src' not in attrs and 'srcset' not in attrs, (tag, attrs)
        if 'href' in attrs:
            assert attrs['href'].startswith('#'), attrs
        if 'xmlns' in attrs:
            assert attrs['xmlns'] == 'http://www.w3.org/2000/svg'
    assert 'data:' not in text and 'url(' not in text and '@import' not in text
    assert 'http://' not in text.replace('http://www.w3.org/2000/svg', '')
    assert 'https://' not in text
    assert len(page.tags('style')) == 1
    return page


@pytest.fixture(scope='module')
def scored(tmp_path_factory):
    """The sample run scored offline with its map (the survey stand-in), and the
    two-robot run; their results files."""
    tmp = tmp_path_factory.mktemp('report')
    if not all(map(os.path.exists, BAGS)):
        pytest.skip('the sample bags are made by make bags')
    single = tmp / 'sample_sr.json'
    p = cli('score', '--bag', BAGS[0], '--odom-only', '--ground-truth', GT, '--fiducials',
            FIDUCIALS, '--artifacts', os.path.join(ART, 'sample_sr.bag.artifacts'), '--json',
            single, '--ground-truth-cloud', BAGS[2], '--cloud-bag', BAGS[1], '--cloud-topic',
            '/slam/map')
    assert p.returncode == 0, p.stderr
    team = tmp / 'sr_team.json'
    p = cli('score', '--bag', BAGS[3], '--odom-only', '--ground-truth', GT, '--fiducials',
            FIDUCIALS, '--robot', 'chinook:' + os.path.join(ART, 'sr_team.chinook.artifacts'),
            '--robot', 'husky:' + os.path.join(ART, 'sr_team.husky.artifacts'), '--json', team)
    assert p.returncode == 0, p.stderr
    return {'single': str(single), 'team': str(team), 'tmp': tmp}


def metres(v):
    return '-' if v is None else '%.2f' % v


@needs_bags
def test_one_run_page(scored):
    out = scored['tmp'] / 'one.html'
    p = cli('report', scored['single'], '--ground-truth', GT, '-o', out)
    assert p.returncode == 0, p.stderr
    text = out.read_text()
    page = assert_csp_safe(text)
    data = json.loads(open(scored['single']).read())
    # Table I's row, formatted here from the JSON
    row = page.rows_with(data['run'])[0]
    assert row[2:7] == ['Odometry', '%d/%d' % (data['score'], data['reports']),
                        metres(data['rmse']), metres(data['min_error']), metres(data['max_error'])]
    assert row[7] == '%.1f%%' % data['map']['coverage']
    # every report: its number, label, verdict and distance
    detail = data['reports_detail']
    for i, d in enumerate(detail):
        r = [r for r in page.rows_with(str(i + 1)) if len(r) == 9][0]
        assert r[1] == d['label'] and r[3] == ('scored' if d['scored'] else d['status'])
        assert r[4] == metres(d['error']) and r[6] == metres(data['final']['reports_detail'][i]['error'])
    svgs = page.tags('svg')
    assert len([s for s in svgs if 'viewbox' in s and s.get('role') == 'img']) == 3  # error, path, curve
    matched = [d for d in detail if d['error'] is not None]
    placed = [d for d in detail if d['position'] is not None]
    # scored reports are green circles, missed ones red crosses (in the error plot and on
    # the path)
    filled = [a for a in page.tags('circle') if a.get('fill') == '#17a317' and 'cx' in a]
    assert len(filled) == sum(d['scored'] for d in matched) + sum(d['scored'] for d in placed)
    # the surveyed artifacts on the path: one diamond each
    gt_lines = [ln for ln in open(GT).read().splitlines() if ln.strip() and not ln.startswith('#')]
    assert len([a for a in page.tags('polygon') if a.get('fill') == '#2659ff'
                and not a['points'].startswith('0,-5 ')]) == len(gt_lines)   # (not the legend's)
    # the map: its top view's cells drawn, the curve in a table
    top = data['map']['top_view']
    painted = [a for a in page.tags('rect') if a.get('fill') in ('#c4c4c4', '#4a78e8', '#e03030')
               and a['x'] != '-4.5']                                  # (not the legend's)
    assert len(painted) == len(top_view_runs(top)) > 10
    for c in data['map']['curve']:
        assert ['%g' % c['tolerance_m'], '%.1f%%' % c['coverage'],
                '%.1f%%' % c['deviation']] in [r for t in page.tables for r in t]
    # the provenance: this tool's version, the inputs' hashes
    assert 'subt_scoring %s' % __version__ in text
    for f in data['provenance']['files']:
        assert f['sha256'] in text
    assert 'Requirements applied: none.' in text


@needs_bags
def test_the_verdict_goes_on_top(scored):
    out = scored['tmp'] / 'verdict.html'
    data = json.loads(open(scored['single']).read())
    p = cli('report', scored['single'], '-o', out, '--require', 'rmse <= 1.5',
            '--require', 'score >= 1')
    assert p.returncode == 0, p.stderr
    assert p.stdout.splitlines()[0].startswith('FAIL  rmse %.2f > 1.50' % data['rmse'])
    text = out.read_text()
    page = assert_csp_safe(text)
    assert 'Verdict: FAILED' in text
    rows = page.rows_with('FAIL')
    assert rows[0][1] == 'rmse <= 1.5' and rows[0][2].startswith('rmse %.2f > 1.50' % data['rmse'])
    assert page.rows_with('ok')[0][1] == 'score >= 1'
    assert '<code>rmse &lt;= 1.5</code>' in text                 # the requirements applied


@needs_bags
def test_two_runs_side_by_side(scored, tmp_path):
    now = json.loads(open(scored['single']).read())
    old = json.loads(json.dumps(now))
    for d in old['reports_detail']:
        if d['error'] is not None:
            d['error'] = round(d['error'] / 2, 6)
    old['rmse'] = now['rmse'] / 2
    old_path = tmp_path / 'old.json'
    old_path.write_text(json.dumps(old))
    out = tmp_path / 'two.html'
    p = cli('report', '%s=before' % old_path, '%s=after' % scored['single'], '-o', out)
    assert p.returncode == 0, p.stderr
    page = assert_csp_safe(out.read_text())
    rmse = page.rows_with('RMSE (m)')[0]
    assert rmse[1:] == ['%.2f' % old['rmse'], '%.2f' % now['rmse'],
                        '%+.2f' % (now['rmse'] - old['rmse'])]
    assert page.rows_with('score')[0][1:3] == ['%d' % now['score']] * 2
    first = next(d for d in now['reports_detail'] if d['error'] is not None)
    i = now['reports_detail'].index(first)
    row = [r for r in page.rows_with(str(i + 1)) if len(r) == 4][0]   # the report comparison
    assert row[2].startswith(metres(first['error'] / 2)) and row[3].startswith(metres(first['error']))
    assert len([a for a in page.tags('section') if a.get('class') == 'run']) == 2


@needs_bags
def test_a_team(scored, tmp_path):
    out = tmp_path / 'team.html'
    p = cli('report', scored['team'], '-o', out)
    assert p.returncode == 0, p.stderr
    page = assert_csp_safe(out.read_text())
    data = json.loads(open(scored['team']).read())
    for name, block in data['robots'].items():
        row = [r for r in page.rows_with(data['run']) if r[1] == name][0]
        assert row[4] == '%d/%d' % (block['score'], block['reports'])
    assert [r for r in page.rows_with(data['run']) if r[1] == 'team'][0][4] == \
        '%d/%d' % (data['score'], data['reports'])
    robots = [r[2] for t in page.tables for r in t if len(r) > 3 and r[0].isdigit()]
    assert sorted(set(robots)) == sorted(data['robots'])        # the reports' robot column


def test_a_sweep_folder_is_a_matrix(tmp_path):
    from test_check import results, sweep_folder
    folder = sweep_folder(tmp_path)
    out = tmp_path / 'sweep.html'
    p = cli('report', folder, '-o', out)
    assert p.returncode == 0, p.stderr
    page = assert_csp_safe(out.read_text())
    matrix = page.tables[0]
    assert matrix[0] == ['run', 'My SLAM', 'Odometry', 'KISS-ICP']
    assert matrix[1] == ['sample_sr', '7/3, 0.30 m', '5/3, 4.39 m', '']
    assert matrix[2][0] == 'sr_lidar' and matrix[2][3].startswith('failed: ')
    assert 'launch.log' in matrix[2][3]
    links = [a['href'] for a in page.tags('a')]
    ids = {a.get('id') for _, a in page.elements if a.get('id')}
    assert links and all(h[1:] in ids for h in links)


def test_bad_input_is_one_line(tmp_path):
    p = cli('report', tmp_path / 'none.json', '-o', tmp_path / 'x.html')
    assert p.returncode == 1 and p.stderr.count('\n') == 1
    assert p.stderr.startswith('subt_score: ') and 'none.json' in p.stderr
    p = cli('report', tmp_path, '-o', tmp_path / 'x.html')
    assert p.returncode == 1 and 'not a results file nor a sweep' in p.stderr


def test_no_result_at_all_still_renders():
    from test_check import results
    text = render([Entry('x', results(reports_detail=[], path_darpa=[]), 'x.json')])
    assert_csp_safe(text)
    assert 'No path and no placed report' in text


def test_nice_ticks():
    assert nice_ticks(0, 10) == [0, 2, 4, 6, 8, 10]
    assert nice_ticks(-3.2, 7.9, 5) == [-2.5, 0, 2.5, 5, 7.5]
    assert nice_ticks(5, 5) == [5, 5.2, 5.4, 5.6, 5.8, 6]


def test_top_view_classifies_each_cell():
    """Brute force: a cell is 'x' when a map point in it is farther than the tolerance,
    else 'o' when it holds a map point, else '.' when it holds a surveyed point."""
    import numpy as np
    rng = np.random.default_rng(3)
    gt = np.c_[rng.uniform(0, 60, 4000), rng.uniform(0, 20, 4000), np.zeros(4000)]
    m = np.c_[rng.uniform(10, 50, 900), rng.uniform(5, 25, 900), np.zeros(900)]
    d = rng.uniform(0, 2, 900)
    top = top_view(gt, m, d, 1.0, max_cells=40)
    cell, (x0, y0), rows = top['cell_m'], top['origin'], top['rows']
    assert cell == 2.0 and rows                  # 60 m in at most 40 cells: 1.5 -> 2 m
    for r, row in enumerate(rows):
        j = len(rows) - 1 - r
        for i in range(max(len(row), 1)):
            def inside(p):
                return (x0 + i * cell <= p[:, 0]) & (p[:, 0] < x0 + (i + 1) * cell) & \
                    (y0 + j * cell <= p[:, 1]) & (p[:, 1] < y0 + (j + 1) * cell)
            here = inside(m)
            expected = 'x' if (here & (d > 1.0)).any() else 'o' if here.any() else \
                '.' if inside(gt).any() else ' '
            assert (row[i] if i < len(row) else ' ') == expected, (r, i)
    painted = sum(len(row.replace(' ', '')) for row in rows)
    assert sum(int(round(w / cell)) for _, _, _, w, _ in top_view_runs(top)) == painted
    assert top_view(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), 1.0) is None
