"""Round trips and every kind of bad line for the original tool's file formats."""

import math

import pytest

from subt_scoring import formats as f
from subt_scoring.errors import FormatError, SubtScoringError


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_bytes(text.encode('utf-8'))
    return str(p)


CODED = ('fiducial_4 1566248117.513248 87.415399 294.663319 chinook/cam -1.702974 0.085149 '
         '2.246441 chinook/base 2.461441 1.737974 0.462851\n'
         'extinguisher 1566248319.216998 364 187 chinook/cam -0.416201 -0.217037 1.482025 '
         'chinook/base 1.697025 0.451201 0.765037\n')


def test_ground_truth_round_trip(tmp_path):
    pts = [f.SurveyedPoint('survivor', (1.5, -2.25, 0.125)),
           f.SurveyedPoint('cell_phone', (100.1234, 0.0, -3.0))]
    path = str(tmp_path / 'gt.txt')
    f.write_ground_truth(path, pts, header=['darpa frame'])
    assert f.read_ground_truth(path) == pts
    assert open(path).read().splitlines()[0] == '# darpa frame'


def test_ground_truth_comments_blank_crlf_and_aliases(tmp_path):
    path = write(tmp_path, 'gt.txt', '# header\r\n\r\nextinguisher 1 2 3  # trailing\r\nphone 4 5 6\r\n')
    assert f.read_ground_truth(path) == [f.SurveyedPoint('fire_extinguisher', (1.0, 2.0, 3.0)),
                                         f.SurveyedPoint('cell_phone', (4.0, 5.0, 6.0))]


@pytest.mark.parametrize('line, detail', [
    ('survivor 1 2', 'got 3'),
    ('survivor 1 2 3 4', 'got 5'),
    ('survivor 1 two 3', "y 'two' is not a number"),
    ('survivor nan 2 3', "x 'nan' is not a number"),
    ('survivor 1 inf 3', "y 'inf' is not a number"),
    ('survivor 1 2 1e999', 'out of range'),
    ('survivor 1_0 2 3', 'is not a number'),
    ('3d 1 2 3', 'is not a word'),
])
def test_ground_truth_bad_lines(tmp_path, line, detail):
    path = write(tmp_path, 'gt.txt', 'backpack 0 0 0\n# comment\n%s\n' % line)
    with pytest.raises(FormatError) as e:
        f.read_ground_truth(path)
    msg = str(e.value)
    assert msg.startswith('%s:3: expected' % path)
    assert 'label x y z' in msg
    assert detail in msg
    assert repr(line) in msg
    assert e.value.line_number == 3 and isinstance(e.value, SubtScoringError)


def test_missing_file_names_it(tmp_path):
    with pytest.raises(FormatError, match='nope.txt.*does not exist'):
        f.read_ground_truth(str(tmp_path / 'nope.txt'))


def test_not_utf8(tmp_path):
    p = tmp_path / 'bin.txt'
    p.write_bytes(b'\xff\xfe\x00 1 2 3\n')
    with pytest.raises(FormatError, match='UTF-8'):
        f.read_ground_truth(str(p))


def test_fiducials(tmp_path):
    path = write(tmp_path, 'fid.txt', 'fiducial_4 0.5821 1.6848 0.501\nfiducial_7 29.7281 1.1241 1.0932\n')
    pts = f.read_fiducials(path)
    assert [p.label for p in pts] == ['fiducial_4', 'fiducial_7']
    assert pts[1].position == (29.7281, 1.1241, 1.0932)


@pytest.mark.parametrize('text, detail', [
    ('fiducial_x 1 2 3\n', 'not fiducial_<integer>'),
    ('tag_4 1 2 3\n', 'not fiducial_<integer>'),
    ('fiducial_4 1 2 3\nfiducial_4 1 2 3\n', 'already on line 1'),
])
def test_fiducials_bad(tmp_path, text, detail):
    path = write(tmp_path, 'fid.txt', text)
    with pytest.raises(FormatError, match=detail):
        f.read_fiducials(path)


def test_coded_artifacts_parse_exact_times(tmp_path):
    path = write(tmp_path, 'run.bag.artifacts', CODED)
    a, b = f.read_coded_artifacts(path)
    assert a.label == 'fiducial_4' and a.is_fiducial
    assert a.stamp_ns == 1566248117513248000
    assert (a.u, a.v) == (87.415399, 294.663319)
    assert a.image_frame == 'chinook/cam' and a.report_frame == 'chinook/base'
    assert a.point_image == (-1.702974, 0.085149, 2.246441)
    assert a.point_report == (2.461441, 1.737974, 0.462851)
    assert b.label == 'fire_extinguisher' and not b.is_fiducial
    assert (b.u, b.v) == (364, 187) and b.line_number == 2


def test_coded_artifacts_round_trip_byte_exact(tmp_path):
    path = write(tmp_path, 'in.artifacts', CODED.replace('extinguisher', 'fire_extinguisher'))
    reports = f.read_coded_artifacts(path)
    out = str(tmp_path / 'out.artifacts')
    f.write_coded_artifacts(out, reports)
    assert open(out).read() == open(path).read()
    assert f.read_coded_artifacts(out) == reports


@pytest.mark.parametrize('mutate, detail', [
    (lambda t: t[:11], 'got 11'),
    (lambda t: t + ['x'], 'got 13'),
    (lambda t: t[:1] + ['-5.0'] + t[2:], 'is not ROS time'),
    (lambda t: t[:1] + ['12:30'] + t[2:], 'is not ROS time'),
    (lambda t: t[:2] + ['u'] + t[3:], "u 'u' is not a number"),
    (lambda t: t[:6] + ['NaN'] + t[7:], "yc 'NaN' is not a number"),
    (lambda t: t[:11] + ['1e400'], 'zb'),
    (lambda t: t[:4] + ['bad"frame'] + t[5:], 'image_frame'),
])
def test_coded_artifacts_bad_lines(tmp_path, mutate, detail):
    good = CODED.splitlines()[1].split()
    bad = ' '.join(mutate(list(good)))
    path = write(tmp_path, 'x.artifacts', CODED.splitlines()[0] + '\n' + bad + '\n')
    with pytest.raises(FormatError) as e:
        f.read_coded_artifacts(path)
    assert str(e.value).startswith('%s:2: expected' % path)
    assert 'label time u v image_frame xc yc zc report_frame xb yb zb' in str(e.value)
    assert detail in str(e.value)


def test_empty_file_is_empty(tmp_path):
    assert f.read_coded_artifacts(write(tmp_path, 'e.artifacts', '')) == []
    assert f.read_ground_truth(write(tmp_path, 'e.txt', '# only a comment\n\n')) == []


@pytest.mark.parametrize('text, ns', [
    ('0', 0), ('12', 12000000000), ('1.5', 1500000000), ('1.', 1000000000),
    ('1566248117.513248', 1566248117513248000), ('1.0000000005', 1000000001),
    ('1.123456789', 1123456789),
])
def test_parse_stamp(text, ns):
    assert f.parse_stamp_ns(text) == ns


def test_format_stamp_rounds_to_microseconds():
    assert f.format_stamp(1566248117513248000) == '1566248117.513248'
    assert f.format_stamp(1999999999) == '2.000000'
    assert f.format_stamp(0) == '0.000000'


def test_object_classes(tmp_path):
    path = write(tmp_path, 'classes.txt', 'survivor 255 0 0\ndrill 0 128 255\n')
    classes = f.read_object_classes(path)
    assert classes == [f.ObjectClass('survivor', (255, 0, 0)), f.ObjectClass('drill', (0, 128, 255))]
    out = str(tmp_path / 'out.txt')
    f.write_object_classes(out, classes)
    assert f.read_object_classes(out) == classes


@pytest.mark.parametrize('line, detail', [
    ('survivor 256 0 0', 'r \'256\' is not an integer 0-255'),
    ('survivor 1 -1 0', 'g'),
    ('survivor 1 2', 'got 3'),
    ('survivor 1.5 2 3', 'r'),
])
def test_object_classes_bad(tmp_path, line, detail):
    path = write(tmp_path, 'c.txt', line + '\n')
    with pytest.raises(FormatError, match=detail):
        f.read_object_classes(path)


def test_object_classes_duplicate(tmp_path):
    path = write(tmp_path, 'c.txt', 'drill 1 2 3\ndrill 4 5 6\n')
    with pytest.raises(FormatError, match=':2: .*already on line 1'):
        f.read_object_classes(path)


def test_timeseries_round_trip(tmp_path):
    path = tmp_path / 'run.rmse.txt'
    rows = [[1.5, 0.25, 1, 0.25, 0.25, 0.25, 0.2, 1, 0.2, 0.2, 0.2, None],
            [2.5, 0.75, 2, math.sqrt((0.25 ** 2 + 0.75 ** 2) / 2), 0.25, 0.75, 0.7, 2, 0.5, 0.2, 0.7, 0.1]]
    path.write_text(f.timeseries_header() + '\n' + ''.join(f.format_timeseries_row(r) + '\n' for r in rows))
    back = f.read_timeseries(str(path))
    assert [list(r.keys()) for r in back] == [list(f.TIMESERIES_COLUMNS)] * 2
    assert back[0]['relative_RMSE'] is None and back[0]['points'] == 1
    assert back[1]['RMSE'] == pytest.approx(rows[1][3], abs=1e-6)
    assert open(path).readline().split()[1:] == list(f.TIMESERIES_COLUMNS)


def test_timeseries_bad_row(tmp_path):
    path = write(tmp_path, 'r.txt', '1 2 3\n')
    with pytest.raises(FormatError, match=':1: expected 12 columns'):
        f.read_timeseries(path)


def test_only_ascii_digits_are_numbers(tmp_path):
    path = write(tmp_path, 'gt.txt', 'survivor \u0661\u0662 2 3\n')
    with pytest.raises(FormatError, match='is not a number'):
        f.read_ground_truth(path)
    with pytest.raises(ValueError):
        f.parse_stamp_ns('\u0661\u0662.5')


@pytest.mark.parametrize('label', ['fiducial_04', 'fiducial_x', 'fiducial_'])
def test_coded_fiducial_labels_must_be_canonical_like_the_aligner_reads_them(tmp_path, label):
    line = CODED.splitlines()[0].replace('fiducial_4', label, 1)
    with pytest.raises(FormatError, match='fiducial_<tag id>'):
        f.read_coded_artifacts(write(tmp_path, 'x.artifacts', line + '\n'))
