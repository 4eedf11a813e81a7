"""The results picture shows what it says: surveyed (blue), scored (green), missed (red)."""

import numpy as np

from subt_scoring.formats import SurveyedPoint
from subt_scoring.offline.plots import plot_results
from subt_scoring.core.results import build_results
from subt_scoring.core.scoring import GroundTruth, Scorer


def count(img, rgb, tol=0.08):
    return int(np.all(np.abs(img[:, :, :3] - np.array(rgb) / 255.0) < tol, axis=2).sum())


def test_plot_has_the_report_colours(tmp_path):
    import matplotlib.image
    gt = [SurveyedPoint('backpack', (0.0, 0.0, 0.0)), SurveyedPoint('drill', (40.0, 10.0, 0.0))]
    s = Scorer(GroundTruth(gt))
    s.add_position('backpack', 1000000000, (1.0, 1.0, 0.0))
    s.add_position('drill', 2000000000, (49.0, 10.0, 0.0))
    out = tmp_path / 'plot.png'
    plot_results(build_results('r', s, None, 10.0, 20.0), gt, str(out),
                 trajectory=np.array([[0, 0, 0], [40, 10, 0]]))
    img = matplotlib.image.imread(str(out))
    assert count(img, (0x19, 0xc8, 0x19)) > 50     # scored green
    assert count(img, (0xe6, 0x19, 0x19)) > 50     # missed red
    assert count(img, (0x26, 0x59, 0xff)) > 50     # surveyed blue


def test_plot_with_no_report(tmp_path):
    s = Scorer(GroundTruth([SurveyedPoint('backpack', (0.0, 0.0, 0.0))]))
    out = tmp_path / 'not' / 'yet' / 'empty.png'  # the directories are made
    plot_results(build_results('r', s, None, 0.0, 0.0), [], str(out))
    assert out.stat().st_size > 1000


def test_course_outline_walls_are_half_a_width_off_the_centre_line():
    from types import SimpleNamespace
    from subt_scoring.core.markers import course_outline
    drift = SimpleNamespace(points=[(0.0, 0.0), (10.0, 0.0), (10.0, 20.0)], width=6.0)
    (m,) = course_outline([drift])
    assert m.kind == 'lines' and len(m.points) == 8   # 2 segments x 2 walls x 2 ends
    assert m.points[:4] == [(0.0, 3.0, 0.0), (10.0, 3.0, 0.0), (0.0, -3.0, 0.0), (10.0, -3.0, 0.0)]
    assert m.points[4:6] == [(7.0, 0.0, 0.0), (7.0, 20.0, 0.0)]
    assert course_outline([]) == []


def test_plot_into_a_path_under_a_file_is_one_error(tmp_path):
    import pytest
    from subt_scoring.errors import SubtScoringError
    (tmp_path / 'file').write_text('x')
    s = Scorer(GroundTruth([SurveyedPoint('backpack', (0.0, 0.0, 0.0))]))
    with pytest.raises(SubtScoringError, match='cannot make its directory'):
        plot_results(build_results('r', s, None, 0.0, 0.0), [], str(tmp_path / 'file' / 'p.png'))


def test_plot_draws_the_path_and_the_course_outline_under_the_reports(tmp_path):
    import matplotlib.image
    from subt_scoring.offline.plots import OUTLINE, PATH, course_of
    gt = [SurveyedPoint('backpack', (60.0, 0.0, 0.0))]
    s = Scorer(GroundTruth(gt))
    s.add_position('backpack', 1000000000, (61.0, 0.5, 0.0))
    out = tmp_path / 'plot.png'
    path = np.array([[x, 0.5, 0.0] for x in np.linspace(-5, 90, 50)])
    assert course_of('ground_truth/gt_sr_B.txt') == 'sr'
    assert course_of('/x/gt_alpha_1.txt') == ''          # the Urban courses have no outline
    plot_results(build_results('r', s, None, 10.0, 20.0), gt, str(out), trajectory=path,
                 course='sr')
    img = matplotlib.image.imread(str(out))
    rgb = lambda h: tuple(int(h[i:i + 2], 16) for i in (1, 3, 5))
    assert count(img, rgb(PATH), 0.05) > 100             # the robot's path
    assert count(img, rgb(OUTLINE), 0.03) > 300          # the drifts' walls
    assert count(img, (0x19, 0xc8, 0x19)) > 50           # the report on top of them


def test_overview_of_a_sweep(tmp_path):
    from subt_scoring.offline.plots import plot_overview
    gt = [SurveyedPoint('backpack', (0.0, 0.0, 0.0))]
    s = Scorer(GroundTruth(gt))
    s.add_position('backpack', 1000000000, (1.0, 1.0, 0.0))
    r = build_results('a', s, None, 10.0, 20.0)
    out = tmp_path / 'overview.png'
    plot_overview([('a', 'Odometry', r), ('a', 'SLAM', r), ('b', 'Odometry', None)], str(out))
    assert out.stat().st_size > 1000


def test_plot_draws_the_path_the_results_carry(tmp_path):
    """No --trajectory: the results' own path_darpa (a team's: every robot's) is drawn."""
    import matplotlib.image
    from subt_scoring.offline.plots import PATH, result_paths
    gt = [SurveyedPoint('backpack', (60.0, 0.0, 0.0))]
    s = Scorer(GroundTruth(gt))
    s.add_position('backpack', 1000000000, (61.0, 0.5, 0.0))
    results = build_results('r', s, None, 10.0, 20.0)
    rgb = lambda h: tuple(int(h[i:i + 2], 16) for i in (1, 3, 5))
    out = tmp_path / 'none.png'
    plot_results(results, gt, str(out))
    without = count(matplotlib.image.imread(str(out)), rgb(PATH), 0.05)  # text, axes
    results['path_darpa'] = [[float(k), x, 0.5, 0.0] for k, x in enumerate(np.linspace(-5, 90, 50))]
    out = tmp_path / 'path.png'
    plot_results(results, gt, str(out))
    assert count(matplotlib.image.imread(str(out)), rgb(PATH), 0.05) > without + 100
    team = {'team': {}, 'robots': {'a': {'path_darpa': [[0.0, 1, 2, 3], [1.0, 4, 5, 6]]},
                                   'b': {'path_darpa': []}, 'c': {}}}
    paths = result_paths(team)
    assert len(paths) == 1 and paths[0].tolist() == [[1, 2, 3], [4, 5, 6]]
    assert result_paths({'run': 'old file'}) == []
