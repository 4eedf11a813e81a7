"""ROS 2 bags (rosbag2 sqlite3 and MCAP) read for offline scoring, without a master.

The sample run's ROS 1 bag is converted here with `rosbags-convert` (PyPI rosbags) into
rosbag2 directories of both storages, plain and zstd-compressed (whole files, each
message, MCAP chunks), plus an lz4-chunked MCAP written with the `mcap` package, and
the bare .db3 and .mcap files. Each must score as the ROS 1 original does (statuses
and score equal, positions within 1e-9 m) and as this file's own reference computes
from the generator's truth (test/reference.py). Damaged copies (truncated, bytes
overwritten, metadata.yaml missing, naming a missing file, an unknown storage) are
refused with one FormatError line, in a child process that must not crash.
"""

import json
import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import rosbag
import rospy
from tf2_msgs.msg import TFMessage

import progress  # (test/progress.py: no deadline, a stall)
from conftest import run_damage_script
from reference import expected_reports, odom_point, read_points as points
from subt_scoring.offline import offline
from subt_scoring.bags import open_bag
from subt_scoring.core.config import ScoringConfig
from subt_scoring.errors import FormatError, SubtScoringError
from subt_scoring.offline.offline import TfOptions
from subt_scoring.offline.tf_source import read_bags
from test_tf_source import tf

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ARTIFACTS = os.path.join(REPO, 'artifacts')
BAG = os.path.join(ARTIFACTS, 'sample_sr.bag')
MAIN = os.path.join(ARTIFACTS, 'sample_sr.bag.artifacts')
LOOP_BAG = os.path.join(ARTIFACTS, 'sr_B_loop.bag')
GT = os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt')
FIDUCIALS = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')
CLI = os.path.join(REPO, 'scripts', 'subt_score')
CONVERT = os.path.join(os.path.dirname(sys.executable), 'rosbags-convert')
SAME_M = 1e-9  # ROS 2 copy against the ROS 1 original: the same doubles, the same tf2
TOL = 1e-6     # against the truth, as test_offline
S = 1000000000

pytestmark = pytest.mark.skipif(not os.path.exists(BAG), reason='the sample bag is made by make bags')

# name -> rosbags-convert options
CONVERSIONS = {
    'sqlite3': ['--dst-storage', 'sqlite3'],
    'sqlite3_zstd_file': ['--dst-storage', 'sqlite3', '--compress', 'zstd', '--compress-mode', 'file'],
    'sqlite3_zstd_message': ['--dst-storage', 'sqlite3', '--compress', 'zstd',
                             '--compress-mode', 'message'],
    'mcap': ['--dst-storage', 'mcap'],
    'mcap_zstd_chunks': ['--dst-storage', 'mcap', '--compress', 'zstd', '--compress-mode', 'storage'],
    'mcap_zstd_file': ['--dst-storage', 'mcap', '--compress', 'zstd', '--compress-mode', 'file'],
}


def convert(src, dst, options):
    proc = progress.run([CONVERT, '--src', src, '--dst', dst] + options, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True)
    assert proc.returncode == 0, proc.stdout
    return dst


def rechunk_mcap(src, dst, compression):
    """The MCAP file `src` rewritten by the mcap package with `compression` chunks."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer
    with open(src, 'rb') as f_in, open(dst, 'wb') as f_out:
        reader = make_reader(f_in)
        writer = Writer(f_out, compression=CompressionType[compression.upper()], chunk_size=64 * 1024)
        writer.start(profile=reader.get_header().profile, library='subt_scoring tests')
        summary = reader.get_summary()
        schemas = {sid: writer.register_schema(s.name, s.encoding, s.data)
                   for sid, s in summary.schemas.items()}
        channels = {cid: writer.register_channel(c.topic, c.message_encoding, schemas[c.schema_id],
                                                 c.metadata)
                    for cid, c in summary.channels.items()}
        for _, channel, message in reader.iter_messages(log_time_order=False):
            writer.add_message(channels[channel.id], message.log_time, message.data,
                               message.publish_time, message.sequence)
        writer.finish()
    return dst


def only_file(directory, suffix):
    (name,) = [n for n in os.listdir(directory) if n.endswith(suffix)]
    return os.path.join(directory, name)


@pytest.fixture(scope='module')
def copies(tmp_path_factory):
    """name -> path of every ROS 2 copy of the sample run."""
    out = tmp_path_factory.mktemp('rosbag2')
    paths = {name: convert(BAG, str(out / name), options) for name, options in CONVERSIONS.items()}
    paths['mcap_lz4_chunks'] = str(out / 'mcap_lz4_chunks')
    os.mkdir(paths['mcap_lz4_chunks'])
    rechunk_mcap(only_file(paths['mcap'], '.mcap'),
                 os.path.join(paths['mcap_lz4_chunks'], 'mcap_lz4_chunks.mcap'), 'lz4')
    shutil.copy(os.path.join(paths['mcap'], 'metadata.yaml'), paths['mcap_lz4_chunks'])
    with open(os.path.join(paths['mcap_lz4_chunks'], 'metadata.yaml')) as f:
        text = f.read().replace('mcap.mcap', 'mcap_lz4_chunks.mcap')
    with open(os.path.join(paths['mcap_lz4_chunks'], 'metadata.yaml'), 'w') as f:
        f.write(text)
    paths['bare_db3'] = only_file(paths['sqlite3'], '.db3')
    paths['bare_mcap'] = only_file(paths['mcap'], '.mcap')
    return paths


def config(tmp_path, name='run'):
    return ScoringConfig(ground_truth=GT, fiducials=FIDUCIALS, artifacts=MAIN,
                         results=str(tmp_path / (name + '.json')), algorithm='Odometry')


def score(bag, tmp_path, **kw):
    return offline.score(config(tmp_path), TfOptions(bags=[bag], odom_only=True, **kw)).results


@pytest.fixture(scope='module')
def original(tmp_path_factory):
    return score(BAG, tmp_path_factory.mktemp('ros1'))


@pytest.fixture(scope='module')
def truth():
    with open(os.path.join(ARTIFACTS, 'sample_sr.truth.json')) as f:
        return json.load(f)


def assert_same_results(ours, original):
    """The results (or their `final` block, which has no run length) of two runs agree."""
    assert set(ours) == set(original)
    for key in ('score', 'reports', 'score_2d', 'duration_s', 'length_m'):
        assert ours.get(key) == original.get(key), key
    for key in ('rmse', 'min_error', 'max_error', 'rmse_2d', 'relative_rmse'):
        assert ours.get(key) == pytest.approx(original.get(key), abs=SAME_M), key
    assert len(ours['reports_detail']) == len(original['reports_detail'])
    for a, b in zip(ours['reports_detail'], original['reports_detail']):
        assert (a['label'], a['time'], a['status'], a['gt_index']) == \
               (b['label'], b['time'], b['status'], b['gt_index'])
        assert (a['position'] is None) == (b['position'] is None)
        if a['position'] is not None:
            assert np.linalg.norm(np.subtract(a['position'], b['position'])) < SAME_M


@pytest.mark.parametrize('name', list(CONVERSIONS) + ['mcap_lz4_chunks', 'bare_db3', 'bare_mcap'])
def test_copy_scores_as_the_ros1_original_and_the_truth(copies, name, original, truth, tmp_path):
    ours = score(copies[name], tmp_path)
    assert_same_results(ours, original)
    exp = expected_reports(truth['reports']['sample_sr.bag.artifacts'], points(GT),
                           dict(points(FIDUCIALS)), odom_point)
    assert [d['status'] for d in ours['reports_detail']] == [e[2] for e in exp]
    assert ours['score'] == sum(e[2] == 'scored' for e in exp)
    for d, e in zip(ours['reports_detail'], exp):
        assert np.linalg.norm(np.array(d['position']) - e[3]) < TOL


def test_containers_are_told_by_content(copies, tmp_path):
    kinds = {name: open_bag(copies[name]).container for name in ('sqlite3', 'mcap', 'bare_db3',
                                                                  'bare_mcap')}
    assert kinds == {'sqlite3': 'rosbag2 sqlite3 (.db3)', 'mcap': 'MCAP',
                     'bare_db3': 'rosbag2 sqlite3 (.db3)', 'bare_mcap': 'MCAP'}
    # a name says nothing: an MCAP file called .bag is an MCAP file
    renamed = str(tmp_path / 'run.bag')
    shutil.copy(copies['bare_mcap'], renamed)
    ros1 = read_bags([BAG])
    other = read_bags([renamed])
    assert (other.messages, other.transforms, other.stripped) == (ros1.messages, ros1.transforms,
                                                                  ros1.stripped)
    assert (other.first_ns, other.last_ns) == (ros1.first_ns, ros1.last_ns)


@pytest.fixture(scope='module')
def slam_bags(tmp_path_factory, original):
    """A SLAM's map -> chinook/odom, a fixed offset every second over the sample run, as
    a ROS 1 bag and its MCAP copy: the fiducial alignment takes a fixed offset out, so
    the darpa positions are odometry's."""
    out = tmp_path_factory.mktemp('slam')
    ros1 = str(out / 'slam.bag')
    with rosbag.Bag(BAG) as b:
        start, end = int(b.get_start_time() * 1e9), int(b.get_end_time() * 1e9)
    with rosbag.Bag(ros1, 'w') as bag:
        for stamp in range(start, end + 2 * S, S):
            bag.write('/tf', TFMessage([tf(stamp, 'map', 'chinook/odom', (3.0, -2.0, 0.5), 0.4)]),
                      rospy.Time(stamp // S, stamp % S))
    return ros1, convert(ros1, str(out / 'slam_mcap'), ['--dst-storage', 'mcap'])


def test_slam_bag_of_either_container(copies, slam_bags, original, tmp_path):
    ros1_slam, mcap_slam = slam_bags
    runs = {}
    for name, bag, slam in (('ros1', BAG, ros1_slam), ('mixed', BAG, mcap_slam),
                            ('ros2', copies['sqlite3'], mcap_slam)):
        runs[name] = offline.score(config(tmp_path, name),
                                   TfOptions(bags=[bag], slam_bags=[slam])).results
    assert_same_results(runs['mixed'], runs['ros1'])
    assert_same_results(runs['ros2'], runs['ros1'])
    for a, b in zip(runs['ros2']['reports_detail'], original['reports_detail']):
        assert a['status'] == b['status']
        assert np.linalg.norm(np.subtract(a['position'], b['position'])) < TOL


@pytest.mark.skipif(not os.path.exists(LOOP_BAG), reason='sr_B_loop.bag is built with the tests')
def test_posterior_path_from_an_mcap_copy(tmp_path):
    """--posterior-topic reads the last nav_msgs/msg/Path of a ROS 2 bag (CDR, decoded by
    rosbags) as it reads the ROS 1 one."""
    mcap = convert(LOOP_BAG, str(tmp_path / 'loop_mcap'), ['--dst-storage', 'mcap'])
    artifacts = os.path.join(ARTIFACTS, 'sr_B_loop.bag.artifacts')
    finals = []
    for bag in (LOOP_BAG, mcap):
        cfg = ScoringConfig(ground_truth=GT, fiducials=FIDUCIALS, artifacts=artifacts,
                            results=str(tmp_path / 'loop.json'))
        finals.append(offline.score(cfg, TfOptions(bags=[bag], odom_only=True,
                                                   posterior_topic='/sim_slam/path')).results)
    assert_same_results(finals[1]['final'], finals[0]['final'])
    assert finals[1]['final']['score'] > finals[1]['score']


def cli(*args):
    return progress.run([sys.executable, CLI] + [str(a) for a in args], stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True)


def test_cli_score_and_export_tum_take_rosbag2(copies, original, tmp_path):
    inputs = ['--fiducials', FIDUCIALS, '--artifacts', MAIN]
    p = cli('score', '--bag', copies['mcap_zstd_chunks'], '--odom-only', '--ground-truth', GT,
            *inputs, '--json', tmp_path / 'r.json')
    assert p.returncode == 0 and p.stderr == '', p.stderr
    assert '| sample_sr | 230    | Odometry    | 5/7   |' in p.stdout
    assert json.loads((tmp_path / 'r.json').read_text())['score'] == original['score']
    tums = []
    for bag in (BAG, copies['sqlite3_zstd_message'] + '/'):
        out = tmp_path / ('%d.tum' % len(tums))
        p = cli('export-tum', '--bag', bag, '--odom-only', *inputs, '-o', out)
        assert p.returncode == 0, p.stderr
        tums.append([l.split() for l in out.read_text().splitlines() if not l.startswith('#')])
    assert len(tums[0]) > 1000 and tums[0] == tums[1]


# ------------------------------------------------------------------ damaged copies


def one_line_error(p, *fragments):
    assert p.returncode == 1, (p.stdout, p.stderr)
    assert 'Traceback' not in p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    for f in fragments:
        assert f in lines[0], lines[0]
    return lines[0]


def damaged_copy(copies, name, tmp_path):
    path = str(tmp_path / name)
    shutil.copytree(copies[name], path)
    return path


def edit_metadata(path, old, new):
    meta = os.path.join(path, 'metadata.yaml')
    with open(meta) as f:
        text = f.read()
    assert old in text
    with open(meta, 'w') as f:
        f.write(text.replace(old, new))
    return meta


def test_damaged_copies_are_refused_in_one_line(copies, tmp_path):
    cases = []
    no_meta = damaged_copy(copies, 'mcap', tmp_path / 'a')
    os.unlink(os.path.join(no_meta, 'metadata.yaml'))
    cases.append((no_meta, ['expected a rosbag2 directory', 'no metadata.yaml']))
    missing = damaged_copy(copies, 'sqlite3', tmp_path / 'b')
    os.unlink(only_file(missing, '.db3'))
    cases.append((missing, ['metadata.yaml: expected the files it names', 'sqlite3.db3 is missing']))
    unknown = damaged_copy(copies, 'mcap', tmp_path / 'c')
    edit_metadata(unknown, 'storage_identifier: mcap', 'storage_identifier: hdf5')
    cases.append((unknown, ['expected storage_identifier sqlite3 or mcap', "got 'hdf5'"]))
    garbled = damaged_copy(copies, 'sqlite3', tmp_path / 'd')
    edit_metadata(garbled, 'rosbag2_bagfile_information:', 'rosbag2_bagfile_information: [')
    cases.append((garbled, ['metadata.yaml:', 'expected YAML']))
    wrong = damaged_copy(copies, 'sqlite3', tmp_path / 'e')
    edit_metadata(wrong, 'storage_identifier: sqlite3', 'storage_identifier: mcap')
    cases.append((wrong, ['expected a readable rosbag2 mcap bag, it is damaged']))
    for name, suffix in (('bare_mcap', '.mcap'), ('bare_db3', '.db3')):
        data = open(copies[name], 'rb').read()
        cut = str(tmp_path / ('cut' + suffix))
        with open(cut, 'wb') as f:
            f.write(data[:len(data) // 2])
        cases.append((cut, ['expected a readable', 'it is damaged']))
    for path, fragments in cases:
        with pytest.raises(FormatError) as e:
            read_bags([path])
        assert '\n' not in str(e.value)
        for f in fragments:
            assert f in str(e.value), str(e.value)
    # and through the command line: one line, exit 1
    p = cli('score', '--bag', cases[1][0], '--odom-only', '--ground-truth', GT, '--fiducials',
            FIDUCIALS, '--artifacts', MAIN)
    one_line_error(p, 'subt_score: ', 'sqlite3.db3 is missing')


# Run in a child process, so that a crash fails the test instead of ending pytest.
_DAMAGE_SCRIPT = textwrap.dedent('''
    import os, random, shutil, sys
    from subt_scoring.errors import FormatError, SubtScoringError
    from subt_scoring.offline.tf_source import read_bags
    source, work, seed, count = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    names = sorted(os.listdir(source))
    data = {n: open(os.path.join(source, n), 'rb').read() for n in names}
    rng = random.Random(seed)
    outcomes = {'read': 0, 'refused': 0}
    for i in range(count):
        shutil.rmtree(work, ignore_errors=True)
        os.mkdir(work)
        files = dict(data)
        kind = i % 5
        # the storage file most of the time, metadata.yaml too
        name = 'metadata.yaml' if kind == 4 or rng.random() < 0.15 else \\
            [n for n in names if n != 'metadata.yaml'][0]
        b = bytearray(files[name])
        if kind in (0, 4) and rng.random() < 0.5:
            b = b[:rng.randrange(len(b))]
        elif kind in (1, 4):
            for _ in range(rng.choice([1, 4, 32])):
                b[rng.randrange(len(b))] = rng.randrange(256)
        elif kind == 2:
            p = rng.randrange(max(1, len(b) - 8))
            b[p:p + 8] = bytes(rng.randrange(256) for _ in range(8))
        elif kind == 3:
            files.pop(rng.choice(names))
        files[name] = bytes(b) if name in files else None
        for n, content in files.items():
            if content is not None:
                with open(os.path.join(work, n), 'wb') as f:
                    f.write(content)
        target = work if rng.random() < 0.8 else \\
            os.path.join(work, [n for n in names if n != 'metadata.yaml'][0])
        try:
            read_bags([target])
            outcomes['read'] += 1
        except FormatError as e:
            assert str(e).startswith(target), str(e)
            assert '\\n' not in str(e), str(e)
            outcomes['refused'] += 1
        except SubtScoringError as e:  # a bare file of the bag removed
            assert 'no such file' in str(e) and target in str(e), str(e)
            outcomes['refused'] += 1
    print(outcomes['read'], outcomes['refused'])
''')


@pytest.fixture(scope='module')
def small_copies(tmp_path_factory):
    """A 2 s run (27 TF messages) as sqlite3 and MCAP copies: the fuzz reads it thousands
    of times."""
    out = tmp_path_factory.mktemp('small')
    ros1 = str(out / 'run.bag')
    with rosbag.Bag(ros1, 'w') as bag:
        bag.write('/tf_static', TFMessage([tf(100 * S, 'chinook/base', 'cam', (0.5, 0, 0), 0)]),
                  rospy.Time(100))
        for k in range(21):
            stamp = 100 * S + k * S // 10
            bag.write('/tf', TFMessage([tf(stamp, 'chinook/odom', 'chinook/base', (k / 10, 0, 0),
                                           0.01 * k),
                                        tf(stamp, 'map', 'chinook/odom', (1, 0, 0), 0)]),
                      rospy.Time(stamp // S, stamp % S))
    return {'sqlite3': convert(ros1, str(out / 'db3'), ['--dst-storage', 'sqlite3']),
            'mcap': convert(ros1, str(out / 'mcap'), ['--dst-storage', 'mcap', '--compress', 'zstd',
                                                       '--compress-mode', 'storage'])}


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_damaged_rosbag2_copies_are_refused_not_crashed_on(small_copies, storage, tmp_path):
    """Truncated storage files and metadata, bytes overwritten anywhere, a file of the
    bag missing: each copy is read or refused with a one-line FormatError, in a child
    process that must not crash (SUBT_FUZZ_EXAMPLES copies, 300 in make test)."""
    assert read_bags([small_copies[storage]]).messages == 22
    run_damage_script(_DAMAGE_SCRIPT, small_copies[storage], str(tmp_path / 'damaged'), 11)


def test_tf_of_another_type_is_refused(tmp_path):
    from std_msgs.msg import String
    ros1 = str(tmp_path / 'wrong.bag')
    with rosbag.Bag(ros1, 'w') as bag:
        bag.write('/tf', String('not tf'), rospy.Time(100))
    mcap = convert(ros1, str(tmp_path / 'wrong'), ['--dst-storage', 'mcap'])
    with pytest.raises(FormatError, match='expected tf2_msgs/msg/TFMessage messages on /tf, got '
                                          'std_msgs/msg/String'):
        read_bags([mcap])
    with pytest.raises(SubtScoringError, match='no such file'):
        read_bags([str(tmp_path / 'nothing.mcap')])


def test_a_sweep_plays_ros1_bags_only(copies, tmp_path):
    """subt_score sweep plays each run with rosbag play: a ROS 2 bag is refused there,
    in one line, before any cell runs."""
    from subt_scoring.offline.sweep_manifest import read_manifest
    bag = str(tmp_path / 'run.mcap')
    shutil.copy(copies['bare_mcap'], bag)
    shutil.copy(MAIN, bag + '.artifacts')
    path = tmp_path / 'm.yaml'
    path.write_text('runs:\n  - bag: %s\nsystems:\n  - {name: O, system: odom_only}\n' % bag)
    with pytest.raises(FormatError, match='run.mcap: expected a ROS 1 bag \\(each cell plays it '
                                          'with rosbag play\\), its container is MCAP'):
        read_manifest(str(path))
