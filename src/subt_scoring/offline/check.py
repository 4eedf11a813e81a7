"""A verdict on a run's numbers: `subt_score check` and the `score_gate` rostest checker.

A requirement is `KEY OP LIMIT`: KEY one of the results' numbers (`keys_of`), OP one of
>= > <= < ==, LIMIT a number, or relative to an earlier run's value of the same key:
`baseline`, `baseline * 1.1`, `baseline + 0.2`, `baseline - 1`, `baseline / 2`. A KEY
with `*` or `?` stands for every key it matches (`*/rmse` over a sweep: each cell's).

The keys (doc/ci.md lists them): a results file's numbers by their JSON names (`score`,
`rmse`, `duration_s`, ...), nested blocks' with a dot (`map.coverage`,
`slam_input.dropped`, `final.rmse`, `tf_delivery.backlog_s`), true/false as 1/0
(`tf_dropped`), and a few counted: `score@2.5` (the score at an extra threshold),
`map.coverage@0.5` and `map.deviation@0.5` (the map's curve), `status.no_transform`
(reports of each status), `alignment.fiducials` (how many it was fitted on). A team's
robots' keys are `ROBOT/KEY` (the team's own at the top), a sweep's cells'
`RUN/SYSTEM/KEY` (SYSTEM as the cell's directory name).

Each requirement gives one `Outcome`: `pass`, `fail` (the value breaks it, or is null)
or `error` (the file is unreadable, the key is not in it, the expression is malformed);
`exit_code` is 0 when all pass, 2 when any is an error, else 1. The lines say the value,
the limit and the margin (`FAIL  rmse 1.92 > 1.50 (required rmse <= 1.50; margin
-0.42)`); `junit_xml` and `markdown` write the same verdict for CI. No ROS here.
"""

import difflib
import fnmatch
import json
import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

from .. import __version__
from ..errors import SubtScoringError
from .provenance import describe as describe_provenance
from ..core.results import format_table, is_team, read_results, table_rows, with_map_columns

OPERATORS = ('>=', '<=', '==', '>', '<')
NEGATION = {'>=': '<', '>': '<=', '<=': '>', '<': '>=', '==': '!='}
STATUSES = ('scored', 'missed', 'unaligned', 'no_transform', 'unknown_label')
# blocks whose keys are data (frame links, fiducial names, robots), not the contract's
_DATA_KEYED = {'tf_repeated', 'tf_invalid', 'missing', 'residuals', 'leave_one_out',
               'rejected', 'thresholds', 'robots', 'top_view', 'provenance'}
# keys whose null is not a number's (a matrix, a box, a text, a block not there)
_NOT_NUMBERS = {'T_darpa_map', 'crop', 'length_reason', 'reason', 'hint', 'export', 'thinned',
                'tf_delivery', 'lockstep', 'model', 'source', 'ground_truth_cloud'}
_WORD = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*$')
_NUMBER = r'[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?'
_EXPRESSION = re.compile(r'^\s*(?P<key>[^\s<>=!]+)\s*(?P<op>>=|<=|==|>|<)\s*(?P<rhs>.*?)\s*$')
_RHS = re.compile(r'^(?:(?P<number>%s|true|false)|baseline(?:\s*(?P<bop>[-+*/])\s*'
                  r'(?P<operand>%s))?)$' % (_NUMBER, _NUMBER))
EXAMPLE = '"rmse <= 1.5", "score >= baseline - 1"'


class CheckError(SubtScoringError):
    """A requirement that cannot be read, or a file that cannot be checked."""


@dataclass(frozen=True)
class Requirement:
    """One parsed requirement: `key` (a glob when it has * or ?), `op`, and either a
    `number` or, relative to the baseline, `baseline_op` ('' for the baseline itself) and
    `operand`."""
    text: str
    key: str
    op: str
    number: Optional[float] = None
    baseline_op: Optional[str] = None
    operand: Optional[float] = None

    @property
    def relative(self):
        return self.baseline_op is not None

    def limit_text(self):
        if not self.relative:
            return _plain(self.number)
        return 'baseline' + (' %s %s' % (self.baseline_op, _plain(self.operand))
                             if self.baseline_op else '')

    def canonical(self, key=None):
        """`key op limit` with single spaces: a test case's name."""
        return '%s %s %s' % (key or self.key, self.op, self.limit_text())

    def limit(self, baseline_value):
        if not self.relative:
            return self.number
        b, x = float(baseline_value), self.operand
        return {'': lambda: b, '*': lambda: b * x, '/': lambda: b / x, '+': lambda: b + x,
                '-': lambda: b - x}[self.baseline_op]()


def _plain(v):
    return '%d' % v if float(v).is_integer() and abs(v) < 1e15 else repr(float(v))


def parse_requirement(text) -> Requirement:
    """A requirement from its text; CheckError saying what is expected."""
    m = _EXPRESSION.match(str(text))
    rhs = _RHS.match(m.group('rhs')) if m else None
    if not rhs:
        raise CheckError('%r: expected KEY OP LIMIT, OP one of %s, LIMIT a number or '
                         'baseline [* / + - NUMBER], e.g. %s'
                         % (str(text), ' '.join(OPERATORS), EXAMPLE))
    key, op = m.group('key'), m.group('op')
    if rhs.group('number') is not None:
        word = rhs.group('number')
        number = {'true': 1.0, 'false': 0.0}.get(word)
        return Requirement(str(text), key, op, float(word) if number is None else number)
    operand = rhs.group('operand')
    if rhs.group('bop') == '/' and float(operand) == 0:
        raise CheckError('%r: baseline / 0' % str(text))
    return Requirement(str(text), key, op, baseline_op=rhs.group('bop') or '',
                       operand=None if operand is None else float(operand))


# ---------------------------------------------------------------------- the keys

def _number(v):
    """A JSON value as a key's value: ints stay ints (counts print as such), true and
    false are 1 and 0, anything else not a finite number is None."""
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, int):
        return v
    if isinstance(v, float) and math.isfinite(v):
        return v
    return None


def _walk(value, prefix, out):
    """Every number (or null) of a block, nested blocks' with a dot; lists, strings and
    data-keyed blocks left out."""
    for key, v in value.items():
        if not isinstance(key, str) or not _WORD.match(key) or key in _DATA_KEYED:
            continue
        if isinstance(v, dict):
            _walk(v, prefix + key + '.', out)
        elif key not in _NOT_NUMBERS and (v is None or isinstance(v, (bool, int, float))):
            out[prefix + key] = _number(v)


def _threshold_name(t):
    try:
        return '%g' % float(t)
    except (TypeError, ValueError):
        return str(t)


def _timeline_keys(block, prefix, out):
    """The counted keys of a timeline (the top level or `final`): scores at every
    threshold, reports by status, the fiducials the alignment was fitted on."""
    for t, scores in (block.get('thresholds') or {}).items():
        if isinstance(scores, dict):
            for name in ('score', 'score_2d'):
                if name in scores:
                    out['%s%s@%s' % (prefix, name, _threshold_name(t))] = _number(scores[name])
    detail = block.get('reports_detail')
    if isinstance(detail, list):
        for status in STATUSES:
            out['%sstatus.%s' % (prefix, status)] = int(sum(
                1 for d in detail if isinstance(d, dict) and d.get('status') == status))
    alignment = block.get('alignment')
    if isinstance(alignment, dict) and isinstance(alignment.get('fiducials'), list):
        out[prefix + 'alignment.fiducials'] = len(alignment['fiducials'])


def keys_of(results: dict, prefix='') -> Dict[str, Optional[float]]:
    """{key: value or None} of one results dictionary (a team's robots under
    `ROBOT/`), every key prefixed with `prefix`."""
    out: Dict[str, Optional[float]] = {}
    team = is_team(results)
    _walk({k: v for k, v in results.items() if not (team and k == 'alignment')}, prefix, out)
    _timeline_keys(results, prefix, out)
    if isinstance(results.get('final'), dict):
        _timeline_keys(results['final'], prefix + 'final.', out)
    block = results.get('map')
    if isinstance(block, dict):
        for c in block.get('curve') or []:
            if isinstance(c, dict) and 'tolerance_m' in c:
                t = _threshold_name(c['tolerance_m'])
                for name in ('coverage', 'deviation'):
                    out['%smap.%s@%s' % (prefix, name, t)] = _number(c.get(name))
    if team:
        for name, robot in results['robots'].items():
            if isinstance(robot, dict):
                out.update(keys_of(robot, '%s%s/' % (prefix, name)))
    return out


@dataclass
class Subject:
    """What is checked: a results file or a sweep's output folder, read. `keys`: every
    key and its value; `runs`: [(label, results)] for Table I and the report; `absent`:
    {key prefix: why that part has no numbers} (a sweep's failed cells)."""
    path: str
    kind: str                                   # 'results', 'team' or 'sweep'
    keys: Dict[str, Optional[float]]
    runs: List[Tuple[str, dict]]
    absent: Dict[str, str] = field(default_factory=dict)

    def provenance(self):
        """The provenance blocks of its results files, one per file that has one."""
        return [r['provenance'] for _, r in self.runs if isinstance(r.get('provenance'), dict)]

    def table(self):
        """Table I (Markdown) of its runs."""
        robot_column = any(is_team(r) for _, r in self.runs)
        rows = with_map_columns([(r, table_rows(r, algorithm_of(r, label), robot_column))
                                 for label, r in self.runs])
        return format_table(rows, 'markdown') if rows else ''


def algorithm_of(results: dict, default='-'):
    """Table I's Algorithm column of a results file: what its provenance says was scored."""
    prov = results.get('provenance')
    return (prov.get('algorithm') if isinstance(prov, dict) else None) or default


def load_subject(path) -> Subject:
    """A results file (single robot or team) or a sweep's output folder; CheckError
    naming the file when it cannot be read."""
    path = os.fspath(path)
    if os.path.isdir(path):
        from .sweep import read_output
        try:
            cells = read_output(path)
        except SubtScoringError as e:
            raise CheckError(str(e)) from None
        keys, runs, absent = {}, [], {}
        for cell in cells:
            prefix = '%s/%s/' % (cell.run, cell.directory)
            if cell.results is None:
                absent[prefix] = cell.problem
                continue
            keys.update(keys_of(cell.results, prefix))
            runs.append((cell.system, cell.results))
        return Subject(path, 'sweep', keys, runs, absent)
    try:
        results = read_results(path)
    except SubtScoringError as e:
        raise CheckError(str(e)) from None
    return Subject(path, 'team' if is_team(results) else 'results', keys_of(results),
                   [(algorithm_of(results), results)])


# ---------------------------------------------------------------------- the verdict

@dataclass
class Outcome:
    """One requirement on one key: `status` pass, fail or error; `line` what a person
    reads; `message` the same without the status word."""
    requirement: Optional[Requirement]
    name: str                       # the test case's name: `key op limit`
    status: str
    message: str
    value: Optional[float] = None
    limit: Optional[float] = None
    margin: Optional[float] = None
    shown: Tuple[str, ...] = ()     # value, limit, margin as the line prints them

    @property
    def line(self):
        return '%-5s %s' % ({'pass': 'ok', 'fail': 'FAIL', 'error': 'ERROR'}[self.status],
                            self.message)


def _decimals(value, limit):
    """Decimals (2 to 6): enough to print a value that differs from the limit
    differently, and a limit given with 3 or 4 decimals (1.919) as it is."""
    d = next((d for d in range(2, 7) if value == limit or
              '%.*f' % (d, value) != '%.*f' % (d, limit)), 6)
    exact = next((e for e in range(2, 5) if abs(round(limit, e) - limit) < 1e-9), d)
    return max(d, exact)


def _shown(values, integral):
    """`values` (value, limit, more...) as text, with the decimals of the first two."""
    if integral:
        return ['%d' % v for v in values]
    d = _decimals(*values[:2])
    return ['%.*f' % (d, v) for v in values]


def _holds(value, op, limit):
    return {'>=': value >= limit, '>': value > limit, '<=': value <= limit,
            '<': value < limit, '==': value == limit}[op]


def _margin(value, op, limit):
    """How far the value is inside the limit (negative: how far outside)."""
    if op in ('<=', '<'):
        return limit - value
    if op in ('>=', '>'):
        return value - limit
    return 0.0 if value == limit else -abs(value - limit)


def nearest_keys(key, keys, n=6):
    """The keys of a file nearest to a missing one, for the error line."""
    keys = sorted(keys)
    close = difflib.get_close_matches(key, keys, n=n, cutoff=0.55)
    if not close:
        head = key.split('/')[-1].split('.')[0].split('@')[0]
        close = [k for k in keys if head and head in k][:n]
    return close or keys[:n]


def _missing(req, key, subject: Subject):
    name = os.path.basename(subject.path.rstrip('/')) or subject.path
    for prefix, why in subject.absent.items():
        if key.startswith(prefix):
            return '%s: no %s in %s: %s' % (key, key[len(prefix):], prefix.rstrip('/'), why)
    hint = ''
    if key.startswith('map.') and not any(k.startswith('map.') for k in subject.keys):
        hint = ' (the run scored no map)'
    elif key.startswith('slam_input.') and not any(k.startswith('slam_input.')
                                                   for k in subject.keys):
        hint = (' (its slam_input block is written at the end of a live run with a SLAM '
                'input, score.launch slam_input:=; never offline)')
    if hint:
        return '%s: no such key in %s%s' % (key, name, hint)
    return '%s: no such key in %s; nearest: %s' % (key, name,
                                                 ', '.join(nearest_keys(key, subject.keys)))


def _evaluate_key(req: Requirement, key, value, subject: Subject,
                  baseline: Optional[Subject]) -> Outcome:
    name = req.canonical(key)
    base_value = None
    if req.relative:
        if baseline is None:
            return Outcome(req, name, 'error', '%s: relative to the baseline, but no baseline '
                           'was given (--baseline OLD.json)' % name)
        if key not in baseline.keys:
            return Outcome(req, name, 'error', '%s: the baseline %s has no %s; nearest: %s' % (
                name, baseline.path, key, ', '.join(nearest_keys(key, baseline.keys))))
        base_value = baseline.keys[key]
        if base_value is None:
            return Outcome(req, name, 'error', '%s: the baseline %s has no value for %s (null)'
                           % (name, baseline.path, key))
    limit = req.limit(base_value)
    name_of_file = os.path.basename(subject.path.rstrip('/'))
    # a count against a whole limit prints as integers (score 6 < 7), metres as metres
    integral = isinstance(value, int) and float(limit).is_integer()
    where = ''
    if req.relative:
        where = ', baseline %s' % _shown([base_value, limit], integral and isinstance(
            base_value, int))[0]
    if value is None:
        return Outcome(req, name, 'fail', '%s null (required %s%s; no value in %s)' % (
            key, name, where, name_of_file), None, limit)
    margin = _margin(value, req.op, limit)
    v_text, l_text, m_text = _shown([value, limit, margin], integral)
    required = '%s %s %s' % (key, req.op, l_text) if not req.relative else \
        '%s %s %s = %s' % (key, req.op, req.limit_text(), l_text)
    shown = (v_text, l_text, m_text)
    if _holds(value, req.op, limit):
        return Outcome(req, name, 'pass', '%s %s %s %s (margin %s%s)' % (
            key, v_text, req.op, l_text, m_text, where), value, limit, margin, shown)
    return Outcome(req, name, 'fail', '%s %s %s %s (required %s%s; margin %s)' % (
        key, v_text, NEGATION[req.op], l_text, required, where, m_text), value, limit, margin,
        shown)


def evaluate(texts: Sequence[str], subject: Optional[Subject], baseline: Optional[Subject] = None,
             problem: Optional[str] = None, baseline_problem: Optional[str] = None) -> List[Outcome]:
    """One Outcome per requirement (per matched key for a glob). `subject` None: its
    file could not be read, `problem` says why (every requirement is an error);
    `baseline_problem`: the same for the baseline (the relative requirements' error)."""
    out = []
    for text in texts:
        try:
            req = parse_requirement(text)
        except CheckError as e:
            out.append(Outcome(None, str(text), 'error', str(e)))
            continue
        if subject is None:
            out.append(Outcome(req, req.canonical(), 'error', '%s: %s' % (req.canonical(),
                                                                          problem)))
            continue
        if req.relative and baseline is None and baseline_problem:
            out.append(Outcome(req, req.canonical(), 'error', '%s: the baseline: %s'
                               % (req.canonical(), baseline_problem)))
            continue
        if any(c in req.key for c in '*?['):
            matched = sorted(k for k in subject.keys if fnmatch.fnmatchcase(k, req.key))
            if not matched:
                out.append(Outcome(req, req.canonical(), 'error', _missing(req, req.key,
                                                                           subject)))
            for key in matched:
                out.append(_evaluate_key(req, key, subject.keys[key], subject, baseline))
            continue
        if req.key not in subject.keys:
            out.append(Outcome(req, req.canonical(), 'error', _missing(req, req.key, subject)))
            continue
        out.append(_evaluate_key(req, req.key, subject.keys[req.key], subject, baseline))
    return out


def exit_code(outcomes: Sequence[Outcome]):
    """0 when every requirement holds, 2 when any could not be checked, else 1."""
    if any(o.status == 'error' for o in outcomes):
        return 2
    return 1 if any(o.status == 'fail' for o in outcomes) else 0


def summary(outcomes: Sequence[Outcome], path='') -> str:
    """The verdict in one line."""
    n = len(outcomes)
    failed = sum(o.status == 'fail' for o in outcomes)
    errors = sum(o.status == 'error' for o in outcomes)
    where = ' (%s)' % path if path else ''
    if not n:
        return 'no requirement given%s' % where
    if errors:
        return '%d of %d requirements could not be checked%s%s' % (
            errors, n, ', %d failed' % failed if failed else '', where)
    if failed:
        return '%d of %d requirements failed%s' % (failed, n, where)
    return 'all %d requirements hold%s' % (n, where)


# ---------------------------------------------------------------------- CI files

def _provenance_lines(subject: Optional[Subject], baseline: Optional[Subject], texts):
    lines = [('tool', 'subt_scoring %s' % __version__)]
    if subject is not None:
        lines.append(('results', subject.path))
        lines += [('results provenance', describe_provenance(p)) for p in subject.provenance()]
    if baseline is not None:
        lines.append(('baseline', baseline.path))
        lines += [('baseline provenance', describe_provenance(p)) for p in baseline.provenance()]
    lines += [('requirement', str(t)) for t in texts]
    return lines


def junit_xml(outcomes: Sequence[Outcome], texts: Sequence[str], path,
              subject: Optional[Subject] = None, baseline: Optional[Subject] = None,
              suite='subt_score check', extra: Sequence[Outcome] = ()) -> str:
    """The verdict as JUnit XML: one `<testcase>` per outcome (a `<failure>` for a
    broken requirement, an `<error>` for one that could not be checked, the reason in
    the `message` attribute and the element's text); the counts on the one `<testsuite>`
    only (catkin_test_results, GitLab, GitHub's and Jenkins's readers add a
    `<testsuites>`'s own counts to its suites'); the provenance as its properties.
    `extra`: outcomes beyond the requirements' (score_gate's "the run ended")."""
    cases = list(outcomes) + list(extra)
    root = ET.Element('testsuites', name=suite)
    ts = ET.SubElement(root, 'testsuite', name='%s: %s' % (suite, path), tests=str(len(cases)),
                       failures=str(sum(o.status == 'fail' for o in cases)),
                       errors=str(sum(o.status == 'error' for o in cases)), skipped='0',
                       time='0')
    props = ET.SubElement(ts, 'properties')
    for name, value in _provenance_lines(subject, baseline, texts):
        ET.SubElement(props, 'property', name=name, value=value)
    for o in cases:
        case = ET.SubElement(ts, 'testcase', classname=suite.replace(' ', '.'), name=o.name,
                             time='0')
        if o.status != 'pass':
            tag = 'failure' if o.status == 'fail' else 'error'
            child = ET.SubElement(case, tag, message=o.message,
                                  type='requirement' if tag == 'failure' else 'unchecked')
            child.text = o.message
    out = ET.SubElement(ts, 'system-out')
    out.text = '\n'.join([o.line for o in cases] + [summary(cases, path)]) + '\n'
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding='unicode') + '\n'


def _cell(v):
    return '-' if v is None else '%.6g' % v


def _md(text):
    return str(text).replace('|', '\\|').replace('\n', ' ')


def markdown(outcomes: Sequence[Outcome], texts: Sequence[str], subject: Optional[Subject],
             baseline: Optional[Subject] = None, title='SLAM score gate',
             extra: Sequence[Outcome] = ()) -> str:
    """The verdict and Table I as Markdown (a CI step summary, e.g. $GITHUB_STEP_SUMMARY)."""
    cases = list(outcomes) + list(extra)
    code = exit_code(cases)
    head = {0: 'passed', 1: 'FAILED', 2: 'NOT CHECKED'}[code]
    lines = ['### %s: %s' % (title, head), '', _md(summary(cases, subject.path if subject else '')),
             '', '| verdict | requirement | value | limit | margin |', '|---|---|---|---|---|']
    for o in cases:
        shown = o.shown or (_cell(o.value), _cell(o.limit), _cell(o.margin))
        lines.append('| %s | `%s` | %s | %s | %s |' % (
            {'pass': 'ok', 'fail': '**FAIL**', 'error': '**ERROR**'}[o.status], _md(o.name),
            *shown))
    failures = [o for o in cases if o.status != 'pass']
    if failures:
        lines += [''] + ['- %s' % _md(o.line) for o in failures]
    if subject is not None and subject.runs:
        lines += ['', 'Table I (`%s`):' % _md(subject.path), '', subject.table()]
    lines += [''] + ['%s: %s  ' % (k, _md(v)) for k, v in _provenance_lines(subject, baseline, texts)]
    return '\n'.join(lines).rstrip() + '\n'


@dataclass
class Verdict:
    """A whole check: the subject, the baseline and the outcomes, with the problems that
    kept a file from being read."""
    texts: List[str]
    subject: Optional[Subject]
    baseline: Optional[Subject]
    outcomes: List[Outcome]
    path: str

    @property
    def code(self):
        return exit_code(self.outcomes)

    def lines(self):
        return [o.line for o in self.outcomes] + ['subt_score check: ' + summary(self.outcomes,
                                                                               self.path)]

    def junit(self, suite='subt_score check', extra=()):
        return junit_xml(self.outcomes, self.texts, self.path, self.subject, self.baseline,
                         suite, extra)

    def markdown(self, title='SLAM score gate', extra=()):
        return markdown(self.outcomes, self.texts, self.subject, self.baseline, title, extra)

    def summary_json(self):
        """The verdict as the report shows it: requirements, outcomes and the code."""
        return {'requirements': list(self.texts), 'code': self.code,
                'outcomes': [{'name': o.name, 'status': o.status, 'line': o.line}
                             for o in self.outcomes]}


def check(path, texts: Sequence[str], baseline_path=None) -> Verdict:
    """Read `path` (and the baseline) and weigh every requirement: never raises for a
    bad file or expression (those are the verdict's errors)."""
    subject = baseline = None
    problem = baseline_problem = None
    try:
        subject = load_subject(path)
    except SubtScoringError as e:
        problem = str(e)
    if baseline_path:
        try:
            baseline = load_subject(baseline_path)
        except SubtScoringError as e:
            baseline_problem = str(e)
    texts = [str(t) for t in texts]
    outcomes = evaluate(texts, subject, baseline, problem, baseline_problem)
    return Verdict(texts, subject, baseline, outcomes, os.fspath(path))


def requirements_from(value) -> List[str]:
    """Requirements given as a list, or as one text with one requirement a line (a
    ROS parameter); '#' comments and blank lines ignored."""
    if isinstance(value, (list, tuple)):
        items = [str(v) for v in value]
    elif isinstance(value, str):
        items = value.splitlines()
    else:
        raise CheckError('requirements: expected a list or one requirement a line, got %s'
                         % json.dumps(value))
    return [t.split('#', 1)[0].strip() for t in items if t.split('#', 1)[0].strip()]
