#!/usr/bin/env python3
"""Make ground_truth/gt_<course>_<config>.txt and fiducials_<course>.txt from the survey.

Reads only the copies in this directory (Tunnel Circuit: artifacts_survey.csv,
fiducials_survey.csv; Urban Circuit: urban/*.yaml, urban/fiducials_survey.csv; see
README.md and urban/README.md for their sources) and writes the package's ground-truth
files with `subt_scoring.formats`. Run from anywhere:

    .venv/bin/python3 ground_truth/survey/make_ground_truth.py

The output is deterministic; test/unit/test_ground_truth.py checks it against the CSVs.
"""

import csv
import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
GT_DIR = os.path.dirname(HERE)
REPO = os.path.dirname(GT_DIR)

try:
    from subt_scoring import formats
except ImportError:
    sys.path.insert(0, os.path.join(REPO, 'src'))
    from subt_scoring import formats

SOURCE = ("DARPA's public survey, repository subtchallenge/systems_tunnel_ground_truth, "
          "Tunnel_Artifact_Ground_Truth.xlsx (copied as ground_truth/survey/*.csv)")
COURSE_NAMES = {'sr': 'Safety Research', 'ex': 'Experimental'}
FIDUCIAL_IDS = {'sr': (4, 5, 6, 7), 'ex': (24, 25, 26, 27)}
_TAG = re.compile(r'AprilTag \(ID = (\d+)\)')

URBAN_DIR = os.path.join(HERE, 'urban')
URBAN_SOURCE = ("DARPA's public survey, repository subtchallenge/systems_urban_ground_truth "
                "(copied as ground_truth/survey/urban/%s)")
URBAN_COURSES = ('alpha', 'beta')
URBAN_CONFIGS = ('1', '2')
URBAN_FIDUCIAL_IDS = {'alpha': (4, 5, 6, 7), 'beta': (24, 25, 26, 27)}
#: The Urban Circuit's artifact types, as this package spells them (the survey says
#: `cell phone`); formats.LABELS holds the Tunnel Circuit's.
URBAN_LABELS = ('survivor', 'backpack', 'cell_phone', 'gas', 'vent')


def normalise_type(text):
    """'fire extinguisher' -> 'fire_extinguisher'; '-' (no artifact) -> None."""
    text = text.strip()
    if text == '-':
        return None
    label = formats.canonical_label(text.replace(' ', '_'))
    if label not in formats.LABELS:
        raise ValueError('unknown artifact type %r' % text)
    return label


def survey_artifacts(course, config, path=None):
    """[(location, label, (x, y, z))] of one course and configuration, in csv order."""
    path = path or os.path.join(HERE, 'artifacts_survey.csv')
    c = config.lower()
    out = []
    with open(path, newline='') as f:
        for row in csv.DictReader(f):
            if row['course'] != course:
                continue
            label = normalise_type(row['type_config_' + c])
            if label is None:
                continue
            xyz = tuple(float(row[k + '_' + c]) for k in 'xyz')
            out.append((int(row['location']), label, xyz))
    return out


def survey_fiducials(course, path=None):
    """[(tag id, (x, y, z))] of the course's AprilTags, in csv order."""
    path = path or os.path.join(HERE, 'fiducials_survey.csv')
    out = []
    with open(path, newline='') as f:
        for row in csv.DictReader(f):
            m = _TAG.search(row['reference_point'])
            if row['course'] == course and m:
                out.append((int(m.group(1)), tuple(float(row[k]) for k in 'xyz')))
    return out


def normalise_urban_type(text):
    """'cell phone' -> 'cell_phone'; `gas`, `vent` kept; anything else is an error."""
    label = formats.canonical_label(text.strip().replace(' ', '_'))
    if label not in URBAN_LABELS:
        raise ValueError('unknown Urban Circuit artifact type %r' % text)
    return label


def urban_artifacts(course, config, directory=None):
    """[(label, (x, y, z))] of one Urban course (alpha|beta) and configuration (1|2),
    in the yaml's order, darpa frame."""
    import yaml
    path = os.path.join(directory or URBAN_DIR, '%s_artifacts_%s.yaml' % (course, config))
    with open(path) as f:
        doc = yaml.safe_load(f)
    if str(doc.get('frame_id', '')).strip() != 'darpa':
        raise ValueError('%s: frame_id is %r, not darpa' % (path, doc.get('frame_id')))
    return [(normalise_urban_type(a['type']), tuple(float(v) for v in a['position']))
            for a in doc['artifacts']]


def urban_fiducials(course, path=None):
    """[(tag id, (x, y, z))] of an Urban course's AprilTags, in csv order."""
    return survey_fiducials(course, path or os.path.join(URBAN_DIR, 'fiducials_survey.csv'))


def write_urban():
    for course in URBAN_COURSES:
        for config in URBAN_CONFIGS:
            name = '%s_artifacts_%s.yaml' % (course, config)
            header = [
                'Surveyed artifacts, DARPA SubT Urban Circuit, %s course, configuration %s'
                % (course, config),
                "Frame: DARPA 'darpa' frame of the %s course, metres. Columns: label x y z" % course,
                'Source: ' + URBAN_SOURCE % name,
                "Types: the survey's 'cell phone' written cell_phone; gas and vent kept",
                'Written by ground_truth/survey/make_ground_truth.py',
            ]
            points = [formats.SurveyedPoint(label, xyz)
                      for label, xyz in urban_artifacts(course, config)]
            formats.write_ground_truth(
                os.path.join(GT_DIR, 'gt_%s_%s.txt' % (course, config)), points, header=header)
        fids = urban_fiducials(course)
        ids = tuple(i for i, _ in fids)
        if ids != URBAN_FIDUCIAL_IDS[course]:
            raise ValueError('%s: expected AprilTags %s, found %s'
                             % (course, URBAN_FIDUCIAL_IDS[course], ids))
        header = [
            'Surveyed AprilTag fiducials, DARPA SubT Urban Circuit, %s course: '
            'tags %d %d %d on the entrance gate, %d distal' % ((course,) + ids),
            "Frame: DARPA 'darpa' frame of the %s course, metres. "
            "Columns: fiducial_<tag id> x y z" % course,
            'Source: ' + URBAN_SOURCE % 'fiducials_survey.csv',
            'Written by ground_truth/survey/make_ground_truth.py',
        ]
        points = [formats.SurveyedPoint('fiducial_%d' % i, xyz) for i, xyz in fids]
        formats.write_fiducials(os.path.join(GT_DIR, 'fiducials_%s.txt' % course), points,
                                header=header)


def main():
    write_urban()
    for course in ('sr', 'ex'):
        for config in ('A', 'B'):
            arts = survey_artifacts(course, config)
            locs = [a[0] for a in arts]
            header = [
                'Surveyed artifacts, DARPA SubT Tunnel Circuit, %s course (%s), configuration %s'
                % (course, COURSE_NAMES[course], config),
                "Frame: DARPA '%s' course frame, metres. Columns: label x y z" % course,
                'Source: ' + SOURCE,
                'DARPA location numbers, in line order: ' + ' '.join(str(n) for n in locs),
                'Written by ground_truth/survey/make_ground_truth.py',
            ]
            points = [formats.SurveyedPoint(label, xyz) for _, label, xyz in arts]
            formats.write_ground_truth(
                os.path.join(GT_DIR, 'gt_%s_%s.txt' % (course, config)), points, header=header)
        fids = survey_fiducials(course)
        ids = [i for i, _ in fids]
        if tuple(ids) != FIDUCIAL_IDS[course]:
            raise ValueError('%s: expected AprilTags %s, found %s' % (course, FIDUCIAL_IDS[course], ids))
        header = [
            'Surveyed AprilTag fiducials (tag16h5, 0.2286 m), DARPA SubT Tunnel Circuit, '
            '%s course (%s): tags %d %d %d on the entrance gate, %d distal'
            % ((course, COURSE_NAMES[course]) + FIDUCIAL_IDS[course]),
            "Frame: DARPA '%s' course frame, metres. Columns: fiducial_<tag id> x y z" % course,
            'Source: ' + SOURCE.replace('*.csv', 'fiducials_survey.csv'),
            'Written by ground_truth/survey/make_ground_truth.py',
        ]
        points = [formats.SurveyedPoint('fiducial_%d' % i, xyz) for i, xyz in fids]
        formats.write_fiducials(os.path.join(GT_DIR, 'fiducials_%s.txt' % course), points,
                                header=header)


if __name__ == '__main__':
    main()
