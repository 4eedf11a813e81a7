"""scoring_node's run (`online.scoring_run.ScoringRun`) driven without a roscore.

A `World` plays the part of the graph with a fake clock: the player's clock advances
with its `sleep` at the playback rate, the bag's TF (read with the offline reader)
reaches the run as the clock passes each sample's record time, the aligner's history
(`offline.aligner_steps`, the aligner's Umeyama over the same TF) as the clock passes
each sighting, and the player leaves the graph at the bag's end. Nothing of ROS is
imported or stood in for: the run only sees `RunPorts`' plain data.

The expectations are the generator's truth (artifacts/*.truth.json) through the tests'
own Kabsch and nearest-artifact search (test/reference.py), as the rostests'
checkers compute them, within 1e-6 m; the decisions and statuses are the rostests'.
"""

import json
import math
import os
import time

import numpy as np
import pytest

from reference import (brute_force_relative_rmse, expected_reports, kabsch, odom_point,
                       read_points, stats)
from subt_scoring.core.config import ScoringConfig
from subt_scoring.core.tf_gaps import TfGaps
from subt_scoring.formats import read_coded_artifacts
from subt_scoring.offline.offline import aligner_steps
from subt_scoring.offline.tf_source import read_bags
from subt_scoring.online.lockstep import NEVER_HOLD_NS
from subt_scoring.online.scoring_run import RunPorts, ScoringRun, run_params

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ARTIFACTS = os.path.join(REPO, 'artifacts')
BAG = os.path.join(ARTIFACTS, 'sample_sr.bag')
MAIN = os.path.join(ARTIFACTS, 'sample_sr.bag.artifacts')
FAULTS = os.path.join(ARTIFACTS, 'sample_sr_faults.bag.artifacts')
GT = os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt')
FIDUCIALS = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')
TOL = 1e-6

pytestmark = pytest.mark.skipif(not os.path.exists(BAG),
                                reason='the sample bag is made by make bags')


@pytest.fixture(scope='module')
def truth():
    with open(os.path.join(ARTIFACTS, 'sample_sr.truth.json')) as f:
        return json.load(f)


@pytest.fixture(scope='module')
def bag_tf():
    """The sample bag's TF as tf_filter passes it with odom_only (the recording's map
    stripped, an identity map -> chinook/odom)."""
    return read_bags([BAG], strip=('map', 'chinook/map'), identity=('map', 'chinook/odom'))


class Lookup:
    """A lookup into `target` of the TF that has arrived (`WorldTf`)."""

    def __init__(self, tf, target, at_edge):
        self.tf, self.inner = tf, tf.source.lookup(target, at_edge)

    def __call__(self, frame, stamp_ns):
        if stamp_ns > self.tf.latest_ns and not self.tf.all_arrived:
            return None, 'Lookup would require extrapolation into the future'
        return self.inner(frame, stamp_ns)

    def latest(self, frame):
        return self.tf.latest_ns or None


class WorldTf:
    """The run's TF (`RunPorts.make_tf`): the bag's samples, taken as the player's clock
    passes their record times, in that order (the listener's job)."""

    def __init__(self, world, source, gaps, on_taken, record=None):
        self.world, self.source, self.gaps, self.on_taken = world, source, gaps, on_taken
        self.record = record
        self.latest_ns, self.last_new_wall, self.taken, self.jump = 0, None, 0, None
        samples = []
        for child, (parent, stamps, records) in source.schedule().items():
            samples += [(int(r), int(s), parent, child) for s, r in zip(stamps, records)]
        self.pending = sorted(samples)
        self.parents = {c: p for _, _, p, c in samples}
        for parent, child, static, stamps in source.core.edges():
            if static:
                gaps.add(parent, child, 0, static=True)
        self.all_arrived = False

    def lookup(self, target, at_edge=False):
        return Lookup(self, target, at_edge)

    def arrive(self, upto_record_ns, wall, limit=None):
        """Take the samples recorded up to `upto_record_ns` (the player's clock), at
        most `limit` of them (a graph slower than playback)."""
        i = 0
        taken = []
        while (i < len(self.pending) and self.pending[i][0] <= upto_record_ns
               and (limit is None or i < limit)):
            _, stamp, parent, child = self.pending[i]
            self.gaps.add(parent, child, stamp)
            self.latest_ns = max(self.latest_ns, stamp)
            taken.append((child, stamp))
            i += 1
        del self.pending[:i]
        if taken:
            self.taken += len(taken)
            self.last_new_wall = wall
            if self.record is not None:
                self.record('/tf', [(self.parents[c], c, st) for c, st in taken],
                            self.world.clock_ns)
            if self.on_taken is not None:
                self.on_taken(taken)
        self.all_arrived = not self.pending

    def check_jump(self):
        return self.jump

    def counts(self, final=False):
        return {}, {}


class LineWriter:
    """The recording's writer (`Recording`'s open_writer): a JSON line per message, what
    is not plain data (a marker list) as its length; after the world's
    `writer_fails_after` messages, a full disk."""

    def __init__(self, path, world):
        self.f, self.count, self.world = open(path, 'w'), 0, world

    def write(self, topic, msg, t_ns):
        fail_after = self.world.writer_fails_after
        if fail_after is not None and self.count >= fail_after:
            raise OSError(28, 'No space left on device')
        self.count += 1
        self.f.write(json.dumps([topic, t_ns, msg if topic == '/tf' else len(msg)]) + '\n')

    def close(self):
        self.f.close()


class World(RunPorts):
    """The graph around the run: a fake wall clock, the player's clock (paused until
    unpaused, then `rate` bag seconds a wall second, gone at the bag's end), the bag's
    TF and the aligner's history as the clock reaches them, and every action kept."""

    def __init__(self, source, robots, rate=20.0, tf_lag_s=0.0):
        self.source, self.rate = source, rate
        self.tf_per_s = None         # samples the graph carries a wall second (None: all)
        self.max_behind_ns = 0       # the player's largest lead over the TF not yet taken
        self.events = []             # ('progress', stamp), ('tf_all_in',), ('done',)
        self.wall_s = 1000.0
        self.clock_ns = source.first_ns
        self.end_ns = source.last_ns
        self.playing = False
        self.tf_lag_ns = int(tf_lag_s * 1e9)
        self.logs, self.printed, self.markers, self.progress = [], [], [], []
        self.statuses, self.paths, self.done = [], [], 0
        self.shutdown_at_ns = None     # a SIGINT once the clock is there
        self.shutdown_said = False
        self.writer_fails_after = None   # a recording whose disk fills after N messages
        self.player_gone = False
        self.held_by = None          # a Lockstep: the player waits for its progress
        # each robot's aligner (robots: [(its map frame, its coded lines)]): its history
        surveyed = dict(read_points(FIDUCIALS))
        self.steps = [aligner_steps(reports, surveyed, source.lookup(map_frame), map_frame,
                                    horizon_ns=source.last_ns, tf_timeout_ns=int(5e9),
                                    edge_lookup=source.lookup(map_frame, at_edge=True))
                      for map_frame, reports in robots]
        self.steps_given = [0] * len(robots)
        self.run = None

    # RunPorts
    def now_ns(self):
        return self.clock_ns

    def wall(self):
        return self.wall_s

    def is_shutdown(self):
        return self.shutdown_at_ns is not None and self.clock_ns >= self.shutdown_at_ns

    def make_tf(self, cache_time_s, gaps, on_first_repeat, on_first_invalid, record, on_taken):
        self.tf = WorldTf(self, self.source, gaps, on_taken, record)
        return self.tf

    def open_writer(self, path):
        return LineWriter(path, self)

    def read_back(self, path):
        """The TF of a recording LineWriter wrote."""
        gaps = TfGaps()
        with open(path) as f:
            for line in f:
                topic, _, samples = json.loads(line)
                if topic == '/tf':
                    for parent, child, stamp in samples:
                        gaps.add(parent, child, stamp)
        return gaps

    def log(self, level, text):
        self.logs.append((level, text))

    def print(self, text):
        self.printed.append(text)

    def recording_opened(self, recording):
        self.recording = recording

    def publish_markers(self, specs, frame_id):
        self.markers.append((specs, frame_id))
        if getattr(self, 'recording', None) is not None:
            self.recording.put('/scoring_node/markers', specs)

    def publish_path(self, robot, samples, frame_id):
        self.paths.append((robot, samples, frame_id))

    def publish_progress(self, stamp_ns):
        self.progress.append(stamp_ns)
        self.events.append(('progress', stamp_ns))

    def publish_status(self, state):
        self.statuses.append(dict(state))

    def publish_done(self):
        self.done += 1
        self.events.append(('done',))

    def unpause_player(self, service):
        self.playing = True

    def player_alive(self, node):
        return not self.player_gone

    def sleep(self, seconds):
        self.wall_s += seconds
        if self.playing and not self.player_gone:
            step = int(seconds * self.rate * 1e9)
            if self.held_by is not None:
                # rosbag play --rate-control-topic: no further than the lead past the
                # stamp last published on ~progress
                bound = (self.progress[-1] + self.held_by.lead_ns if self.progress
                         else self.clock_ns)
                step = max(0, min(step, bound - self.clock_ns))
            self.clock_ns = min(self.clock_ns + step, self.end_ns)
            if self.clock_ns >= self.end_ns:
                self.player_gone = True
        recording = getattr(self, 'recording', None)
        if self.writer_fails_after is not None and recording is not None:
            # the writer thread is real: what the loop sees of it waits for its queue
            while recording.pending() and not recording.closed:
                time.sleep(0.001)
        if self.is_shutdown() and not self.shutdown_said and self.run is not None:
            # (rospy runs its shutdown hooks at the signal, before the loop sees it)
            self.shutdown_said = True
            self.run.on_shutdown()
        self.deliver(None if self.tf_per_s is None else max(1, int(self.tf_per_s * seconds)))

    def deliver(self, limit=None):
        all_in = self.tf.all_arrived
        self.tf.arrive(self.clock_ns - self.tf_lag_ns if not self.player_gone else self.end_ns,
                       self.wall_s, limit)
        if self.tf.all_arrived and not all_in:
            self.events.append(('tf_all_in',))
        if self.tf.pending and self.tf.pending[0][0] <= self.clock_ns:
            self.max_behind_ns = max(self.max_behind_ns, self.clock_ns - self.tf.pending[0][0])
        for i, steps in enumerate(self.steps):
            given = [s for s in steps if s.stamp_ns <= self.tf.latest_ns]
            if len(given) > self.steps_given[i] and self.run is not None:
                self.steps_given[i] = len(given)
                self.run.history(i, given, len(steps))

    def levels(self, level):
        return [t for l, t in self.logs if l == level]


def config(tmp_path, artifacts=MAIN, **kw):
    return ScoringConfig(ground_truth=GT, fiducials=FIDUCIALS, artifacts=artifacts,
                         results=str(tmp_path / 'run.json'), **kw)


def make_run(tmp_path, bag_tf, artifacts=MAIN, rate=20.0, cfg_kw=None, **given):
    cfg = config(tmp_path, artifacts, **(cfg_kw or {}))
    params = dict(player_node='/player', unpause_player=True, bag=[BAG], odom_only=True,
                  settle_time=0.0, rate=rate)
    params.update(given)
    extra = run_params(cfg, params)
    world = World(bag_tf, [('map', read_coded_artifacts(artifacts))], rate=rate)
    run = ScoringRun(cfg, extra, world)
    world.run = run
    return run, world


def results(tmp_path):
    with open(str(tmp_path / 'run.json')) as f:
        return json.load(f)


def assert_truth(detail, exp):
    assert [d['label'] for d in detail] == [e[1] for e in exp]
    for d, (stamp, label, status, p, err, err2) in zip(detail, exp):
        assert d['time'] == pytest.approx(stamp / 1e9, abs=1e-6)
        assert d['status'] == status, d['reason']
        if p is None:
            assert d['position'] is None
        else:
            assert np.linalg.norm(np.array(d['position']) - p) < TOL
            assert d['error'] == pytest.approx(err, abs=TOL)
            assert d['error_2d'] == pytest.approx(err2, abs=TOL)


def check_sample_run(tmp_path, truth, name):
    """Every check of test/rostest/check_sample_run.py (map = odom) on the run's results
    file and time series, from the truth's lines of the artifacts file `name`."""
    res = results(tmp_path)
    lines = truth['reports'][name]
    gt, surveyed = read_points(GT), dict(read_points(FIDUCIALS))
    exp = expected(truth, name)
    assert_truth(res['reports_detail'], exp)
    for d, e in zip(res['reports_detail'], exp):
        assert d['scored'] == (e[2] == 'scored') and (d['status'] == 'scored' or d['reason'])
    # the summary
    matched = [e for e in exp if e[4] is not None]
    assert res['reports'] == len(exp)
    assert res['score'] == sum(1 for e in exp if e[2] == 'scored')
    assert res['score_2d'] == sum(1 for e in matched if e[5] <= 5.0)
    for keys, column in ((('rmse', 'min_error', 'max_error'), 4),
                         (('rmse_2d', 'min_error_2d', 'max_error_2d'), 5)):
        for key, value in zip(keys, stats([e[column] for e in matched])):
            assert res[key] == pytest.approx(value, abs=TOL), key
    assert (res['mode'], res['threshold']) == ('paper', 5.0)
    assert res['run'] == name.replace('.bag.artifacts', '')
    # the run's length and duration
    assert res['duration_s'] == pytest.approx(truth['bag']['duration_s'], abs=1e-9)
    assert res['length_m'] == pytest.approx(truth['odom_path_length_m'], rel=0.02)
    # the alignment block: the Kabsch of every fiducial's latest sighting
    latest = {}
    for e in sorted(lines, key=lambda e: (e['stamp_ns'], e['line'])):
        if e['label'].startswith('fiducial_') and e['T_odom_base'] is not None:
            latest[e['label']] = e
    labels = sorted(latest)
    src = [odom_point(latest[l]) for l in labels]
    dst = [surveyed[l] for l in labels]
    R, t = kabsch(src, dst)
    a = res['alignment']
    assert sorted(a['fiducials']) == labels
    T = np.array(a['T_darpa_map'])
    assert np.allclose(T[:3, :3], R, atol=1e-9) and np.allclose(T[:3, 3], t, atol=1e-8)
    resid = np.linalg.norm(np.array(src).dot(R.T) + t - np.array(dst), axis=1)
    assert a['rms_residual'] == pytest.approx(math.sqrt(np.mean(resid ** 2)), abs=1e-6)
    # the time series: a row per matched report, the running RMSE
    rows = [l.split() for l in open(str(tmp_path / 'run.rmse.txt'))
            if l.strip() and not l.startswith('#')]
    assert len(rows) == len(matched)
    for i, (row, e) in enumerate(zip(rows, matched)):
        assert len(row) == 12 and int(row[2]) == i + 1
        assert float(row[1]) == pytest.approx(e[4], abs=TOL)
        assert float(row[3]) == pytest.approx(stats([m[4] for m in matched[:i + 1]])[0], abs=TOL)
    # the relative metric
    labels_gt = {label for label, _ in gt}
    placed = [(e['label'], odom_point(e)) for e in sorted(lines, key=lambda e: (e['stamp_ns'],
                                                                                e['line']))
              if not e['label'].startswith('fiducial_') and e['label'] in labels_gt
              and e['T_odom_base'] is not None]
    assert res['relative_rmse'] == pytest.approx(brute_force_relative_rmse(placed, gt), abs=1e-6)
    # every TF sample of the bag (after the strip rule) taken
    assert res['tf_dropped'] is False
    assert res['tf_delivery']['received'] == res['tf_delivery']['bag_samples'] == \
        truth['bag']['samples']
    return res


def expected(truth, name):
    return expected_reports(truth['reports'][name], read_points(GT),
                            dict(read_points(FIDUCIALS)), odom_point, 5.0)


# ---------------------------------------------------------------- the rostests' runs

def test_sample_run_scores_the_truth(tmp_path, bag_tf, truth):
    """sample_run_odom_only / sample_run_faults' main run: every report where the
    generator put it, the player started once everything listens, ~done at the end."""
    run, world = make_run(tmp_path, bag_tf)
    run.spin()
    res = check_sample_run(tmp_path, truth, 'sample_sr.bag.artifacts')
    assert world.done == 1 and world.statuses[-1]['phase'] == 'done'
    assert world.statuses[-1]['reports_decided'] == world.statuses[-1]['reports_total']
    assert any('Table I (sample_sr)' in p for p in world.printed)
    assert ('info', 'playback started (/player/pause_playback)') in world.logs
    # the path rviz shows: the report frame every second in darpa, as the results say
    assert world.paths and len(res['path_darpa']) >= int(truth['bag']['duration_s']) - 1


def test_faults_get_their_statuses(tmp_path, bag_tf, truth):
    """sample_run_faults (this test is its checks now): a report before the third
    fiducial, an unknown label and a report after the bag's end, each with its status
    and reason, and every check of check_sample_run on the rest."""
    run, world = make_run(tmp_path, bag_tf, FAULTS)
    run.spin()
    detail = check_sample_run(tmp_path, truth, 'sample_sr_faults.bag.artifacts')['reports_detail']
    statuses = [d['status'] for d in detail]
    assert statuses[0] == 'unaligned' and statuses[-1] == 'no_transform'
    assert statuses.count('unknown_label') == 1
    assert 'holding 2 of the 3 fiducials' in detail[0]['reason']
    assert 'extrapolation' in detail[-1]['reason']


def test_lockstep_holds_the_player_and_releases_it_after_the_last_tf(tmp_path, bag_tf, truth):
    """sample_run_lockstep: at 500x through a graph that carries 2,000 samples a second,
    ~progress never lets the player lead the TF not yet taken by more than the lead, no
    sample is lost, the truth holds; once the last TF is in, ~progress no longer holds
    (NEVER_HOLD_NS) before the run ends."""
    run, world = make_run(tmp_path, bag_tf, rate=500.0, lockstep=True, lockstep_lead=2.0)
    world.held_by = run.lockstep
    world.tf_per_s = 2000
    run.spin()
    res = results(tmp_path)
    assert_truth(res['reports_detail'], expected(truth, 'sample_sr.bag.artifacts'))
    lead_ns = run.lockstep.lead_ns
    # (the player moves in steps of 10 ms of wall time: 5 s of bag at 500x, bounded by
    # the lead past the progress)
    assert 0 < world.max_behind_ns <= lead_ns + 1
    assert not res['tf_dropped']
    assert res['tf_delivery']['lockstep']['released'] == 0
    assert res['tf_delivery']['lockstep']['played_rate'] < 0.5 * 500
    all_in = world.events.index(('tf_all_in',))
    after = [e[1] for e in world.events[all_in:] if e[0] == 'progress']
    assert after and after[0] == NEVER_HOLD_NS and set(after) == {NEVER_HOLD_NS}
    assert world.events.index(('done',)) > all_in


def test_the_player_ending_early_expects_only_what_it_played(tmp_path, bag_tf, truth):
    """play_args -u 120: the player leaves after 120 s of bag; only that span's TF is
    expected (nothing dropped), the reports within it are the truth's, the ones after it
    decided as at the end of a bag (no TF there)."""
    run, world = make_run(tmp_path, bag_tf, play_args='-u 120')
    world.end_ns = world.source.first_ns + int(120e9)
    run.spin()
    res = results(tmp_path)
    exp = expected(truth, 'sample_sr.bag.artifacts')
    cut = world.end_ns - int(5e9)   # (tf_timeout before the end: the truth's own TF)
    before = [(d, e) for d, e in zip(res['reports_detail'], exp) if e[0] < cut]
    assert before and len(before) < len(exp)
    assert_truth([d for d, _ in before], [e for _, e in before])
    after = [d for d, e in zip(res['reports_detail'], exp) if e[0] > world.end_ns]
    assert after and all(d['status'] == 'no_transform' for d in after)
    assert res['tf_dropped'] is False
    assert res['tf_delivery']['bag_samples'] == res['tf_delivery']['received'] < \
        truth['bag']['samples']
    assert world.done == 1


def test_the_player_dying_midway_says_the_tf_it_never_sent(tmp_path, bag_tf, truth):
    """The player is killed halfway (no play_args): the run ends once TF stops, the
    reports before are the truth's, and the TF the bag holds after the death is counted
    as dropped and said."""
    run, world = make_run(tmp_path, bag_tf)
    half = (world.source.first_ns + world.source.last_ns) // 2
    world.end_ns = half
    run.spin()
    res = results(tmp_path)
    exp = expected(truth, 'sample_sr.bag.artifacts')
    before = [(d, e) for d, e in zip(res['reports_detail'], exp) if e[0] < half - int(5e9)]
    assert before
    assert_truth([d for d, _ in before], [e for _, e in before])
    assert res['tf_dropped'] is True
    missing = res['tf_delivery']['missing']
    assert 'chinook/odom -> chinook/base' in missing
    assert res['tf_delivery']['received'] < res['tf_delivery']['bag_samples']
    assert world.levels('error') and world.done == 1


def test_time_jumping_back_ends_the_run_on_the_first_pass(tmp_path, bag_tf, truth):
    """faults_loop: the clock jumps back (rosbag play -l); the run ends there with a
    message and the first pass's results."""
    run, world = make_run(tmp_path, bag_tf)
    original = world.sleep

    def sleep(seconds):
        original(seconds)
        if world.player_gone and world.tf.jump is None:
            world.tf.jump = (world.end_ns, world.source.first_ns)
            world.player_gone = False   # the player goes on with the next pass
            world.playing = False
    world.sleep = sleep
    run.spin()
    assert_truth(results(tmp_path)['reports_detail'], expected(truth, 'sample_sr.bag.artifacts'))
    assert any('ROS time jumped back' in t for t in world.levels('error'))
    assert {'phase': 'backlog', 'detail': 'the rest of the pass before the jump back'} in [
        {k: st[k] for k in ('phase', 'detail')} for st in world.statuses]
    # the aligner starting over on the next pass is not this run's
    steps = list(run.channels[0].session.steps)
    run.history(0, world.steps[0][:1], 1)
    assert list(run.channels[0].session.steps) == steps
    assert world.done == 1


def test_sigint_mid_run_writes_what_was_decided(tmp_path, bag_tf, truth):
    """A shutdown (Ctrl-C) halfway: the loop stops, the results hold the reports decided
    so far and the rest as at the end; ~done is still said."""
    run, world = make_run(tmp_path, bag_tf, record=str(tmp_path / 'rec.bag'))
    world.shutdown_at_ns = (world.source.first_ns + world.source.last_ns) // 2
    run.spin()
    assert any('the run was interrupted' in t for t in world.levels('warn'))
    assert os.path.exists(str(tmp_path / 'rec.bag'))
    detail = results(tmp_path)['reports_detail']
    exp = expected(truth, 'sample_sr.bag.artifacts')
    # (the reports still waiting at the shutdown are not decided: the run was cut short)
    assert 0 < len(detail) < len(exp)
    assert all(e[0] <= world.shutdown_at_ns for e in exp[:len(detail)])
    assert_truth(detail, exp[:len(detail)])
    assert world.done == 1 and world.statuses[-1]['phase'] == 'done'


def test_contradictory_parameters_are_refused(tmp_path):
    cfg = config(tmp_path)
    with pytest.raises(Exception, match='choose one'):
        run_params(cfg, {'bag_map': True, 'odom_only': True})
    with pytest.raises(Exception, match='unpause_player needs player_node'):
        run_params(cfg, {'unpause_player': True})
    with pytest.raises(Exception, match='record_topics'):
        run_params(cfg, {'record_topics': 'a b'})


def test_live_reports_as_the_service_answers_them(tmp_path, bag_tf, truth):
    """live_reports: a budget of 4; a report in chinook/base while the bag plays (A), one
    before the third fiducial (B), an unknown type (C), A again in map (D: already
    found), one in darpa 1 m from survivor #3 (E), one on the topic (F), one past the
    budget (G). Positions from the truth and the tests' own Kabsch."""
    run, world = make_run(tmp_path, bag_tf, rate=10.0, live_report_limit=4)
    lines = sorted(truth['reports']['sample_sr.bag.artifacts'], key=lambda e: e['stamp_ns'])
    gt, surveyed = read_points(GT), dict(read_points(FIDUCIALS))
    fids = [(e['stamp_ns'], e['label'], odom_point(e)) for e in lines
            if e['label'].startswith('fiducial_')]
    arts = [e for e in lines if not e['label'].startswith('fiducial_')]
    first, second, third_art = arts[:3]
    asked = {}
    original = world.sleep

    def sleep(seconds):   # A: asked while the bag plays, once the clock passed its stamp
        original(seconds)
        if 'A' not in asked and world.clock_ns >= first['stamp_ns'] + 200000000:
            asked['A'] = None
            asked['A'] = run.live_report(first['label'], first['stamp_ns'], 'chinook/base',
                                         first['point_report'], 'chinook')
            asked['A_during_playback'] = not world.player_gone
    world.sleep = sleep
    run.spin()
    third = sorted(s for s, _, _ in fids)[2]
    surv = gt[3][1] + np.array([0.6, 0.0, -0.8])
    asked['B'] = run.live_report(first['label'], third - 300000000, 'chinook/base',
                                 first['point_report'], 'chinook')
    asked['C'] = run.live_report('robot_dog', first['stamp_ns'], 'darpa', (1, 2, 3), '')
    asked['D'] = run.live_report(first['label'], first['stamp_ns'], 'map',
                                 odom_point(first), 'chinook')
    asked['E'] = run.live_report('survivor', first['stamp_ns'], 'darpa', surv, 'operator')
    asked['F'] = run.live_report(second['label'], second['stamp_ns'], '/chinook/base',
                                 second['point_report'], 'topic_bot')
    asked['G'] = run.live_report(third_art['label'], third_art['stamp_ns'], 'chinook/base',
                                 third_art['point_report'], 'chinook')
    assert asked['A_during_playback']

    def darpa(p_map, stamp_ns):
        seen = {label: p for s, label, p in fids if s <= stamp_ns}
        labels = sorted(seen)
        R, t = kabsch([seen[l] for l in labels], [surveyed[l] for l in labels])
        return R.dot(p_map) + t

    def nearest(label, p):
        return min((float(np.linalg.norm(q - p)), i) for i, (l, q) in enumerate(gt)
                   if l == label)[::-1]
    placed = {'A': darpa(odom_point(first), first['stamp_ns']),
              'D': darpa(odom_point(first), first['stamp_ns']), 'E': surv,
              'F': darpa(odom_point(second), second['stamp_ns']),
              'G': darpa(odom_point(third_art), third_art['stamp_ns'])}
    expect = {'B': 'unaligned', 'C': 'unknown_label', 'A': 'scored', 'D': 'missed',
              'E': 'scored', 'F': nearest(second['label'], placed['F'])[1] <= 5.0 and 'scored'
              or 'missed', 'G': 'missed'}
    for name in 'ABCDEFG':
        answer = run.live.answer(asked[name])
        assert answer['status'] == expect[name], (name, answer['reason'])
        if name in placed:
            gi, err = nearest(asked[name].result.label, placed[name])
            assert np.linalg.norm(np.array(answer['position_darpa']) - placed[name]) < TOL
            assert answer['error'] == pytest.approx(err, abs=TOL) and answer['gt_index'] == gi
    assert 'holding 2 of the 3 fiducials' in run.live.answer(asked['B'])['reason']
    assert 'already found' in run.live.answer(asked['D'])['reason']
    assert run.live.answer(asked['E'])['error'] == pytest.approx(1.0, abs=1e-9)
    assert 'over the report budget of 4' in run.live.answer(asked['G'])['reason']
    assert run.live.answer(asked['G'])['reports_left'] == 0
    res = results(tmp_path)
    assert list(res)[-2:] == ['live_reports', 'live_summary'] and len(res['live_reports']) == 7


def test_a_live_reports_lagging_tf_is_waited_for_while_it_advances(tmp_path, bag_tf, truth):
    """A live report stamped 40 s of bag ahead of the TF that has come (4 s of wall time
    at 10x, twice ~live_wait) is placed once its TF comes, where the truth says; past the
    bag's end, where the chain no longer moves, one is given up after ~live_wait."""
    run, world = make_run(tmp_path, bag_tf, rate=10.0, live_wait=2.0)
    lines = sorted(truth['reports']['sample_sr.bag.artifacts'], key=lambda e: e['stamp_ns'])
    gt, surveyed = read_points(GT), dict(read_points(FIDUCIALS))
    fids = [(e['stamp_ns'], e['label'], odom_point(e)) for e in lines
            if e['label'].startswith('fiducial_')]
    late = [e for e in lines if not e['label'].startswith('fiducial_')][-1]
    asked = {}
    original = world.sleep

    def sleep(seconds):
        original(seconds)
        if 'late' not in asked and world.clock_ns >= late['stamp_ns'] - 40 * 10 ** 9:
            asked['late'] = None
            asked['wall'] = world.wall_s
            asked['late'] = run.live_report(late['label'], late['stamp_ns'], 'chinook/base',
                                            late['point_report'], 'chinook')
            asked['waited'] = world.wall_s - asked['wall']
    world.sleep = sleep
    run.spin()
    assert asked['waited'] > 3.0      # > live_wait: the wait followed the TF
    seen = {label: p for st, label, p in fids if st <= late['stamp_ns']}
    R, t = kabsch([seen[l] for l in sorted(seen)], [surveyed[l] for l in sorted(seen)])
    expected = R.dot(odom_point(late)) + t
    answer = run.live.answer(asked['late'])
    assert answer['status'] in ('scored', 'missed'), answer['reason']
    assert np.linalg.norm(np.array(answer['position_darpa']) - expected) < TOL
    before = world.wall_s
    beyond = run.live.answer(run.live_report(late['label'], world.end_ns + 60 * 10 ** 9,
                                             'chinook/base', late['point_report'], 'chinook'))
    assert beyond['status'] == 'no_transform', beyond
    assert 2.0 <= world.wall_s - before <= 2.1


TEAM_BAG = os.path.join(ARTIFACTS, 'sr_team.bag')
ROBOTS = ['chinook', 'husky']


@pytest.mark.skipif(not os.path.exists(TEAM_BAG), reason='the team bag is made by make bags')
def test_team_run_scores_each_robot_and_the_team(tmp_path):
    """team_run: two robots on their own frames and aligners at 10x; each robot's row
    and the team's (the shared artifact counted once) as the truth says."""
    from reference import team_expected
    with open(os.path.join(ARTIFACTS, 'sr_team.truth.json')) as f:
        truth = json.load(f)
    source = read_bags([TEAM_BAG], strip=['map'] + [r + '/map' for r in ROBOTS])
    for r in ROBOTS:
        source.add_identity(r + '/map', r + '/odom')
    cfg = ScoringConfig(ground_truth=GT, fiducials=FIDUCIALS, robots=ROBOTS,
                        artifacts_pattern=os.path.join(ARTIFACTS, 'sr_team.{robot}.artifacts'),
                        results=str(tmp_path / 'run.json'), team_mode='unique')
    extra = run_params(cfg, dict(player_node='/player', unpause_player=True, bag=[TEAM_BAG],
                                 odom_only=True, settle_time=0.0, rate=10.0))
    world = World(source, [(r + '/map', read_coded_artifacts(
        os.path.join(ARTIFACTS, 'sr_team.%s.artifacts' % r))) for r in ROBOTS], rate=10.0)
    run = ScoringRun(cfg, extra, world)
    world.run = run
    run.spin()
    res = results(tmp_path)
    gt, surveyed = read_points(GT), dict(read_points(FIDUCIALS))
    exp = {r: expected_reports(truth['reports']['sr_team.%s.artifacts' % r], gt, surveyed,
                               odom_point, 5.0) for r in ROBOTS}
    assert list(res['robots']) == ROBOTS
    for r in ROBOTS:
        assert_truth(res['robots'][r]['reports_detail'], exp[r])
        assert all(d['robot'] == r for d in res['robots'][r]['reports_detail'])
    team = team_expected([(r, exp[r]) for r in ROBOTS], gt)
    detail = res['reports_detail']
    assert [(d['robot'], d['label'], d['scored']) for d in detail] == \
        [(robot, label, scored) for robot, _, label, scored, _, _ in team]
    for d, (_, stamp, _, _, p, err) in zip(detail, team):
        assert np.linalg.norm(np.array(d['position']) - p) < TOL
    assert res['score'] == sum(1 for t in team if t[3]) and res['mode'] == 'unique'
    assert res['rmse'] == pytest.approx(stats([t[5] for t in team])[0], abs=TOL)
    shared = [int(k) for k in truth['shared_artifacts']]
    seconds = [d for d in detail if d['gt_index'] in shared and not d['scored']]
    assert seconds and all('already found' in d['reason'] for d in seconds)
    assert {robot for robot, _, _ in world.paths} == set(ROBOTS)
    assert world.done == 1


CHALLENGE_BAG = os.path.join(ARTIFACTS, 'subt_challenge.bag')


class NoTf:
    """A played bag with no TF (SubT Challenge data: every report already in darpa)."""

    def __init__(self, bag):
        self.first_ns, self.last_ns = bag.start_ns, bag.end_ns

    def schedule(self):
        return {}

    class core:
        @staticmethod
        def edges():
            return []


@pytest.mark.skipif(not os.path.exists(CHALLENGE_BAG), reason='made by make bags')
def test_reports_given_in_darpa_are_decided_as_they_come(tmp_path):
    """subt_challenge: DARPA's reports (~reports_topic, their bytes and definition as
    published) scored as they arrive, against the published list, as the truth says."""
    from reference import challenge_expected
    from subt_scoring.bags import open_bag
    with open(os.path.join(ARTIFACTS, 'subt_challenge.truth.json')) as f:
        truth = json.load(f)
    csv = os.path.join(ARTIFACTS, 'subt_challenge_artifacts.csv')
    bag = open_bag(CHALLENGE_BAG, need_tf=None)
    topic = '/subt/artifact_reports'
    cfg = ScoringConfig(ground_truth=csv, reports_topic=topic, mode='unique',
                        results=str(tmp_path / 'run.json'))
    extra = run_params(cfg, dict(player_node='/player', unpause_player=True,
                                 bag=[CHALLENGE_BAG], settle_time=0.0, rate=5.0))
    world = World(NoTf(bag), [], rate=5.0)
    run = ScoringRun(cfg, extra, world)
    world.run = run
    waiting = list(bag.raw_messages(topic))
    original = world.sleep

    def sleep(seconds):
        original(seconds)
        while waiting and (waiting[0].record_ns <= world.clock_ns or world.player_gone):
            run.darpa_report(waiting.pop(0))
    world.sleep = sleep
    run.spin()
    res = results(tmp_path)
    exp = challenge_expected(truth, csv)
    detail = res['reports_detail']
    assert len(detail) == len(truth['reports']) == len(exp)
    for r, d, (gi, error, scored) in zip(truth['reports'], detail, exp):
        assert d['time'] == pytest.approx(r['stamp_ns'] / 1e9, abs=1e-6)
        assert d['scored'] == scored, (r, d)
        if error is None:
            assert d['status'] == 'unknown_label'
        else:
            assert d['error'] == pytest.approx(error, abs=1e-9) and d['gt_index'] == gi
    assert res['score'] == sum(s for _, _, s in exp) and res['mode'] == 'unique'
    assert res['length_m'] is None and res['alignment']['given']
    assert 'darpa_verdicts' in res
    assert world.done == 1


LIDAR_BAG = os.path.join(ARTIFACTS, 'sr_lidar.bag')
SCANS = '/chinook/ouster/points'


@pytest.mark.skipif(not os.path.exists(LIDAR_BAG), reason='made by make bags')
def test_a_slow_slam_holds_playback_and_gets_every_scan(tmp_path):
    """slow_slam: a user's SLAM slower than playback (0.03 s a scan, 0.5 s every tenth),
    telling what it processed by its TF only, on the first 30 s of sr_lidar at 5x
    (play_args -u 30): the player never leads the scan the SLAM works on by more than
    the lead, every played scan reaches it, the results count the played span."""
    from subt_scoring.online.slam_input import bag_scan_times
    source = read_bags([LIDAR_BAG], strip=('map', 'chinook/map'), identity=('map', 'chinook/odom'))
    artifacts = os.path.join(ARTIFACTS, 'sr_lidar.bag.artifacts')
    cfg = config(tmp_path, artifacts)
    extra = run_params(cfg, dict(player_node='/player', unpause_player=True, bag=[LIDAR_BAG],
                                 odom_only=False, settle_time=0.0, rate=5.0, lockstep=True,
                                 play_args='-u 30', slam_scans_topic=SCANS, slam_output='tf',
                                 slam_input_wait=20.0))
    world = World(source, [('map', read_coded_artifacts(artifacts))], rate=5.0)
    world.end_ns = source.first_ns + int(30e9)
    run = ScoringRun(cfg, extra, world)
    world.run = run
    world.held_by = run.lockstep
    start, end, _ = run.window
    scans = [t for t in bag_scan_times([LIDAR_BAG], SCANS) if t >= start and t <= end]
    assert run.slam_scans == len(scans) > 100
    slam = {'seen': 0, 'done': 0, 'busy_until': None, 'max_lead_ns': 0}
    original = world.sleep

    def sleep(seconds):
        original(seconds)
        while slam['seen'] < len(scans) and scans[slam['seen']] <= world.clock_ns:
            slam['seen'] += 1          # published by the player: in the SLAM's queue
        if slam['done'] < slam['seen']:
            slam['max_lead_ns'] = max(slam['max_lead_ns'], world.clock_ns - scans[slam['done']])
            if slam['busy_until'] is None:
                slam['busy_until'] = world.wall_s + (0.5 if slam['done'] % 10 == 9 else 0.03)
            elif world.wall_s >= slam['busy_until']:
                # its TF out of the map frame, stamped as the scan
                world.tf.on_taken([('chinook/odom', scans[slam['done']])])
                slam['done'] += 1
                slam['busy_until'] = None
    world.sleep = sleep
    run.spin()
    res = results(tmp_path)
    assert slam['seen'] == slam['done'] == len(scans)
    assert 0 < slam['max_lead_ns'] <= run.lockstep.lead_ns + 1
    assert res['slam_input'] == {'topic': SCANS, 'scans': len(scans), 'processed': len(scans),
                                 'dropped': 0}
    assert not res['tf_dropped']
    assert res['tf_delivery']['lockstep']['slam_silent'] == 0


def test_the_recording_holds_what_was_scored(tmp_path, bag_tf):
    """record:=: every TF sample taken and the markers go into the recording, closed and
    read back at the end (no line about TF missing from it)."""
    run, world = make_run(tmp_path, bag_tf, record=str(tmp_path / 'rec.bag'))
    run.spin()
    with open(str(tmp_path / 'rec.bag')) as f:
        lines = [json.loads(l) for l in f]
    assert sum(len(l[2]) for l in lines if l[0] == '/tf') == world.tf.taken == 12016
    assert any(l[0] == '/scoring_node/markers' for l in lines)
    assert any('recorded the run in' in t for t in world.levels('info'))
    assert not world.levels('error')


def test_a_recording_that_fails_midway_is_said_at_once_and_scoring_goes_on(tmp_path, bag_tf,
                                                                           truth):
    run, world = make_run(tmp_path, bag_tf, record=str(tmp_path / 'rec.bag'))
    world.writer_fails_after = 100
    run.spin()
    errors = world.levels('error')
    assert len([e for e in errors if 'stopped' in e and 'the scoring goes on' in e]) == 1, errors
    assert any('the recording is incomplete' in e for e in errors)
    assert os.path.exists(str(tmp_path / 'rec.bag.active'))
    assert_truth(results(tmp_path)['reports_detail'], expected(truth, 'sample_sr.bag.artifacts'))
