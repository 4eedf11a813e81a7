"""subt_score map (and score --ground-truth-cloud), run as a user runs it, on the sample
run's map bag (test/make_map_bag.py) and on LiDAR scans cast at the run's true poses.

Every expected number is computed here from the generator's truth (the true
T_darpa_map, the true poses) by test/reference.py's own voxel filter and another k-d
tree; none of the package's map code computes an expectation.
"""

import progress  # (test/progress.py: no deadline, a stall)
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from reference import map_expectations

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(REPO, 'scripts', 'subt_score')
ART = os.path.join(REPO, 'artifacts')
MAP_BAG = os.path.join(ART, 'sample_sr_map.bag')
MAP_TRUTH = os.path.join(ART, 'sample_sr_map.truth.json')
GT_CLOUD = os.path.join(ART, 'sr_course_cloud.pcd')
CODED = os.path.join(ART, 'sample_sr.bag.artifacts')
GT = os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt')
FIDUCIALS = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')
ODOM_ONLY = ['--bag', MAP_BAG, '--odom-only', '--fiducials', FIDUCIALS, '--artifacts', CODED]

pytestmark = pytest.mark.skipif(not (os.path.exists(MAP_BAG) and os.path.exists(GT_CLOUD)),
                                reason='the map bag and the course cloud are made by make bags')


def cli(*args, cwd=None):
    return progress.run([sys.executable, SCRIPT] + [str(a) for a in args], cwd=cwd,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def one_line_error(p, *fragments):
    assert p.returncode == 1, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('subt_score: '), p.stderr
    for f in fragments:
        assert f in lines[0], lines[0]


def map_json(p, path):
    assert p.returncode == 0, p.stderr
    with open(path) as f:
        return json.load(f)['map']


@pytest.fixture(scope='module')
def truth():
    with open(MAP_TRUTH) as f:
        return json.load(f)


def read_gt():
    """The surveyed cloud read by open3d (another tool) where it is there, else by the
    package's reader (whose own tests check it against open3d and PCL)."""
    try:
        import open3d as o3d
        return np.asarray(o3d.io.read_point_cloud(GT_CLOUD).points, dtype=float)
    except ImportError:
        from subt_scoring.maps.cloud_io import read_point_cloud
        return read_point_cloud(GT_CLOUD).points


def bag_clouds(path, topic, last=False):
    """The topic's points as written, read with rosbag and decoded by hand."""
    import rosbag
    chunks = []
    with rosbag.Bag(path) as bag:
        for _, msg, _ in bag.read_messages(topics=[topic]):
            a = np.frombuffer(msg.data, dtype='<f4').reshape(-1, msg.point_step // 4)[:, :3]
            chunks = [a] if last else chunks + [a]
    return np.vstack(chunks).astype(float)


@pytest.fixture(scope='module')
def expected(truth):
    """Coverage, deviation, map points, ground-truth points of the true placement."""
    T = np.array(truth['T_darpa_map'])
    m = bag_clouds(MAP_BAG, truth['topic'])
    return map_expectations(m @ T[:3, :3].T + T[:3, 3], read_gt())


@pytest.fixture(scope='module')
def accumulated(tmp_path_factory):
    out = tmp_path_factory.mktemp('map') / 'map.json'
    p = cli('map', '--cloud-bag', MAP_BAG, '--cloud-topic', '/slam/map', *ODOM_ONLY,
            '--ground-truth-cloud', GT_CLOUD, '--json', out)
    return p, map_json(p, out)


def test_partial_maps_accumulated_as_the_reference(accumulated, expected, truth):
    p, block = accumulated
    coverage, deviation, points, gt_points = expected
    # the fiducial alignment differs from the true one by its residual (cm): a few points
    # at the edge of the mapped region change sides
    assert block['coverage'] == pytest.approx(coverage, abs=0.3)
    assert block['deviation'] == pytest.approx(deviation, abs=0.05)
    assert abs(block['points'] - points) <= 0.005 * points
    assert block['ground_truth_points'] == gt_points
    assert block['messages'] == block['messages_used'] == truth['messages']
    assert block['messages_skipped'] == []
    # the ghosts 7 m above the path are the deviation at every tolerance up to 2 m
    ghosts = truth['ghosts_per_message'] * truth['messages']
    for c in block['curve']:
        if c['tolerance_m'] >= 0.5:
            assert c['deviation'] == pytest.approx(100.0 * ghosts / block['points'], abs=0.02)
    assert [c['tolerance_m'] for c in block['curve']] == [0.1, 0.25, 0.5, 1.0, 2.0]
    assert block['voxel_m'] == 0.05 and block['tolerance_m'] == 1.0
    assert sorted(block['aligned_on']) == ['fiducial_4', 'fiducial_5', 'fiducial_6', 'fiducial_7']
    assert block['alignment_given'] is False          # fitted on the fiducials
    # the terminal gets the numbers in two lines
    assert 'coverage %.1f %%' % block['coverage'] in p.stdout
    assert p.stdout.splitlines()[1].startswith('curve: 0.1 m ')


def test_the_last_whole_map_is_the_accumulated_one(accumulated, tmp_path):
    out = tmp_path / 'last.json'
    last = map_json(cli('map', '--cloud-bag', MAP_BAG, '--cloud-topic', '/slam/map_whole',
                        '--last', *ODOM_ONLY, '--ground-truth-cloud', GT_CLOUD, '--json', out),
                    out)
    block = accumulated[1]
    assert last['points'] == block['points']
    assert last['coverage'] == pytest.approx(block['coverage'], abs=1e-4)
    assert last['deviation'] == pytest.approx(block['deviation'], abs=1e-4)
    assert last['messages_used'] == 1 and last['messages'] > 1
    assert 'last message' in last['source']


def test_a_ros2_copy_gives_the_same_numbers(accumulated, tmp_path):
    convert = os.path.join(os.path.dirname(sys.executable), 'rosbags-convert')
    if not os.path.exists(convert):
        pytest.skip('rosbags-convert is not installed (pip install rosbags, requirements.txt)')
    ros2 = tmp_path / 'sample_sr_map'
    subprocess.run([convert, '--src', MAP_BAG, '--dst', ros2], check=True, capture_output=True)
    out = tmp_path / 'ros2.json'
    block = map_json(cli('map', '--cloud-bag', ros2, '--cloud-topic', '/slam/map', '--bag', ros2,
                         '--odom-only', '--fiducials', FIDUCIALS, '--artifacts', CODED,
                         '--ground-truth-cloud', GT_CLOUD, '--json', out), out)
    ros1 = accumulated[1]
    for key in ('coverage', 'deviation', 'points', 'ground_truth_points', 'curve', 'mean_m',
                'median_m', 'p95_m'):
        assert block[key] == ros1[key], key


def test_a_darpa_cloud_file_needs_no_tf_and_is_exact(truth, expected, tmp_path):
    """A cloud already in darpa, written by open3d: no alignment, so the numbers are the
    reference's to the last digit kept."""
    o3d = pytest.importorskip('open3d', reason='Debian python3-open3d (make setup installs it)')
    T = np.array(truth['T_darpa_map'])
    m = bag_clouds(MAP_BAG, truth['topic']) @ T[:3, :3].T + T[:3, 3]
    pc = o3d.geometry.PointCloud()
    pc.points = o3d.utility.Vector3dVector(m)
    path = str(tmp_path / 'map_darpa.ply')
    assert o3d.io.write_point_cloud(path, pc, write_ascii=False)
    stored = np.asarray(o3d.io.read_point_cloud(path).points)
    # the PLY keeps the doubles, so the reference is `expected`'s (the same points):
    # computed once for the module, not again here
    if np.array_equal(stored, m):
        coverage, deviation, points, gt_points = expected
    else:
        coverage, deviation, points, gt_points = map_expectations(stored, read_gt())
    out = tmp_path / 'file.json'
    block = map_json(cli('map', '--cloud-file', path, '--cloud-frame', 'darpa',
                         '--ground-truth-cloud', GT_CLOUD, '--json', out), out)
    assert block['points'] == points and block['ground_truth_points'] == gt_points
    assert block['coverage'] == pytest.approx(coverage, abs=1e-6)
    assert block['deviation'] == pytest.approx(deviation, abs=1e-6)


def test_a_map_frame_file_is_aligned_as_the_topic(accumulated, truth, tmp_path):
    from subt_scoring.core.cloud import Cloud
    from subt_scoring.maps.cloud_io import write_point_cloud
    path = str(tmp_path / 'map.pcd')
    write_point_cloud(path, Cloud(bag_clouds(MAP_BAG, truth['topic']), 'map'))
    out = tmp_path / 'file.json'
    block = map_json(cli('map', '--cloud-file', path, *ODOM_ONLY,
                         '--ground-truth-cloud', GT_CLOUD, '--json', out), out)
    assert block['points'] == accumulated[1]['points']
    assert block['coverage'] == pytest.approx(accumulated[1]['coverage'], abs=1e-4)
    # without the run's TF and fiducials it cannot be placed, and says so
    one_line_error(cli('map', '--cloud-file', path, '--ground-truth-cloud', GT_CLOUD),
                   'needs the run\'s TF', '--cloud-frame darpa')


def test_a_topic_said_to_be_in_darpa_needs_no_tf(truth, tmp_path):
    """--cloud-frame darpa takes a topic's clouds as they are, whatever their headers say
    (here `map`): the reference's numbers on the raw points, nothing fitted; without it
    and without the run's inputs, the error names the frame found."""
    raw = bag_clouds(MAP_BAG, truth['topic'])
    coverage, deviation, points, gt_points = map_expectations(raw, read_gt())
    out = tmp_path / 'darpa.json'
    block = map_json(cli('map', '--cloud-bag', MAP_BAG, '--cloud-topic', truth['topic'],
                         '--cloud-frame', 'darpa', '--ground-truth-cloud', GT_CLOUD,
                         '--json', out), out)
    assert (block['points'], block['ground_truth_points']) == (points, gt_points)
    assert block['coverage'] == pytest.approx(coverage, abs=1e-6)
    assert block['deviation'] == pytest.approx(deviation, abs=1e-6)
    assert block['alignment_given'] is True
    one_line_error(cli('map', '--cloud-bag', MAP_BAG, '--cloud-topic', truth['topic'],
                       '--ground-truth-cloud', GT_CLOUD),
                   'needs the run\'s TF', '--cloud-frame darpa',
                   'sample_sr_map.bag:%s at t=' % truth['topic'], 'is in map, not in darpa')
    one_line_error(cli('map', '--scans-bag', MAP_BAG, '--scan-topic', truth['topic'],
                       '--cloud-frame', 'darpa', '--ground-truth-cloud', GT_CLOUD),
                   '--cloud-frame is the frame of a --cloud-file or of a --cloud-topic')


def test_score_with_a_map_adds_the_block_and_the_columns(tmp_path):
    out = tmp_path / 'run.json'
    p = cli('score', *ODOM_ONLY, '--ground-truth', GT, '--json', out,
            '--ground-truth-cloud', GT_CLOUD, '--cloud-bag', MAP_BAG, '--cloud-topic', '/slam/map')
    assert p.returncode == 0, p.stderr
    res = json.loads(out.read_text())
    assert res['score'] == 5 and res['reports'] == 7          # the artifacts as without a map
    assert res['map']['coverage'] > 0
    header = [c.strip() for c in p.stdout.splitlines()[1].strip('|').split('|')]
    assert header[-2:] == ['Coverage', 'Deviation']
    row = [c.strip() for c in p.stdout.splitlines()[3].strip('|').split('|')]
    assert row[-2] == '%.1f%%' % res['map']['coverage']
    t = cli('table', '%s=Odometry' % out, '--format', 'csv')
    assert t.returncode == 0, t.stderr
    lines = t.stdout.splitlines()
    assert lines[0].endswith('Coverage,Deviation')
    assert lines[2].endswith(',-,-')                            # the .2D row


def test_plot_and_export(accumulated, tmp_path):
    png, ply = tmp_path / 'fig6.png', tmp_path / 'map.ply'
    p = cli('map', '--cloud-bag', MAP_BAG, '--cloud-topic', '/slam/map', *ODOM_ONLY,
            '--ground-truth-cloud', GT_CLOUD, '--ground-truth', GT, '--plot', png, '--export', ply)
    assert p.returncode == 0, p.stderr
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and png.stat().st_size > 20000
    o3d = pytest.importorskip('open3d', reason='Debian python3-open3d (make setup installs it)')
    exported = np.asarray(o3d.io.read_point_cloud(str(ply)).points)
    # the map in darpa before the comparison's filter: within the voxel of the compared one
    assert abs(len(exported) - accumulated[1]['points']) <= 0.01 * len(exported)


@pytest.mark.parametrize('args,fragments', [
    (['--cloud-bag', MAP_BAG, '--cloud-topic', '/no/such/topic'], ['no topic /no/such/topic']),
    (['--cloud-bag', MAP_BAG, '--cloud-topic', '/tf'], ['sensor_msgs/PointCloud2 on /tf']),
    (['--cloud-file', 'x.pcd', '--cloud-bag', MAP_BAG, '--cloud-topic', '/slam/map'],
     ['one map at a time']),
    (['--cloud-bag', MAP_BAG], ['--cloud-bag and --cloud-topic go together']),
    (['--cloud-bag', MAP_BAG, '--cloud-topic', '/slam/map', '--crop', '1', '0', '0', '0', '1', '1'],
     ['--crop: each min at most its max']),
    (['--cloud-bag', MAP_BAG, '--cloud-topic', '/slam/map', '--tolerance', '0'], ['--tolerance']),
    ([], ['no map: give']),
])
def test_bad_map_options_are_one_line(args, fragments):
    one_line_error(cli('map', *args, *ODOM_ONLY, '--ground-truth-cloud', GT_CLOUD), *fragments)


def test_score_plot_without_a_map_is_refused(tmp_path):
    one_line_error(cli('score', *ODOM_ONLY, '--ground-truth', GT, '--json', tmp_path / 'r.json',
                       '--plot', tmp_path / 'x.png'), '--plot and --export are the map')


def test_a_missing_ground_truth_cloud(tmp_path):
    one_line_error(cli('map', '--cloud-bag', MAP_BAG, '--cloud-topic', '/slam/map', *ODOM_ONLY,
                       '--ground-truth-cloud', tmp_path / 'none.pcd'), 'no such file')


# ------------------------------------------------------------------ scans placed by TF

SCAN_TOPIC = '/chinook/ouster/points'
SCAN_EVERY = 50           # 50 Hz samples between scans: one a second
LIDAR_CODED = os.path.join(ART, 'sr_lidar.bag.artifacts')


@pytest.fixture(scope='module')
def scan_run(tmp_path_factory):
    """The LiDAR run's true poses as map -> chinook/base (map = darpa moved by a known
    rigid motion) and the simulated Ouster's scans cast from them, once a second; its
    coded fiducial sightings align it. Returns (bag, scans, the scans in darpa by the true
    poses)."""
    from subt_scoring.ros.ros_conversions import cloud_message
    from subt_scoring.sim import bagwriting, lidar, lidar_run, run
    r = lidar_run.LidarRun()
    T_base_sensor = lidar.mount_transform()
    T_map_darpa = run.make_transform(run.rot_z(np.radians(40.0)), (5.0, -3.0, 1.0))
    path = str(tmp_path_factory.mktemp('scans') / 'scans.bag')
    truth = []
    with bagwriting.writing_bag(path) as bag:
        bagwriting.write_tf_static(bag, r.first_ns, [
            (run.BASE_FRAME, lidar.FRAME, run.tq_from_matrix(T_base_sensor))])
        for k in range(r.n):
            stamp = r._stamp(k)
            bag.write('/tf', bagwriting.tf_message(stamp, 'map', run.BASE_FRAME,
                                                   run.tq_from_matrix(T_map_darpa @ r.poses[k])),
                      stamp)
            if k % SCAN_EVERY == 0:
                T_darpa_sensor = r.sensor_pose(k)
                pts, _, _ = r.lidar.scan(T_darpa_sensor, k)
                bag.write(SCAN_TOPIC, cloud_message(pts, lidar.FRAME, stamp), stamp)
                p = pts.astype(float)
                truth.append(p @ T_darpa_sensor[:3, :3].T + T_darpa_sensor[:3, 3])
    return path, len(truth), np.vstack(truth)


def test_scans_placed_by_tf_are_the_map_of_the_true_poses(scan_run, tmp_path):
    bag, scans, truth_points = scan_run
    coverage, deviation, points, _ = map_expectations(truth_points, read_gt())
    out = tmp_path / 'scans.json'
    block = map_json(cli('map', '--scans-bag', bag, '--scan-topic', SCAN_TOPIC, '--slam-bag', bag,
                         '--fiducials', FIDUCIALS, '--artifacts', LIDAR_CODED,
                         '--ground-truth-cloud', GT_CLOUD, '--json', out), out)
    assert block['messages_used'] == block['messages'] == scans
    assert block['coverage'] == pytest.approx(coverage, abs=0.3)
    assert block['deviation'] == pytest.approx(deviation, abs=0.3)
    assert abs(block['points'] - points) <= 0.01 * points
    # the simulated LiDAR sees the surfaces the survey stand-in sampled
    assert deviation < 1.0 and block['deviation'] < 1.0
    assert 'scans placed by TF' in block['source']
