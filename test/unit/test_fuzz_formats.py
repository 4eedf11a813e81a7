"""Property-based tests of the file readers: every input parses to what it says or
raises the package's FormatError naming the line; never another exception.

`make test` runs a few hundred inputs per format; `make fuzz` runs 10,000
(SUBT_FUZZ_EXAMPLES).
"""

import math
import os

import numpy as np

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from subt_scoring import formats as f
from subt_scoring.errors import FormatError

EXAMPLES = int(os.environ.get('SUBT_FUZZ_EXAMPLES', '300'))
SETTINGS = settings(max_examples=EXAMPLES, deadline=2000, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture])

labels = st.sampled_from(['survivor', 'backpack', 'drill', 'fire_extinguisher', 'cell_phone',
                          'phone', 'extinguisher', 'fiducial_4', 'fiducial_27', 'robot_dog'])
numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(-1e6, 1e6).map(lambda x: '%.6f' % x),
    st.integers(-10 ** 30, 10 ** 30).map(str),
    st.sampled_from(['nan', 'inf', '-inf', 'NaN', '1e999', '1_0', '0x10', '', '--1', '.5', '5.',
                     '1e-400', '١٢', '1,5']))
frames = st.sampled_from(['chinook/base', 'chinook/multisense/left_camera_optical_frame', 'map',
                          'bad"frame', 'ü/base'])
junk = st.text(min_size=0, max_size=12)
token = st.one_of(labels, numbers, frames, junk)


def record(kinds):
    """A line: mostly the right columns, sometimes too few, too many or junk."""
    return st.one_of(
        st.tuples(*kinds).map(list),
        st.lists(token, min_size=0, max_size=14),
    ).map(lambda tokens: ' '.join(tokens))


line_end = st.sampled_from(['\n', '\r\n', '  # comment\n', '\n\n'])


def document(kinds):
    return st.lists(st.tuples(record(kinds), line_end), max_size=8).map(
        lambda lines: ''.join(a + b for a, b in lines))


def check(reader, text, tmp_path_factory, columns):
    path = tmp_path_factory.mktemp('fuzz') / 'input.txt'
    path.write_bytes(text.encode('utf-8', 'surrogatepass'))
    data_lines = [l.split('#', 1)[0].split() for l in text.splitlines()]
    try:
        out = reader(str(path))
    except FormatError as e:
        assert str(path) in str(e)
        if e.line_number:  # the line it names really is a data line
            assert 1 <= e.line_number <= len(data_lines) and data_lines[e.line_number - 1]
        return None
    records = [l for l in data_lines if l]
    assert len(out) == len(records)
    for tokens in records:
        assert len(tokens) == columns
    return out, records


@SETTINGS
@given(text=document([labels, numbers, numbers, numbers]))
def test_ground_truth_and_fiducials(text, tmp_path_factory):
    got = check(f.read_ground_truth, text, tmp_path_factory, 4)
    if got:
        for point, tokens in zip(*got):
            assert point.label == f.canonical_label(tokens[0])
            assert all(math.isfinite(c) for c in point.position)
            assert point.position == tuple(float(t) for t in tokens[1:])
    got = check(f.read_fiducials, text, tmp_path_factory, 4)
    if got:
        assert all(f.is_fiducial_label(p.label) for p in got[0])
        assert len({p.label for p in got[0]}) == len(got[0])


times = st.one_of(st.integers(0, 2 ** 40).map(lambda s: '%d.%06d' % (s, s % 1000000)),
                  numbers)


@SETTINGS
@given(text=document([labels, times, numbers, numbers, frames, numbers, numbers, numbers, frames,
                      numbers, numbers, numbers]))
def test_coded_artifacts(text, tmp_path_factory):
    got = check(f.read_coded_artifacts, text, tmp_path_factory, 12)
    if got:
        for report, tokens in zip(*got):
            assert report.stamp_ns == f.parse_stamp_ns(tokens[1])
            assert report.point_report == tuple(float(t) for t in tokens[9:12])
            assert report.image_frame == tokens[4] and report.report_frame == tokens[8]


colours = st.one_of(st.integers(-5, 300).map(str), numbers)


@SETTINGS
@given(text=document([labels, colours, colours, colours]))
def test_object_classes(text, tmp_path_factory):
    got = check(f.read_object_classes, text, tmp_path_factory, 4)
    if got:
        for cls, tokens in zip(*got):
            assert cls.rgb == tuple(int(t) for t in tokens[1:]) and all(0 <= c <= 255 for c in cls.rgb)


@SETTINGS
@given(text=document([numbers] * 12))
def test_timeseries(text, tmp_path_factory):
    got = check(f.read_timeseries, text, tmp_path_factory, 12)
    if got:
        for row, tokens in zip(*got):
            assert [row[c] for c in f.TIMESERIES_COLUMNS] == [
                None if t == 'nan' else float(t) for t in tokens]


@SETTINGS
@given(raw=st.binary(max_size=200))
def test_arbitrary_bytes(raw, tmp_path_factory):
    path = tmp_path_factory.mktemp('fuzz') / 'bytes.txt'
    path.write_bytes(raw)
    for reader in (f.read_ground_truth, f.read_fiducials, f.read_coded_artifacts,
                   f.read_object_classes, f.read_timeseries):
        try:
            reader(str(path))
        except FormatError as e:
            assert str(path) in str(e)


tum_times = st.one_of(st.integers(0, 2 ** 40).map(lambda s: '%d.%06d' % (s, s % 1000000)),
                      st.integers(0, 10 ** 6).map(str), numbers)


@SETTINGS
@given(text=document([tum_times] + [numbers] * 7))
def test_tum_trajectories(text, tmp_path_factory):
    """TUM lines `t x y z qx qy qz qw`: parsed to what they say (unit quaternions,
    increasing stamps) or refused with the package's error naming the line."""
    from subt_scoring.errors import SubtScoringError
    from subt_scoring.offline.tf_source import read_tum
    path = tmp_path_factory.mktemp('fuzz') / 'traj.tum'
    path.write_bytes(text.encode('utf-8', 'surrogatepass'))
    try:
        traj = read_tum(str(path), 'chinook/base')
    except FormatError as e:
        assert str(path) in str(e)
        return
    except SubtScoringError as e:  # not a FormatError: only file-level problems
        assert str(path) in str(e)
        return
    records = [l.split('#', 1)[0].split() for l in text.splitlines()]
    records = [r for r in records if r]
    assert len(traj.stamps_ns) == len(records)
    assert all(b > a for a, b in zip(traj.stamps_ns, traj.stamps_ns[1:]))
    for tokens, p, q in zip(records, traj.positions, traj.quaternions):
        assert list(p) == [float(t) for t in tokens[1:4]]
        assert abs(float(np.linalg.norm(q)) - 1.0) < 1e-9
