"""The shipped ground-truth files agree with the copied DARPA survey (ground_truth/survey/)."""

import csv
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
