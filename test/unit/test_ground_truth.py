"""The shipped ground-truth files agree with the copied DARPA survey (ground_truth/survey/)."""

import csv
import math
import os
import re

import pytest
import yaml

from subt_scoring import formats

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
GT = os.path.join(REPO, 'ground_truth')
SURVEY = os.path.join(GT, 'survey')
TYPES = {'survivor': 'survivor', 'backpack': 'backpack', 'drill': 'drill',
         'fire extinguisher': 'fire_extinguisher', 'cell phone': 'cell_phone'}
CONFIGS = [(c, k) for c in ('sr', 'ex') for k in ('A', 'B')]


def csv_artifacts(course, config):
    k = config.lower()
    rows = []
    with open(os.path.join(SURVEY, 'artifacts_survey.csv'), newline='') as f:
        for row in csv.DictReader(f):
            if row['course'] == course and row['type_config_' + k] != '-':
                rows.append((int(row['location']), TYPES[row['type_config_' + k]],
                             [float(row[a + '_' + k]) for a in 'xyz']))
    return rows


def csv_tags(course):
    tags = []
    with open(os.path.join(SURVEY, 'fiducials_survey.csv'), newline='') as f:
        for row in csv.DictReader(f):
            m = re.search(r'AprilTag \(ID = (\d+)\)', row['reference_point'])
            if row['course'] == course and m:
                tags.append((int(m.group(1)), [float(row[a]) for a in 'xyz']))
    return tags


def header_lines(path):
    with open(path) as f:
        return [line for line in f if line.startswith('#')]


@pytest.mark.parametrize('course,config', CONFIGS)
def test_artifacts_match_survey(course, config):
    path = os.path.join(GT, 'gt_%s_%s.txt' % (course, config))
    points = formats.read_ground_truth(path)
    expected = csv_artifacts(course, config)
    assert len(points) == 20
    assert len(expected) == 20
    for point, (_, label, xyz) in zip(points, expected):
        assert point.label == label
        assert point.label in formats.LABELS
        assert point.position == pytest.approx(xyz, abs=1e-4)
    # the header names the frame, course, configuration, source and location numbers
    header = ''.join(header_lines(path))
    assert "'%s' course frame" % course in header
    assert 'configuration %s' % config in header
    assert 'subtchallenge/systems_tunnel_ground_truth' in header
    assert 'Tunnel_Artifact_Ground_Truth.xlsx' in header
    assert ' '.join(str(loc) for loc, _, _ in expected) in header


@pytest.mark.parametrize('course,config', CONFIGS)
def test_artifacts_match_yaml(course, config):
    points = formats.read_ground_truth(os.path.join(GT, 'gt_%s_%s.txt' % (course, config)))
    with open(os.path.join(SURVEY, '%s_artifacts_%s.yaml' % (course, config.lower()))) as f:
        doc = yaml.safe_load(f)
    assert doc['frame_id'] == course
    assert len(doc['artifacts']) == len(points) == 20
    for point, art in zip(points, doc['artifacts']):
        assert point.label == art['type']
        assert point.position == pytest.approx(art['position'], abs=5e-4 + 1e-9)


def test_sr_configuration_b_examples():
    """Spot checks against the survey spreadsheet's SR configuration B values."""
    points = formats.read_ground_truth(os.path.join(GT, 'gt_sr_B.txt'))
    assert points[0] == formats.SurveyedPoint('fire_extinguisher', (90.5276, 3.8439, 2.401))
    assert points[-1] == formats.SurveyedPoint('cell_phone', (55.5992, 15.9185, 1.313))
    counts = {}
    for p in points:
        counts[p.label] = counts.get(p.label, 0) + 1
    assert sum(counts.values()) == 20 and set(counts) == set(formats.LABELS)


@pytest.mark.parametrize('course,ids', [('sr', (4, 5, 6, 7)), ('ex', (24, 25, 26, 27))])
def test_fiducials_match_survey(course, ids):
    path = os.path.join(GT, 'fiducials_%s.txt' % course)
    points = formats.read_fiducials(path)
    tags = csv_tags(course)
    assert [t for t, _ in tags] == list(ids)
    assert [p.label for p in points] == ['fiducial_%d' % i for i in ids]
    for point, (_, xyz) in zip(points, tags):
        assert point.position == pytest.approx(xyz, abs=1e-4)
    header = ''.join(header_lines(path))
    assert "'%s' course frame" % course in header
    assert 'subtchallenge/systems_tunnel_ground_truth' in header


def test_fiducial_geometry():
    """Gate tags just inside the origin, the distal tag about 30 m in (both courses)."""
    for course, distal in (('sr', 'fiducial_7'), ('ex', 'fiducial_27')):
        points = {p.label: p.position
                  for p in formats.read_fiducials(os.path.join(GT, 'fiducials_%s.txt' % course))}
        gate = [xyz for label, xyz in points.items() if label != distal]
        assert len(gate) == 3 and all(0.5 < xyz[0] < 0.7 for xyz in gate)
        assert 29 < points[distal][0] < 30


# --------------------------------------------------------------------------- Urban Circuit
# Expectations read straight from the copied survey (ground_truth/survey/urban/), with
# this file's own label mapping; the package's writer is not used.

URBAN = os.path.join(SURVEY, 'urban')
URBAN_TYPES = {'survivor': 'survivor', 'backpack': 'backpack', 'cell phone': 'cell_phone',
               'gas': 'gas', 'vent': 'vent'}
URBAN_CONFIGS = [(c, k) for c in ('alpha', 'beta') for k in ('1', '2')]


@pytest.mark.parametrize('course,config', URBAN_CONFIGS)
def test_urban_artifacts_match_yaml(course, config):
    path = os.path.join(GT, 'gt_%s_%s.txt' % (course, config))
    points = formats.read_ground_truth(path)
    with open(os.path.join(URBAN, '%s_artifacts_%s.yaml' % (course, config))) as f:
        doc = yaml.safe_load(f)
    assert doc['frame_id'].strip() == 'darpa'
    assert len(doc['artifacts']) == len(points) == 20
    for point, art in zip(points, doc['artifacts']):
        assert point.label == URBAN_TYPES[art['type']]
        assert point.position == pytest.approx(art['position'], abs=1e-9)
    assert {p.label for p in points} <= set(URBAN_TYPES.values())
    header = ''.join(header_lines(path))
    assert 'Urban Circuit, %s course, configuration %s' % (course, config) in header
    assert 'subtchallenge/systems_urban_ground_truth' in header
    assert '%s_artifacts_%s.yaml' % (course, config) in header


def test_urban_alpha_1_examples():
    """Spot checks against the yaml: first and fifth artifact, the label spellings."""
    points = formats.read_ground_truth(os.path.join(GT, 'gt_alpha_1.txt'))
    assert points[0] == formats.SurveyedPoint('survivor', (14.296, 43.504, 2.028))
    assert points[4] == formats.SurveyedPoint('cell_phone', (9.134, 70.894, 1.08))
    assert {'gas', 'vent', 'cell_phone'} <= {p.label for p in points}


@pytest.mark.parametrize('course,ids', [('alpha', (4, 5, 6, 7)), ('beta', (24, 25, 26, 27))])
def test_urban_fiducials_match_survey(course, ids):
    path = os.path.join(GT, 'fiducials_%s.txt' % course)
    points = formats.read_fiducials(path)
    tags = []
    with open(os.path.join(URBAN, 'fiducials_survey.csv'), newline='') as f:
        for row in csv.DictReader(f):
            m = re.search(r'AprilTag \(ID = (\d+)\)', row['reference_point'])
            if row['course'] == course and m:
                tags.append((int(m.group(1)), [float(row[a]) for a in 'xyz']))
    assert [t for t, _ in tags] == list(ids)
    assert [p.label for p in points] == ['fiducial_%d' % i for i in ids]
    for point, (_, xyz) in zip(points, tags):
        assert point.position == pytest.approx(xyz, abs=1e-4)
    assert 'subtchallenge/systems_urban_ground_truth' in ''.join(header_lines(path))


def test_urban_fiducial_geometry():
    """Gate tags at x ~ 0.5; the distal tag 21 m in (alpha) or 16 m (beta), at gate height."""
    for course, distal, dist in (('alpha', 'fiducial_7', 21.2), ('beta', 'fiducial_27', 15.85)):
        points = {p.label: p.position
                  for p in formats.read_fiducials(os.path.join(GT, 'fiducials_%s.txt' % course))}
        gate = [xyz for label, xyz in points.items() if label != distal]
        assert len(gate) == 3 and all(0.4 < xyz[0] < 0.6 for xyz in gate)
        assert math.hypot(*points[distal][:2]) == pytest.approx(dist, abs=0.1)


def test_generator_is_deterministic(tmp_path):
    """The script rewrites every shipped file byte for byte (Tunnel and Urban)."""
    import importlib.util
    import shutil
    survey = tmp_path / 'ground_truth' / 'survey'
    shutil.copytree(SURVEY, survey)
    spec = importlib.util.spec_from_file_location('mgt', str(survey / 'make_ground_truth.py'))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main()
    for name in ['gt_%s_%s.txt' % ck for ck in CONFIGS + URBAN_CONFIGS] + [
            'fiducials_%s.txt' % c for c in ('sr', 'ex', 'alpha', 'beta')]:
        with open(os.path.join(GT, name)) as a, open(str(tmp_path / 'ground_truth' / name)) as b:
            assert a.read() == b.read(), name
