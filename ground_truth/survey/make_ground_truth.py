#!/usr/bin/env python3
"""Make ground_truth/gt_<course>_<config>.txt and fiducials_<course>.txt from the survey.

Reads only the copies in this directory (artifacts_survey.csv, fiducials_survey.csv;
see README.md for their source) and writes the package's ground-truth files with
`subt_scoring.formats`. Run from anywhere:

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


def main():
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
