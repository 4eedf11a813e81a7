"""map_scoring's run (maps.live_run.MapRun) driven without a roscore: map messages as plain
data, TF as a lookup over known poses, a fake clock.

The cases of map_scoring.test (the sample run's map bag, partial maps accumulated) and
sample_run_kiss_icp.test's map (scans in a sensor frame placed by TF at their stamps),
with every expected number computed by test/reference.py from the generator's truth
(the true T_darpa_map, the true poses); and the TF wait: a chain that stops advancing
is given up on after core.patience's rule, one that advances slowly is waited for.
"""

import json
import os

import numpy as np
import pytest

from reference import map_expectations, nearest_distances, voxel_centroids
from subt_scoring.errors import SubtScoringError
from subt_scoring.maps.live_run import Log, MapMessage, MapRun, Publish, map_params

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ART = os.path.join(REPO, 'artifacts')
MAP_BAG = os.path.join(ART, 'sample_sr_map.bag')
MAP_TRUTH = os.path.join(ART, 'sample_sr_map.truth.json')
GT_CLOUD = os.path.join(ART, 'sr_course_cloud.pcd')
S = 1000000000


class Clock:
    """ROS time (ns) and wall time (s), moved by the test only."""

    def __init__(self):
        self.ros_ns, self.wall_s = 0, 1000.0

    def ros(self):
        return self.ros_ns

    def wall(self):
        return self.wall_s


class Tf:
    """TF into the map frame from known poses: a frame's pose at a stamp once a sample at
    or after it has come (no interpolation is needed: the tests ask at sample stamps)."""

    def __init__(self, map_frame='map'):
        self.map_frame = map_frame
        self.samples = {}    # frame -> {stamp_ns: 4x4}

    def add(self, frame, stamp_ns, T):
        self.samples.setdefault(frame, {})[stamp_ns] = np.asarray(T, dtype=float)

    def __call__(self, frame, stamp_ns):
        if frame == self.map_frame:
            return np.eye(4), ''
        have = self.samples.get(frame, {})
        if stamp_ns in have:
            return have[stamp_ns], ''
        return None, 'no TF %s <- %s at %d' % (self.map_frame, frame, stamp_ns)

    def latest(self, frame):
        have = self.samples.get(frame)
        return max(have) if have else None


def params(**over):
    given = dict(ground_truth_cloud=GT_CLOUD, map_topic='/slam/map', **over)
    return map_params(lambda name, default: given.get(name, default))


def published(actions, topic):
    return [a.data for a in actions if isinstance(a, Publish) and a.topic == topic]


def decoded(data, point_step):
    """A float32 x y z cloud's points, decoded by hand (not the package's decoder)."""
    a = np.frombuffer(data, dtype='<f4').reshape(-1, point_step // 4)
    return lambda: a[:, :3].astype(float)


def bag_messages(topic):
    import rosbag
    with rosbag.Bag(MAP_BAG) as bag:
        return [MapMessage(m.header.frame_id, m.header.stamp.to_nsec(),
                           decoded(m.data, m.point_step))
                for _, m, _ in bag.read_messages(topics=[topic])]


def read_gt():
    try:
        import open3d as o3d
        return np.asarray(o3d.io.read_point_cloud(GT_CLOUD).points, dtype=float)
    except ImportError:
        from subt_scoring.maps.cloud_io import read_point_cloud
        return read_point_cloud(GT_CLOUD).points


needs_bags = pytest.mark.skipif(not (os.path.exists(MAP_BAG) and os.path.exists(GT_CLOUD)),
                                reason='the map bag and the course cloud are made by make bags')


def run_all(run, messages, clock, alignment=None, final=True, step_s=0.1):
    """Every message received and placed, the alignment given; the actions."""
    out = run.start()
    if alignment is not None:
        run.alignment(alignment, final=final)
    for m in messages:
        clock.ros_ns = max(clock.ros_ns, m.stamp_ns)
        run.received(m)
        state = 'placed'
        while state == 'placed':
            state, actions = run.place_next()
            out += actions
        clock.wall_s += step_s
    out += run.compare()
    result, actions = run.finish()
    return result, out + actions


@needs_bags
@pytest.mark.parametrize('last', [False, True])
def test_the_sample_runs_map_scores_as_the_truth_says(last):
    """map_scoring.test's numbers: the map bag's messages, moved into darpa by the TRUE
    T_darpa_map, against the reference's own voxel filter and k-d tree."""
    with open(MAP_TRUTH) as f:
        truth = json.load(f)
    T = np.array(truth['T_darpa_map'])
    topic = truth['whole_topic'] if last else truth['topic']
    messages = bag_messages(topic)
    clock = Clock()
    run = MapRun(params(last=last), Tf(), clock.ros, clock.wall)
    result, actions = run_all(run, messages, clock, alignment=T)
    assert result.ok, result.message
    block = json.loads(result.results_json)
    chunks = [m.decode() for m in messages]
    points_map = chunks[-1] if last else np.vstack(chunks)
    gt = read_gt()
    coverage, deviation, points, gt_points = map_expectations(
        points_map @ T[:3, :3].T + T[:3, 3], gt, 1.0, 0.05)
    assert block['coverage'] == pytest.approx(coverage, abs=1e-6)
    assert block['deviation'] == pytest.approx(deviation, abs=1e-6)
    assert block['points'] == points and block['ground_truth_points'] == gt_points
    assert (block['tolerance_m'], block['voxel_m']) == (1.0, 0.05)
    assert block['messages_skipped'] == [] and block['messages'] == len(messages)
    if not last:   # the ghosts are the deviation: every one of them, and nothing else
        ghosts = truth['ghosts_per_message'] * truth['messages']
        assert block['deviation'] == pytest.approx(100.0 * ghosts / points, abs=0.05)
    assert published(actions, 'placed') == list(range(1, len(messages) + 1))
    # ~metrics: the final numbers, the curve growing with the tolerance
    final = published(actions, 'metrics')[-1]
    assert final['frame_id'] == 'darpa' and final['updates'] == len(messages)
    assert final['metrics'].coverage == pytest.approx(block['coverage'], abs=1e-6)
    curve = final['metrics'].curve
    assert [c['tolerance_m'] for c in curve] == [0.1, 0.25, 0.5, 1.0, 2.0]
    assert [c['coverage'] for c in curve] == sorted(c['coverage'] for c in curve)
    assert result.metrics['metrics'].deviation == pytest.approx(block['deviation'], abs=1e-6)
    # the clouds for rviz, in darpa: the survey thinned; outliers the ghosts, 7 m up
    shown = published(actions, 'ground_truth')[0]
    assert shown['frame_id'] == 'darpa' and len(shown['points']) > 1000
    g = voxel_centroids(gt, 0.05)
    assert float(np.max(nearest_distances(shown['points'], g))) < 0.2 * 3 ** 0.5
    inliers = published(actions, 'inliers')[-1]['points']
    outliers = published(actions, 'outliers')[-1]['points']
    assert len(inliers) > len(outliers) > 0
    assert float(np.min(nearest_distances(outliers, g))) > 1.0 - 0.2 * 3 ** 0.5
    assert float(np.max(nearest_distances(inliers, g))) < 1.0 + 0.2 * 3 ** 0.5


CHALLENGE_BAG = os.path.join(ART, 'subt_challenge.bag')
CHALLENGE_TRUTH = os.path.join(ART, 'subt_challenge.truth.json')
CHALLENGE_CLOUD = os.path.join(ART, 'subt_challenge_survey.pcd')


@pytest.mark.skipif(not os.path.exists(CHALLENGE_BAG), reason='made by make bags')
def test_subt_challenge_clouds_in_darpa_need_no_aligner():
    """subt_challenge.test's map: ~alignment_topic '' (no aligner), the bag's /cloud
    messages in darpa taken as they are; one in another frame is left out, said why."""
    import rosbag
    with open(CHALLENGE_TRUTH) as f:
        truth = json.load(f)
    with rosbag.Bag(CHALLENGE_BAG) as bag:
        messages = [MapMessage(m.header.frame_id, m.header.stamp.to_nsec(),
                               decoded(m.data, m.point_step))
                    for _, m, _ in bag.read_messages(topics=['/cloud'])]
    assert {m.frame for m in messages} == {'darpa'}
    stray = MapMessage('map', messages[-1].stamp_ns, messages[0].decode)
    given = dict(ground_truth_cloud=CHALLENGE_CLOUD, map_topic='/cloud', alignment_topic='')
    clock = Clock()
    run = MapRun(map_params(lambda n, d: given.get(n, d)), Tf(), clock.ros, clock.wall)
    result, actions = run_all(run, messages + [stray], clock)
    assert result.ok, result.message
    block = json.loads(result.results_json)
    try:
        import open3d as o3d
        gt = np.asarray(o3d.io.read_point_cloud(CHALLENGE_CLOUD).points, dtype=float)
    except ImportError:
        from subt_scoring.maps.cloud_io import read_point_cloud
        gt = read_point_cloud(CHALLENGE_CLOUD).points
    coverage, deviation, points, gt_points = map_expectations(
        np.vstack([m.decode() for m in messages]), gt)
    assert block['alignment_given'] and block['messages_used'] == truth['map']['messages']
    assert block['points'] == points and block['ground_truth_points'] == gt_points
    assert block['coverage'] == pytest.approx(coverage, abs=1e-6)
    assert block['deviation'] == pytest.approx(deviation, abs=1e-6)
    (skipped,) = block['messages_skipped']
    assert skipped.startswith('1 clouds left out: it is in map, not in darpa, and there is '
                              'no aligner'), skipped


def survey_patch(n=400, seed=3):
    rng = np.random.RandomState(seed)
    return np.column_stack([rng.uniform(0, 20, n), rng.uniform(0, 5, n), rng.uniform(0, 2, n)])


def pose(x, yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = (x, 0.5 * x, 0.2)
    return T


def scans(points_map, poses):
    """Each pose's share of the map, expressed in the sensor frame (as a scan is)."""
    out = []
    for k, (stamp, T) in enumerate(poses):
        share = points_map[k::len(poses)]
        Ti = np.linalg.inv(T)
        local = share @ Ti[:3, :3].T + Ti[:3, 3]
        out.append(MapMessage('/os_sensor', stamp, lambda a=local: a))
    return out


def write_pcd(path, points):
    with open(path, 'w') as f:
        f.write('VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n'
                'WIDTH %d\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS %d\nDATA ascii\n'
                % (len(points), len(points)))
        for p in points:
            f.write('%.6f %.6f %.6f\n' % tuple(p))


def scan_case(tmp_path, n_scans=8):
    survey = survey_patch()
    gt_path = str(tmp_path / 'survey.pcd')
    write_pcd(gt_path, survey)
    T_darpa_map = pose(3.0, 0.3)
    Ti = np.linalg.inv(T_darpa_map)
    in_map = survey[:300] @ Ti[:3, :3].T + Ti[:3, 3]   # the first 300 surveyed points mapped
    poses = [((k + 1) * S, pose(2.0 * k, 0.1 * k)) for k in range(n_scans)]
    return gt_path, survey, T_darpa_map, in_map, poses


def test_scans_in_a_sensor_frame_are_placed_by_tf_at_their_stamps(tmp_path):
    """sample_run_kiss_icp.test's map: the scans, placed by TF at their stamps, rebuild the
    map: the numbers are the reference's on the points the generator put there."""
    gt_path, survey, T_darpa_map, in_map, poses = scan_case(tmp_path)
    tf, clock = Tf(), Clock()
    for stamp, T in poses:
        tf.add('os_sensor', stamp, T)
    given = dict(ground_truth_cloud=gt_path, map_topic='/points')
    run = MapRun(map_params(lambda n, d: given.get(n, d)), tf, clock.ros, clock.wall)
    result, actions = run_all(run, scans(in_map, poses), clock, alignment=T_darpa_map)
    assert result.ok, result.message
    block = json.loads(result.results_json)
    expected = map_expectations(survey[:300], survey, 1.0, 0.05)
    assert block['coverage'] == pytest.approx(expected[0], abs=1e-6)
    assert block['deviation'] == pytest.approx(expected[1], abs=1e-6)
    assert block['points'] == expected[2] and block['messages_skipped'] == []


def test_a_chain_that_stops_is_given_up_on_after_patience_and_a_slow_one_is_waited_for(tmp_path):
    """The scan at 3 s waits for its TF. Its chain advances every 4 s of wall time (a
    SLAM lagging the bag) for 60 s: waited for, although ROS time is far past
    ~tf_timeout. Then it stops: given up on 5 x 4 s = 20 s after its last advance (the
    longest quiet gap seen, past the 5 s floor), not before; the rest is placed."""
    gt_path, survey, T_darpa_map, in_map, poses = scan_case(tmp_path)
    tf, clock = Tf(), Clock()
    given = dict(ground_truth_cloud=gt_path, map_topic='/points')
    run = MapRun(map_params(lambda n, d: given.get(n, d)), tf, clock.ros, clock.wall)
    actions = run.start()
    run.alignment(T_darpa_map, final=True)
    messages = scans(in_map, poses)
    tf.add('os_sensor', poses[0][0], poses[0][1])
    tf.add('os_sensor', poses[1][0], poses[1][1])
    for m in messages:
        run.received(m)
    clock.ros_ns = 100 * S                               # far past every stamp + tf_timeout
    assert run.place_next()[0] == 'placed' and run.place_next()[0] == 'placed'
    # (the scan at 3 s has no TF: its chain's newer samples are at other stamps)
    lag = 50 * S
    for k in range(15):                                  # 60 s of a slow chain
        tf.add('os_sensor', lag + k * S, np.eye(4))
        for _ in range(40):                              # polled every 0.1 s
            state, more = run.place_next()
            assert state == 'waiting', (k, more)
            clock.wall_s += 0.1
    stopped_at = clock.wall_s - 0.1 * 40 + 0.0           # the last advance was seen here
    while True:
        state, more = run.place_next()
        actions += more
        if state != 'waiting':
            break
        clock.wall_s += 0.1
        assert clock.wall_s - stopped_at < 20.0 + 0.15, 'not given up on after 20 s'
    assert clock.wall_s - stopped_at >= 20.0 - 1e-9
    warn = [a.text for a in more if isinstance(a, Log) and a.level == 'warn']
    assert len(warn) == 1 and 'its TF stopped coming' in warn[0], more
    for stamp, T in poses[3:]:
        tf.add('os_sensor', stamp, T)
    while run.place_next()[0] == 'placed':
        pass
    result, _ = run.finish()
    block = json.loads(result.results_json)
    assert block['messages'] == len(poses) and block['messages_used'] == len(poses) - 1
    assert len(block['messages_skipped']) == 1 and 'stopped coming' in block['messages_skipped'][0]


def test_a_chain_that_never_advances_is_given_up_on_after_the_floor(tmp_path):
    gt_path, survey, T_darpa_map, in_map, poses = scan_case(tmp_path)
    tf, clock = Tf(), Clock()
    given = dict(ground_truth_cloud=gt_path, map_topic='/points', tf_wall_timeout=5.0)
    run = MapRun(map_params(lambda n, d: given.get(n, d)), tf, clock.ros, clock.wall)
    run.start()
    run.alignment(T_darpa_map, final=True)
    run.received(scans(in_map, poses)[0])
    clock.ros_ns = poses[0][0] + 5 * S                   # at ~tf_timeout: waited for
    for _ in range(100):
        assert run.place_next()[0] == 'waiting'
        clock.wall_s += 1.0
    clock.ros_ns += 1                                    # past it: 5 s of wall time more
    start = clock.wall_s
    while run.place_next()[0] == 'waiting':
        clock.wall_s += 0.5
    assert clock.wall_s - start == pytest.approx(5.0)


def test_at_the_end_what_has_no_tf_is_left_out_and_without_alignment_nothing_is_scored(tmp_path):
    gt_path, survey, T_darpa_map, in_map, poses = scan_case(tmp_path)
    tf, clock = Tf(), Clock()
    given = dict(ground_truth_cloud=gt_path, map_topic='/points')
    run = MapRun(map_params(lambda n, d: given.get(n, d)), tf, clock.ros, clock.wall)
    run.start()
    for m in scans(in_map, poses):
        run.received(m)
    result, actions = run.finish()
    assert not result.ok and 'no alignment to darpa from frame_aligner' in result.message
    assert any(isinstance(a, Log) and a.level == 'err' for a in actions)


def test_an_unreadable_cloud_and_a_frameless_one_are_counted_per_cause(tmp_path):
    gt_path, survey, T_darpa_map, in_map, poses = scan_case(tmp_path)
    clock = Clock()
    given = dict(ground_truth_cloud=gt_path, map_topic='/points')
    run = MapRun(map_params(lambda n, d: given.get(n, d)), Tf(), clock.ros, clock.wall)
    run.start()
    run.alignment(T_darpa_map, final=True)

    def bad():
        raise SubtScoringError('/points at t=1.000000: a PointCloud2 layout: expected x, y and z')
    for k in range(3):
        run.received(MapMessage('map', k * S, bad))
    run.received(MapMessage('', 4 * S, lambda: in_map))
    run.received(MapMessage('map', 5 * S, lambda: in_map))
    result, actions = run.finish()
    block = json.loads(result.results_json)
    assert block['messages'] == 5 and block['messages_used'] == 1
    assert sorted(block['messages_skipped']) == sorted([
        '3 clouds left out: /points: x, y and z',
        '1 clouds left out: the message names no frame (an empty frame_id)'])
    assert len([a for a in actions if isinstance(a, Log) and a.level == 'warn']) == 2


def test_parameters_are_checked_together(tmp_path):
    gt = str(tmp_path / 'survey.pcd')
    write_pcd(gt, survey_patch())
    with pytest.raises(SubtScoringError, match='~map_topic'):
        map_params(lambda n, d: d)
    given = dict(map_topic='/m', ground_truth_cloud=gt, tf_timeout=-1, min_period='nan')
    with pytest.raises(SubtScoringError) as e:
        map_params(lambda n, d: given.get(n, d))
    assert '~tf_timeout' in str(e.value) and '~min_period' in str(e.value)
    p = map_params(lambda n, d: dict(map_topic='/m', ground_truth_cloud=gt,
                                     crop='0, 0, 0 1 1 1').get(n, d))
    assert p['crop'] == [0, 0, 0, 1, 1, 1] and p['map_frame'] == 'map'
