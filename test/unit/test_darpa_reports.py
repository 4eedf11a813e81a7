"""SubT Challenge data: reports and maps already in darpa (subt_scoring.offline.darpa_reports, the
`subt_challenge` bag of sim/challenge_run.py), read, scored and checked as a user does.

Expectations come from the generator's truth (the positions and verdicts it wrote) and
test/reference.py's own scoring by DARPA's rule against the published list; the bag's
messages are also decoded by genpy (ROS's own, not the package's reader) to show the bag
holds what rosbag records. The map's numbers come from the bag's clouds read with rosbag
and compared with the survey by another k-d tree.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import progress  # (test/progress.py: no deadline, a stall)
from reference import challenge_expected, map_expectations
from test_map_cli import cli, one_line_error  # (the CLI as a user runs it)
from subt_scoring.offline import darpa_reports
from subt_scoring.bags import RawMessage
from subt_scoring.core.config import ScoringConfig
from subt_scoring.errors import ConfigError, FormatError
from subt_scoring.formats import canonical_label, read_given_reports, read_ground_truth

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ART = os.path.join(REPO, 'artifacts')
BAG = os.path.join(ART, 'subt_challenge.bag')
SURVEY = os.path.join(ART, 'subt_challenge_survey.pcd')
LIST = os.path.join(ART, 'subt_challenge_artifacts.csv')
REPORTS_CSV = os.path.join(ART, 'subt_challenge_reports.csv')
TRUTH = os.path.join(ART, 'subt_challenge.truth.json')
CONVERT = os.path.join(os.path.dirname(sys.executable), 'rosbags-convert')
TOPIC = '/subt/artifact_reports'

needs_bag = pytest.mark.skipif(not (os.path.exists(BAG) and os.path.exists(SURVEY)),
                               reason='the subt_challenge bag is made by make bags')


@pytest.fixture(scope='module')
def truth():
    with open(TRUTH) as f:
        return json.load(f)


def cfg(tmp_path, **kw):
    return ScoringConfig(ground_truth=LIST, results=str(tmp_path / 'r.json'),
                         mode=kw.pop('mode', 'unique'), **kw)


# ---------------------------------------------------------------- the files as DARPA has them

def test_the_committed_text_files_are_the_generators():
    from subt_scoring.sim import challenge_run
    for _, name, text in challenge_run.ChallengeRun().text_files():
        with open(os.path.join(ART, name)) as f:
            assert f.read() == text, name


def test_map_analysis_artifact_lists_read_with_our_names(truth, tmp_path):
    """`type x y z`, tabs and spaces (map_analysis's artifacts.csv): DARPA's names mapped
    to ours where we have them, free names kept."""
    points = read_ground_truth(LIST)
    listed = [a for a in truth['artifacts'] if a['published']]
    assert [p.label for p in points] == [a['type'] for a in listed]
    assert {'cube', 'gas', 'rope', 'helmet', 'fire_extinguisher', 'cell_phone'} <= {
        p.label for p in points}
    shifted = np.array(listed[0]['position']) + listed[0]['resurveyed_by']
    assert np.allclose(points[0].position, shifted, atol=5e-4)
    path = tmp_path / 'artifacts.csv'
    path.write_text('gas     7.07\t0.0\t5.0\nCube\t0.0\t0.0\t0.0\nextinguisher\t-7.07\t0.0\t-5.0\n')
    assert [(p.label, p.position) for p in read_ground_truth(path)] == [
        ('gas', (7.07, 0.0, 5.0)), ('cube', (0.0, 0.0, 0.0)),
        ('fire_extinguisher', (-7.07, 0.0, -5.0))]


def test_type_names_in_our_spelling():
    assert canonical_label('Cell Phone') == 'cell_phone'
    assert canonical_label(' Fire  Extinguisher ') == 'fire_extinguisher'
    assert canonical_label('phone') == 'cell_phone' and canonical_label('Survivor') == 'survivor'
    assert canonical_label('cube') == 'cube' and canonical_label('Rope') == 'rope'


# ---------------------------------------------------------------- reading the message

@needs_bag
def test_the_bag_holds_darpas_message_as_rosbag_records_it(truth):
    """The connection's definition is DARPA's message with its dependency, its md5 the one
    genmsg computes from it (so rostopic and rosbag play take it), and genpy, decoding with
    it, reads back what the generator wrote."""
    import genpy.dynamic
    import rosbag
    with rosbag.Bag(BAG) as bag:
        (info,) = [c for c in bag._get_connections() if c.topic == TOPIC]
        assert info.datatype == 'subt_ros/ArtifactReport'
        assert 'MSG: geometry_msgs/Point' in info.msg_def
        cls = genpy.dynamic.generate_dynamic(info.datatype, info.msg_def)[info.datatype]
        assert cls._md5sum == info.md5sum
        msgs = []
        for _, (_, data, _, _, _), _ in bag.read_messages(topics=[TOPIC], raw=True):
            m = cls()
            m.deserialize(data)
            msgs.append(m)
    assert len(msgs) == len(truth['reports'])
    for m, r in zip(msgs, truth['reports']):
        assert m.timestamp.to_nsec() == r['stamp_ns']
        assert m.reported_artifact_type == r['reported_type']
        p = m.reported_artifact_position
        assert [p.x, p.y, p.z] == r['position']
        assert (m.closest_artifact_name, m.distance, m.points_scored, m.total_score) == (
            r['closest_artifact_name'], r['distance'], r['points_scored'], r['total_score'])


def check_reports(reports, truth):
    assert len(reports) == len(truth['reports'])
    for got, r in zip(reports, truth['reports']):
        assert got.stamp_ns == r['stamp_ns'] and got.reported_type == r['reported_type']
        assert list(got.position) == r['position']
        v = got.verdict
        assert (v.closest_artifact_name, v.distance, v.points_scored, v.total_score) == (
            r['closest_artifact_name'], r['distance'], r['points_scored'], r['total_score'])


@needs_bag
def test_reports_read_with_the_bags_own_definition(truth):
    check_reports(darpa_reports.read_bag_reports([BAG]), truth)


@needs_bag
@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_ros2_copies_read_the_same(truth, tmp_path, storage):
    if not os.path.exists(CONVERT):
        pytest.skip('rosbags-convert is not installed (pip install rosbags, requirements.txt)')
    dst = str(tmp_path / storage)
    p = progress.run([CONVERT, '--src', BAG, '--dst', dst, '--dst-storage', storage],
                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert p.returncode == 0, p.stdout
    check_reports(darpa_reports.read_bag_reports([dst]), truth)
    bare = [os.path.join(dst, n) for n in os.listdir(dst) if not n.endswith('.yaml')]
    check_reports(darpa_reports.read_bag_reports(bare), truth)


def serialized(definition, msgtype, **fields):
    """A message of `definition` in ROS 1 serialization, made with rosbags."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    name = msgtype.replace('/', '/msg/', 1)
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(definition, name))
    noetic = get_typestore(Stores.ROS1_NOETIC).types
    values = {'timestamp': noetic['builtin_interfaces/msg/Time'](sec=10, nanosec=5),
              'reported_artifact_type': 'Cube',
              'reported_artifact_position': noetic['geometry_msgs/msg/Point'](1.0, 2.0, 3.0)}
    values.update(fields)
    kept = {k: v for k, v in values.items() if k in {f for f, _ in store.fielddefs[name][1]}}
    return bytes(store.serialize_ros1(store.types[name](**kept), name))


def raw(data, definition=darpa_reports.ARTIFACT_REPORT_DEFINITION,
        msgtype='map_analysis/ArtifactReport', record_ns=99):
    return RawMessage('a.bag', TOPIC, msgtype, definition, 'msg', 'ros1', record_ns, data)


def test_map_analysis_reports_with_a_blank_verdict():
    """map_analysis's own type, its verdict fields left blank (it judges reports itself):
    read, with no verdict; a zero timestamp takes the record time."""
    data = serialized(darpa_reports.ARTIFACT_REPORT_DEFINITION, 'map_analysis/ArtifactReport',
                      closest_artifact_name='', distance=0.0, points_scored=0, total_score=0)
    (r,) = darpa_reports.decode_reports([raw(data)])
    assert (r.label, r.stamp_ns, r.position, r.verdict) == ('cube', 10000000005, (1.0, 2.0, 3.0),
                                                            None)
    from rosbags.typesys import Stores, get_typestore
    zero = serialized(darpa_reports.ARTIFACT_REPORT_DEFINITION, 'map_analysis/ArtifactReport',
                      timestamp=get_typestore(Stores.EMPTY).types['builtin_interfaces/msg/Time'](
                          sec=0, nanosec=0),
                      closest_artifact_name='cube_1', distance=0.5, points_scored=1,
                      total_score=1)
    (r,) = darpa_reports.decode_reports([raw(zero)])
    assert r.stamp_ns == 99 and r.verdict.distance == 0.5 and r.verdict.total_score == 1


def test_a_bag_without_a_definition_is_read_with_darpas():
    data = serialized(darpa_reports.ARTIFACT_REPORT_DEFINITION, 'subt_ros/ArtifactReport',
                      closest_artifact_name='', distance=-1.0, points_scored=0, total_score=4)
    (r,) = darpa_reports.decode_reports([raw(data, definition='')])
    assert r.verdict.distance == -1.0 and r.verdict.total_score == 4


def test_reports_that_do_not_fit_are_one_line_errors():
    short = 'time timestamp\nstring reported_artifact_type\n'
    with pytest.raises(FormatError, match=r'a\.bag:/subt/artifact_reports message 1 .*has no '
                       r'field reported_artifact_position'):
        darpa_reports.decode_reports([raw(serialized(short, 'x/Short'), short, 'x/Short')])
    with pytest.raises(FormatError, match='do not decode'):
        darpa_reports.decode_reports([raw(b'\x01\x02\x03')])
    with pytest.raises(FormatError, match='rosbags can parse'):
        darpa_reports.decode_reports([raw(b'', definition='int32[[ x')])
    from rosbags.typesys import Stores, get_typestore
    Point = get_typestore(Stores.ROS1_NOETIC).types['geometry_msgs/msg/Point']
    nan = serialized(darpa_reports.ARTIFACT_REPORT_DEFINITION, 'subt_ros/ArtifactReport',
                     reported_artifact_position=Point(float('nan'), 0.0, 0.0),
                     closest_artifact_name='', distance=0.0, points_scored=0, total_score=0)
    with pytest.raises(FormatError, match='not finite'):
        darpa_reports.decode_reports([raw(nan)])


# ---------------------------------------------------------------- a reports file

def test_reports_files(tmp_path):
    p = tmp_path / 'r.txt'
    p.write_text('# two reports\ncube 1 2 3\nCell_Phone\t4 5 6  # a comment\n')
    assert [(r.reported_type, r.stamp_ns, r.position) for r in read_given_reports(p)] == [
        ('cube', None, (1.0, 2.0, 3.0)), ('Cell_Phone', None, (4.0, 5.0, 6.0))]
    p.write_text('time,type,x,y,z\n12.5,Cell Phone,1,2,3\n3.25, gas ,4,5,6\n')
    got = darpa_reports.read_file_reports(str(p))
    assert [(r.label, r.stamp_ns) for r in got] == [('gas', 3250000000), ('cell_phone', 12500000000)]
    for text, fragment in [('cube 1 2\n', ':1: expected 4 columns'),
                           ('cube 1 2 3\n5 gas 1 2 3\n', ":2: expected 4 columns 'type x y z' "
                            "(as the file's first line), got 5"),
                           ('x cube 1 2 3\n', "time 'x' is not ROS time"),
                           ('cube 1 y 3\n', "y 'y' is not a number"),
                           ('1.5 ? 1 2 3\n', "type '?' is not a word")]:
        p.write_text(text)
        with pytest.raises(FormatError) as e:
            read_given_reports(p)
        assert fragment in str(e.value) and str(p) in str(e.value)


# ---------------------------------------------------------------- scoring, DARPA's way

@needs_bag
def test_scored_by_darpas_rules_as_the_reference(truth, tmp_path):
    run = darpa_reports.score_offline(cfg(tmp_path), [BAG])
    res = run.results
    expected = challenge_expected(truth, LIST)
    assert [d['scored'] for d in res['reports_detail']] == [s for _, _, s in expected]
    for d, (gi, error, _) in zip(res['reports_detail'], expected):
        if error is None:
            assert d['status'] == 'unknown_label' and d['position'] is None
        else:
            assert d['gt_index'] == gi and d['error'] == pytest.approx(error, abs=1e-9)
    assert res['score'] == sum(s for _, _, s in expected) == 9 and res['reports'] == 14
    assert res['mode'] == 'unique' and res['threshold'] == 5.0
    assert res['length_m'] is None and res['length_reason']
    assert res['alignment']['given'] and res['alignment']['fiducials'] == []
    import rosbag
    with rosbag.Bag(BAG) as bag:   # the bag's span, as ROS's own reader gives it
        assert res['duration_s'] == pytest.approx(bag.get_end_time() - bag.get_start_time(),
                                                  abs=1e-6)
    table = run.table().splitlines()
    assert [c.strip() for c in table[2].strip('|').split('|')][:4] == [
        'subt_challenge', '-', 'SLAM', '9/14']
    # the rope's second report is a duplicate under DARPA's rules; every report counts in
    # the paper's
    paper = darpa_reports.score_offline(cfg(tmp_path, mode='paper'), [BAG]).results
    assert paper['score'] == 10


@needs_bag
def test_our_verdicts_beside_darpas_differ_where_the_generator_made_them(truth, tmp_path):
    block = darpa_reports.score_offline(cfg(tmp_path), [BAG]).results['darpa_verdicts']
    expected = challenge_expected(truth, LIST)
    assert block['reports'] == 14 and block['without_verdict'] == 0
    assert [i for i, e in enumerate(block['detail']) if not e['agree']] == truth['disagreeing']
    assert block['differ'] == 2 and block['agree'] == 12
    assert block['darpa_score'] == 11
    for e, r, (_, error, scored) in zip(block['detail'], truth['reports'], expected):
        assert e['darpa']['distance'] == r['distance']
        assert e['ours']['points_scored'] == int(scored)
        assert e['ours']['distance'] == (None if error is None else pytest.approx(error, abs=1e-9))
    survivor, vent = (block['detail'][i] for i in truth['disagreeing'])
    assert survivor['differences'] == ['distance: DARPA 4.795 m (rescue_randy_1), ours 5.384 m',
                                       'points: DARPA 1, ours 0']
    assert vent['differences'][0].startswith("DARPA's vent_1 is 0.539 m away, ours has no vent")


def test_inputs_are_checked_together(tmp_path):
    with pytest.raises(ConfigError, match='one of them'):
        darpa_reports.score_offline(cfg(tmp_path))
    with pytest.raises(ConfigError, match="mode: 'darpa'"):
        darpa_reports.score_offline(cfg(tmp_path, mode='darpa'), file=REPORTS_CSV)
    with pytest.raises(ConfigError, match='no coded artifacts'):
        ScoringConfig(ground_truth=LIST, results='r.json', reports_topic=TOPIC,
                      artifacts=LIST).validate()
    ScoringConfig(ground_truth=LIST, results='r.json', reports_topic=TOPIC).validate()


# ---------------------------------------------------------------- one command each

@needs_bag
def test_one_command_gives_table_i_with_the_map_and_the_differences(truth, tmp_path):
    out = tmp_path / 'run.json'
    png = tmp_path / 'fig6.png'
    p = cli('score', '--reports-bag', BAG, '--ground-truth', LIST, '--ground-truth-cloud', SURVEY,
            '--cloud-bag', BAG, '--cloud-topic', '/cloud', '--json', out, '--plot', png,
            '--csv', tmp_path / 'run.csv')
    assert p.returncode == 0, p.stderr
    res = json.loads(out.read_text())
    row = [c.strip() for c in p.stdout.splitlines()[4].strip('|').split('|')]
    assert row[:4] == ['subt_challenge', '-', 'SLAM', '9/14']
    assert row[-2:] == ['%.1f%%' % res['map']['coverage'], '%.1f%%' % res['map']['deviation']]
    assert res['map']['alignment_given'] is True and res['map']['aligned_on'] == []
    # what the numbers depend on: the list and the survey (no fiducials: nothing aligned)
    assert [f['role'] for f in res['provenance']['files']] == ['ground_truth',
                                                               'ground_truth_cloud']
    assert "DARPA's verdicts: 12 of 14 reports agree, 2 differ (DARPA's score 11, ours 9)" \
        in p.stdout
    differ = [l for l in p.stdout.splitlines() if l.startswith('  differs: ')]
    assert len(differ) == 2 and 'survivor' in differ[0] and 'vent' in differ[1]
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert (tmp_path / 'run.rmse.txt').read_text().count('\n') == 1 + 12   # a row per match
    # the same reports as a file: the same verdicts (no DARPA verdict to check)
    f = tmp_path / 'file.json'
    assert cli('score', '--reports-file', REPORTS_CSV, '--ground-truth', LIST,
               '--json', f).returncode == 0
    from_file = json.loads(f.read_text())
    assert from_file['reports_detail'] == res['reports_detail']
    assert from_file['darpa_verdicts']['reports'] == 0


@needs_bag
def test_a_map_in_darpa_needs_no_tf(truth):
    """`subt_score map` on the bag's /cloud (frame darpa) alone: the reference's numbers."""
    import rosbag
    with rosbag.Bag(BAG) as bag:
        clouds = [np.frombuffer(m.data, '<f4').reshape(-1, 3).astype(float)
                  for _, m, _ in bag.read_messages(topics=['/cloud'])]
    try:
        import open3d as o3d
        gt = np.asarray(o3d.io.read_point_cloud(SURVEY).points, dtype=float)
    except ImportError:
        from subt_scoring.maps.cloud_io import read_point_cloud
        gt = read_point_cloud(SURVEY).points
    coverage, deviation, points, gt_points = map_expectations(np.vstack(clouds), gt)
    from subt_scoring.maps import evaluation
    run = evaluation.score(evaluation.MapOptions(ground_truth_cloud=SURVEY, cloud_bags=[BAG],
                                                 cloud_topic='/cloud'))
    block = run.json()
    assert block['alignment_given'] and block['messages_used'] == truth['map']['messages']
    assert (block['points'], block['ground_truth_points']) == (points, gt_points)
    assert block['coverage'] == pytest.approx(coverage, abs=1e-6)
    assert block['deviation'] == pytest.approx(deviation, abs=1e-6)
    # ghosts are the deviation: all of them, nothing else
    ghosts = truth['map']['ghosts_per_message'] * truth['map']['messages']
    assert block['deviation'] == pytest.approx(100.0 * ghosts / points, abs=0.05)


@needs_bag
def test_options_that_contradict_reports_in_darpa(tmp_path):
    base = ['score', '--reports-bag', BAG, '--ground-truth', LIST]
    one_line_error(cli(*base, '--fiducials', LIST, '--odom-only'),
                   '--odom-only, --fiducials: the reports are in darpa already')
    one_line_error(cli(*base, '--reports-file', REPORTS_CSV), 'one of them')
    one_line_error(cli(*base, '--reports-topic', '/cloud'),
                   'subt_challenge.bag:/cloud message 1', 'has no field timestamp')
    one_line_error(cli(*base[:-2], '--reports-topic', '/nope', '--ground-truth', LIST),
                   'subt_challenge.bag: no topic /nope (topics: /cloud, /subt/artifact_reports)')
    one_line_error(cli('score', '--bag', BAG, '--ground-truth', LIST), '--fiducials')
