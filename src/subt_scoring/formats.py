"""Readers and writers for the original SubT scoring tool's text files.

Every file is whitespace-separated text, one record a line; `#` starts a comment
(whole line or trailing) and blank lines are skipped; CRLF line ends are accepted.
A malformed line raises `FormatError` naming the file, the line number, the expected
columns and the line itself.

Layouts (positions in metres):
  ground truth      label x y z                      (darpa frame)
  fiducials         fiducial_<tag id> x y z          (darpa frame)
  coded artifacts   label time u v image_frame xc yc zc report_frame xb yb zb
  given reports     type x y z  or  time type x y z  (darpa frame; SubT Challenge data;
                    whitespace- or comma-separated)
  object classes    label r g b                      (0-255)
  time series       Time residual points RMSE min_err max_err residual2d points2d
                    RMSE2d min_err2d max_err2d relative_RMSE
"""

import math
import os
import re
from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

from .atomic import write_text_atomic
from .errors import FormatError

#: The DARPA Tunnel Circuit artifact types, as this package spells them.
LABELS = ('survivor', 'backpack', 'drill', 'fire_extinguisher', 'cell_phone')

#: Other spellings found in the original tool's files (its ground truth and coded
#: artifacts say `extinguisher` and `phone`), mapped to ours.
LABEL_ALIASES = {
    'extinguisher': 'fire_extinguisher',
    'fireextinguisher': 'fire_extinguisher',
    'phone': 'cell_phone',
    'cellphone': 'cell_phone',
    'person': 'survivor',
}

GROUND_TRUTH_COLUMNS = 'label x y z'
GIVEN_REPORT_COLUMNS = ('type x y z', 'time type x y z')
FIDUCIAL_COLUMNS = 'fiducial_<tag id> x y z'
CODED_COLUMNS = 'label time u v image_frame xc yc zc report_frame xb yb zb'
OBJECT_CLASS_COLUMNS = 'label r g b'
TIMESERIES_COLUMNS = ('Time', 'residual', 'points', 'RMSE', 'min_err', 'max_err',
                      'residual2d', 'points2d', 'RMSE2d', 'min_err2d', 'max_err2d',
                      'relative_RMSE')

_NUMBER = re.compile(r'^[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?$', re.ASCII)
_TIME = re.compile(r'^(\d+)(?:\.(\d*))?$', re.ASCII)
_FIDUCIAL = re.compile(r'^fiducial_(0|[1-9][0-9]*)$', re.ASCII)
_LABEL = re.compile(r'^[A-Za-z][A-Za-z0-9_\-]*$', re.ASCII)
_FRAME = re.compile(r'^[A-Za-z0-9_/\-.]+$', re.ASCII)


def canonical_label(label):
    """Our spelling of an artifact label: lower case, spaces as `_` (DARPA's `Cell
    Phone` is `cell_phone`), the original files' aliases mapped; any other name (`cube`,
    `gas`, `rope`, ...) is kept as given."""
    low = '_'.join(label.lower().split())
    return LABEL_ALIASES.get(low, low)


def is_fiducial_label(label):
    """True for `fiducial_<integer>` labels."""
    return _FIDUCIAL.match(label) is not None


def fiducial_id(label):
    """The tag id of a `fiducial_<id>` label, or None."""
    m = _FIDUCIAL.match(label)
    return int(m.group(1)) if m else None


@dataclass(frozen=True)
class SurveyedPoint:
    """A surveyed artifact or fiducial: `position` in the darpa frame, metres."""
    label: str
    position: Tuple[float, float, float]


@dataclass(frozen=True)
class CodedReport:
    """One line of a coded-artifacts file.

    `stamp_ns` is the ROS time in integer nanoseconds, parsed from the decimal text
    without going through a float (a double cannot hold 1566248117.513248 exactly).
    `point_image` is in `image_frame` (optical), `point_report` in `report_frame`;
    both metres.
    """
    label: str
    stamp_ns: int
    u: float
    v: float
    image_frame: str
    point_image: Tuple[float, float, float]
    report_frame: str
    point_report: Tuple[float, float, float]
    line_number: int = field(default=0, compare=False)

    @property
    def time(self):
        """ROS time in seconds (float; use `stamp_ns` where exactness matters)."""
        return self.stamp_ns / 1e9

    @property
    def is_fiducial(self):
        return is_fiducial_label(self.label)


@dataclass(frozen=True)
class ObjectClass:
    """A class button of the coding interface: label and colour (0-255 each)."""
    label: str
    rgb: Tuple[int, int, int]


def _records(path):
    """Yield (line number, line without its end, tokens) for every data line."""
    try:
        with open(path, 'r', encoding='utf-8', newline='') as f:
            text = f.read()
    except FileNotFoundError:
        raise FormatError(path, 0, 'an existing file', detail='it does not exist') from None
    except UnicodeDecodeError as e:
        raise FormatError(path, 0, 'UTF-8 text', detail=str(e)) from None
    except OSError as e:
        raise FormatError(path, 0, 'a readable file', detail=e.strerror) from None
    for number, raw in enumerate(text.splitlines(), start=1):
        data = raw.split('#', 1)[0]
        tokens = data.split()
        if tokens:
            yield number, raw, tokens


def _number(path, number, raw, expected, token, what):
    if not _NUMBER.match(token):
        raise FormatError(path, number, expected, raw,
                          detail='%s %r is not a number' % (what, token))
    value = float(token)
    if not math.isfinite(value):
        raise FormatError(path, number, expected, raw,
                          detail='%s %r is out of range' % (what, token))
    return value


def _columns(path, number, raw, tokens, count, expected):
    if len(tokens) != count:
        raise FormatError(path, number, '%d columns %r' % (count, expected), raw,
                          detail='got %d' % len(tokens))


def parse_stamp_ns(text):
    """Seconds as decimal text ('1566248117.513248') -> integer nanoseconds, exactly.

    Digits past the ninth decimal are rounded to the nearest nanosecond.
    Raises ValueError for anything that is not a non-negative decimal number.
    """
    m = _TIME.match(text)
    if not m:
        raise ValueError('not a non-negative decimal time: %r' % text)
    seconds, frac = int(m.group(1)), (m.group(2) or '')
    if len(frac) <= 9:
        nanos = int(frac.ljust(9, '0')) if frac else 0
    else:
        nanos = int(frac[:9]) + (1 if frac[9] >= '5' else 0)
    return seconds * 1000000000 + nanos


def format_stamp(stamp_ns):
    """Integer nanoseconds -> '%.6f' seconds text, rounded to the microsecond."""
    micros = (stamp_ns + 500) // 1000
    return '%d.%06d' % (micros // 1000000, micros % 1000000)


def _surveyed(path, columns, check_label):
    points = []
    for number, raw, tokens in _records(path):
        _columns(path, number, raw, tokens, 4, columns)
        label = check_label(path, number, raw, tokens[0])
        xyz = tuple(_number(path, number, raw, columns, t, name)
                    for t, name in zip(tokens[1:], 'xyz'))
        points.append(SurveyedPoint(label, xyz))
    return points


def _artifact_label(path, number, raw, token):
    if not _LABEL.match(token):
        raise FormatError(path, number, GROUND_TRUTH_COLUMNS, raw,
                          detail='label %r is not a word' % token)
    return canonical_label(token)


def read_ground_truth(path) -> List[SurveyedPoint]:
    """Surveyed artifacts, `label x y z` (darpa frame), labels in our spelling.

    The same label may appear many times (20 artifacts of 5 types per course).
    """
    return _surveyed(path, GROUND_TRUTH_COLUMNS, _artifact_label)


def read_fiducials(path) -> List[SurveyedPoint]:
    """Surveyed fiducials, `fiducial_<id> x y z` (darpa frame); ids must be unique."""
    seen = {}

    def check(path_, number, raw, token):
        if not is_fiducial_label(token):
            raise FormatError(path_, number, FIDUCIAL_COLUMNS, raw,
                              detail='label %r is not fiducial_<integer>' % token)
        if token in seen:
            raise FormatError(path_, number, 'each fiducial once', raw,
                              detail='%s already on line %d' % (token, seen[token]))
        seen[token] = number
        return token

    return _surveyed(path, FIDUCIAL_COLUMNS, check)


def _format_float(value):
    return '%.6f' % value


def _lines_text(lines, header=()):
    """`# header` comment lines, then the lines, each ending in a newline."""
    text = ''.join(('# %s\n' % h if h else '#\n') for h in header)
    return text + ''.join(line + '\n' for line in lines)


def _write_lines(path, lines, header=()):
    """Write text lines atomically (see atomic.write_text_atomic)."""
    write_text_atomic(path, _lines_text(lines, header))


def format_surveyed_point(point: SurveyedPoint):
    return '%s %s' % (point.label, ' '.join('%.4f' % c for c in point.position))


def write_ground_truth(path, points: Sequence[SurveyedPoint], header=()):
    """Write `label x y z` lines (4 decimals, the survey's precision)."""
    _write_lines(path, [format_surveyed_point(p) for p in points], header)


write_fiducials = write_ground_truth


def read_coded_artifacts(path) -> List[CodedReport]:
    """Coded reports in file order (fiducial lines are reports too; see `is_fiducial`)."""
    expected = CODED_COLUMNS
    reports = []
    for number, raw, tokens in _records(path):
        _columns(path, number, raw, tokens, 12, expected)
        label = tokens[0]
        if not _LABEL.match(label):
            raise FormatError(path, number, '12 columns %r' % expected, raw,
                              detail='label %r is not a word' % label)
        if label.startswith('fiducial_') and not is_fiducial_label(label):
            raise FormatError(path, number, '12 columns %r' % expected, raw,
                              detail='label %r is not fiducial_<tag id> (an integer, no '
                                     'leading zeros)' % label)
        try:
            stamp_ns = parse_stamp_ns(tokens[1])
        except ValueError:
            raise FormatError(path, number, '12 columns %r' % expected, raw,
                              detail='time %r is not ROS time in seconds' % tokens[1]) from None
        u, v = (_number(path, number, raw, expected, t, n) for t, n in zip(tokens[2:4], 'uv'))
        for col, name in ((4, 'image_frame'), (8, 'report_frame')):
            if not _FRAME.match(tokens[col]):
                raise FormatError(path, number, '12 columns %r' % expected, raw,
                                  detail='%s %r is not a frame name' % (name, tokens[col]))
        pc = tuple(_number(path, number, raw, expected, t, n)
                   for t, n in zip(tokens[5:8], ('xc', 'yc', 'zc')))
        pb = tuple(_number(path, number, raw, expected, t, n)
                   for t, n in zip(tokens[9:12], ('xb', 'yb', 'zb')))
        if not is_fiducial_label(label):
            label = canonical_label(label)
        reports.append(CodedReport(label, stamp_ns, u, v, tokens[4], pc, tokens[8], pb,
                                   line_number=number))
    return reports


@dataclass(frozen=True)
class GivenReport:
    """An artifact report already in the darpa frame (SubT Challenge data), as a reports
    file gives it: `reported_type` as written, `position` (darpa, metres), `stamp_ns`
    (None: the file has no time column; the reports are then in the file's order)."""
    reported_type: str
    stamp_ns: Optional[int]
    position: Tuple[float, float, float]
    line_number: int = field(default=0, compare=False)


def _report_tokens(raw):
    """A reports-file line's fields: split at commas when it has any (CSV, where a type
    may hold a space: `Cell Phone`), else at whitespace."""
    data = raw.split('#', 1)[0]
    if ',' in data:
        return [t.strip() for t in data.split(',')]
    return data.split()


def read_given_reports(path) -> List[GivenReport]:
    """Artifact reports given in darpa: `type x y z` or `time type x y z` lines (one
    layout a file; a first line naming the columns is a header), whitespace- or
    comma-separated. `time` is ROS time in seconds, read exactly."""
    reports, layout = [], None
    for number, raw, _ in _records(path):
        tokens = _report_tokens(raw)
        names = [t.lower() for t in tokens]
        if not reports and layout is None and ' '.join(names) in GIVEN_REPORT_COLUMNS:
            layout = len(tokens)
            continue
        expected = ' or '.join('%d columns %r' % (len(c.split()), c) for c in GIVEN_REPORT_COLUMNS)
        if layout is not None:
            expected = '%d columns %r (as the file\'s first line)' % (
                layout, GIVEN_REPORT_COLUMNS[layout - 4])
        if len(tokens) not in (4, 5) or (layout is not None and len(tokens) != layout):
            raise FormatError(path, number, expected, raw, detail='got %d' % len(tokens))
        layout = len(tokens)
        stamp_ns = None
        if layout == 5:
            try:
                stamp_ns = parse_stamp_ns(tokens[0])
            except ValueError:
                raise FormatError(path, number, expected, raw,
                                  detail='time %r is not ROS time in seconds' % tokens[0]) from None
        kind = tokens[-4]
        if not _LABEL.match('_'.join(kind.split())):
            raise FormatError(path, number, expected, raw,
                              detail='type %r is not a word' % kind)
        xyz = tuple(_number(path, number, raw, expected, t, n)
                    for t, n in zip(tokens[-3:], 'xyz'))
        reports.append(GivenReport(kind, stamp_ns, xyz, line_number=number))
    return reports


def _format_pixel(value):
    return '%d' % value if float(value).is_integer() else _format_float(value)


def format_coded_report(r: CodedReport):
    """One coded-artifacts line: time %.6f, pixels as integers when whole, points %.6f."""
    return ' '.join([r.label, format_stamp(r.stamp_ns), _format_pixel(r.u), _format_pixel(r.v),
                     r.image_frame] + [_format_float(c) for c in r.point_image] +
                    [r.report_frame] + [_format_float(c) for c in r.point_report])


def coded_artifacts_text(reports: Sequence[CodedReport], header=()):
    """A coded-artifacts file's text: reports in the given order (the original puts
    fiducial lines first)."""
    return _lines_text([format_coded_report(r) for r in reports], header)


def write_coded_artifacts(path, reports: Sequence[CodedReport], header=()):
    """Write reports in the given order (the original puts fiducial lines first)."""
    write_text_atomic(path, coded_artifacts_text(reports, header))


def read_object_classes(path) -> List[ObjectClass]:
    """Coding-interface classes, `label r g b` with 0-255 integer colours."""
    classes = []
    seen = {}
    for number, raw, tokens in _records(path):
        _columns(path, number, raw, tokens, 4, OBJECT_CLASS_COLUMNS)
        label = tokens[0]
        if not _LABEL.match(label):
            raise FormatError(path, number, OBJECT_CLASS_COLUMNS, raw,
                              detail='label %r is not a word' % label)
        if label in seen:
            raise FormatError(path, number, 'each class once', raw,
                              detail='%s already on line %d' % (label, seen[label]))
        seen[label] = number
        rgb = []
        for token, name in zip(tokens[1:], 'rgb'):
            if not re.match(r'^[0-9]{1,3}$', token) or int(token) > 255:
                raise FormatError(path, number, OBJECT_CLASS_COLUMNS, raw,
                                  detail='%s %r is not an integer 0-255' % (name, token))
            rgb.append(int(token))
        classes.append(ObjectClass(label, tuple(rgb)))
    return classes


def write_object_classes(path, classes: Sequence[ObjectClass], header=()):
    _write_lines(path, ['%s %d %d %d' % ((c.label,) + tuple(c.rgb)) for c in classes], header)


def timeseries_header():
    """The time-series file's first line: the column names as a comment."""
    return '# ' + ' '.join(TIMESERIES_COLUMNS)


def timeseries_text(rows):
    """A whole time-series file: the header line, then a line per row."""
    return ''.join(line + '\n' for line in [timeseries_header()] +
                   [format_timeseries_row(r) for r in rows])


def format_timeseries_row(row: Sequence[Optional[float]]):
    """Values in TIMESERIES_COLUMNS order; None or NaN is written `nan`; points as ints."""
    if len(row) != len(TIMESERIES_COLUMNS):
        raise ValueError('a time-series row has %d values' % len(TIMESERIES_COLUMNS))
    out = []
    for name, value in zip(TIMESERIES_COLUMNS, row):
        if value is None or (isinstance(value, float) and math.isnan(value)):
            out.append('nan')
        elif name.startswith('points'):
            out.append('%d' % value)
        else:
            out.append('%.6f' % value)
    return ' '.join(out)


def read_timeseries(path):
    """Rows of a time-series file as dicts keyed by TIMESERIES_COLUMNS (nan -> None)."""
    rows = []
    expected = '%d columns %r' % (len(TIMESERIES_COLUMNS), ' '.join(TIMESERIES_COLUMNS))
    for number, raw, tokens in _records(path):
        if len(tokens) != len(TIMESERIES_COLUMNS):
            raise FormatError(path, number, expected, raw, detail='got %d' % len(tokens))
        row = {}
        for name, token in zip(TIMESERIES_COLUMNS, tokens):
            if token == 'nan':
                row[name] = None
            else:
                row[name] = _number(path, number, raw, expected, token, name)
        rows.append(row)
    return rows
