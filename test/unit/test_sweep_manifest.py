"""The sweep's manifest: what it plans, and every bad manifest refused before anything
runs with one line naming the file and line (`subt_score sweep` runs nothing then)."""

import os
import textwrap
import xml.etree.ElementTree as ElementTree

import pytest

from subt_scoring.errors import FormatError, SubtScoringError
from subt_scoring.offline.sweep import cell_launch, plan
from subt_scoring.offline.sweep_manifest import read_manifest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
BAG = os.path.join(REPO, 'artifacts', 'sample_sr.bag')
pytestmark = pytest.mark.skipif(not os.path.isfile(BAG), reason='the sample bag is built')


def manifest(tmp_path, text):
    path = tmp_path / 'm.yaml'
    path.write_text(textwrap.dedent(text).replace('BAG', BAG))
    return str(path)


GOOD = '''\
    runs:
      - bag: BAG
        rate: 20
        args: {play_args: -u 60}
      - bag: BAG
        name: again
    systems:
      - name: Odometry
        system: odom_only
      - name: KISS
        system: kiss_icp
        params: {voxel_size: 1.0}
        runs: []
      - name: Mine yaw
        system: launch
        launch: mine.launch
        launch_args: {robot: chinook}
        args: {yaw_only: true}
        runs: [again]
    '''


def write_launch(tmp_path):
    (tmp_path / 'mine.launch').write_text('<launch><arg name="robot" default="x"/></launch>')


def test_a_good_manifest_plans_its_cells_run_by_run(tmp_path):
    write_launch(tmp_path)
    m = read_manifest(manifest(tmp_path, GOOD))
    assert [(r.name, s.name) for r, s in m.cells()] == [
        ('sample_sr', 'Odometry'), ('again', 'Odometry'), ('again', 'Mine yaw')]
    run = m.runs[0]
    assert run.course == 'sr' and run.config == 'B' and run.rate == 20.0
    assert run.artifacts == BAG + '.artifacts'
    assert run.ground_truth.endswith('ground_truth/gt_sr_B.txt')
    assert 230 < run.duration_s < 250
    specs = plan(m)
    assert [s.directory for s in specs] == ['cells/sample_sr/Odometry', 'cells/again/Odometry',
                                            'cells/again/Mine_yaw']
    assert all(s.reports == 7 for s in specs)


def test_the_cell_launch_includes_score_launch_and_the_users_launch(tmp_path):
    write_launch(tmp_path)
    m = read_manifest(manifest(tmp_path, GOOD))
    root = ElementTree.fromstring(cell_launch(m.runs[1], m.systems[2]))
    score, mine = root.findall('include')
    args = {a.get('name'): a.get('value') for a in score.findall('arg')}
    assert score.get('file') == '$(find subt_scoring)/launch/score.launch'
    assert args['bag'] == BAG and args['algorithm'] == 'Mine yaw' and args['yaw_only'] == 'true'
    assert args['record'] == '{WORK}/recording.bag' and 'slam' not in args
    assert mine.get('file') == str(tmp_path / 'mine.launch')
    assert {a.get('name'): a.get('value') for a in mine.findall('arg')} == {'robot': 'chinook'}
    kiss = ElementTree.fromstring(cell_launch(m.runs[0], m.systems[1]))
    assert {a.get('name'): a.get('value') for a in kiss.find('include').findall('arg')}['slam'] \
        == 'kiss_icp'
    assert [(p.get('name'), p.get('value')) for p in kiss.findall('param')] == [
        ('/kiss_icp_node/voxel_size', '1.0')]


@pytest.mark.parametrize('text, line, words', [
    ('runs:\n  - bag: BAG\n    colour: red\nsystems:\n  - {name: O, system: odom_only}\n',
     3, "got 'colour'"),
    ('runs:\n  - bag: /no/such.bag\nsystems:\n  - {name: O, system: odom_only}\n',
     2, 'no such file /no/such.bag'),
    ('runs:\n  - bag: BAG\nsystems:\n  - name: Mine\n    system: launch\n',
     4, 'launch: PATH'),
    ('runs:\n  - bag: BAG\nsystems:\n  - {name: S, system: replay}\n',
     4, 'sample_sr'),
    ('runs:\n  - bag: BAG\nsystems:\n  - {name: K, system: kiss_icp}\n',
     4, '/chinook/ouster/points'),
    ('runs:\n  - bag: BAG\nsystems:\n  - {name: O, system: cartographer}\n',
     4, "got 'cartographer'"),
    ('runs:\n  - bag: BAG\n    args: {rate: 3}\nsystems:\n  - {name: O, system: odom_only}\n',
     3, 'rate is set from'),
    ('runs:\n  - bag: BAG\n    args: {colour: 3}\nsystems:\n  - {name: O, system: odom_only}\n',
     3, "got 'colour'"),
    ('runs:\n  - bag: BAG\nsystems:\n  - {name: K, system: kiss_icp, params: {speed: 1}}\n',
     4, "got 'speed'"),
    ('runs:\n  - bag: BAG\nsystems:\n  - {name: O, system: odom_only}\n'
     '  - {name: O, system: odom_only}\n', 5, 'also on line 4'),
    ('runs:\n  - bag: BAG\nsystems:\n  - {name: O, system: odom_only, runs: [x]}\n',
     4, "names 'x'"),
    ('runs:\n  - bag: BAG\n    rate: -1\nsystems:\n  - {name: O, system: odom_only}\n',
     3, 'got -1'),
    ('runs:\n  - bag: BAG\n    course: moon\nsystems:\n  - {name: O, system: odom_only}\n',
     3, 'got moon 1'),
    ('runs:\n  - bag: BAG\n    map: {last: true}\nsystems:\n  - {name: O, system: odom_only}\n',
     3, 'map: a topic'),
    ('runs:\n  - bag: BAG\n    map: {topic: /m, last: 1}\nsystems:\n  - {name: O, system: odom_only}\n',
     3, 'map: last as true or false'),
    ('runs:\n  - bag: BAG\n    map: {topic: /m, crop: [1, 2]}\nsystems:\n'
     '  - {name: O, system: odom_only}\n', 3, 'map: crop as'),
    ('runs:\n  - bag: BAG\nsystems:\n  - {name: O, system: odom_only, map: {topic: /m, voxel: 0}}\n',
     4, 'map: voxel as a number > 0'),
    ('runs:\n  - bag: BAG\n    map: {topic: /m, ground_truth_cloud: none.pcd}\nsystems:\n'
     '  - {name: O, system: odom_only}\n', 3, 'no such file'),
    ('runs: [\nsystems:\n', 3, 'YAML'),
    ('runs:\n  - bag: BAG\n', 1, 'it has no systems'),
])
def test_a_bad_manifest_is_refused_naming_its_line(tmp_path, text, line, words):
    path = manifest(tmp_path, text)
    with pytest.raises(FormatError) as e:
        read_manifest(path)
    assert str(e.value).startswith('%s:%d: expected ' % (path, line)), str(e.value)
    assert words in str(e.value)
    assert '\n' not in str(e.value)


def test_a_missing_manifest(tmp_path):
    with pytest.raises(SubtScoringError, match='no such file'):
        read_manifest(str(tmp_path / 'none.yaml'))


def test_a_map_entry_becomes_score_launchs_map_arguments(tmp_path):
    cloud = tmp_path / 'survey.pcd'
    cloud.write_text('not read here')
    m = read_manifest(manifest(tmp_path, """\
        runs:
          - bag: BAG
            map: {topic: /chinook/ouster/points, ground_truth_cloud: survey.pcd}
          - bag: BAG
            name: plain
        systems:
          - name: Odometry
            system: odom_only
          - name: Whole maps
            system: odom_only
            map: {topic: /slam/map, last: true, tolerance: 0.5, voxel: 0.1,
                  crop: [0, -10, -5, 50, 10, 5]}
        """))

    def args(run, system):
        root = ElementTree.fromstring(cell_launch(m.runs[run], m.systems[system]))
        return {a.get('name'): a.get('value') for a in root.find('include').findall('arg')}
    a = args(0, 0)
    assert a['map_topic'] == '/chinook/ouster/points'
    assert a['ground_truth_cloud'] == str(cloud)
    assert 'map_topic' not in args(1, 0)
    b = args(1, 1)   # the system's own map:
    assert (b['map_topic'], b['map_last'], b['map_tolerance'], b['map_voxel']) == (
        '/slam/map', 'true', '0.5', '0.1')
    assert b['map_crop'] == '0.0 -10.0 -5.0 50.0 10.0 5.0'
    assert args(0, 1)['map_topic'] == '/slam/map'   # it wins over the run's
