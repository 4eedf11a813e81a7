"""run_watch.RunWatch: a waiter gives up on a run that stopped, never on one that is slow."""

import pytest

from subt_scoring.online.run_watch import RunWatch

T = 1566248111 * 1000000000


def state(**kw):
    base = {'phase': 'playing', 'stamp_ns': T, 'reports_decided': 0, 'reports_total': 7,
            'tf_samples': 0, 'slam_processed': -1, 'slam_scans': -1, 'detail': ''}
    base.update(kw)
    return base


def test_a_slow_run_that_keeps_moving_is_never_given_up():
    watch = RunWatch(stall_s=60.0, start_wall=0.0)
    for i in range(1, 100):                  # a step every 50 s for over an hour
        assert watch.observe(state(tf_samples=i), 50.0 * i)
        assert not watch.stalled(50.0 * i + 59.0)


def test_a_run_that_stopped_is_given_up_after_the_stall_naming_its_last_state():
    watch = RunWatch(stall_s=60.0, start_wall=0.0, source='/scoring_node/status')
    watch.observe(state(stamp_ns=T + 12_500_000_000, phase='backlog', reports_decided=3,
                        tf_samples=11800, slam_processed=800, slam_scans=1230,
                        detail='waiting for TF still arriving'), 10.0)
    for wall in (11.0, 30.0, 69.0):          # the same status, heartbeat after heartbeat
        assert not watch.observe(state(stamp_ns=T + 12_500_000_000, phase='backlog',
                                       reports_decided=3, tf_samples=11800,
                                       slam_processed=800, slam_scans=1230,
                                       detail='waiting for TF still arriving'), wall)
        assert not watch.stalled(wall)
    assert watch.stalled(70.5)
    line = watch.describe(84.0)
    assert line.startswith('last progress 74 s ago (/scoring_node/status): ')
    for part in ('bag time t=1566248123.500', 'phase backlog', '3 of 7 reports decided',
                 '11800 TF samples taken', 'the SLAM processed 800 of 1230 scans',
                 ': waiting for TF still arriving', 'its last status came 15 s ago'):
        assert part in line, (part, line)


def test_the_totals_and_the_detail_are_not_progress():
    watch = RunWatch(stall_s=5.0, start_wall=0.0)
    watch.observe(state(), 0.0)
    assert not watch.observe(state(reports_total=9, slam_scans=5, detail='other words'), 1.0)
    assert watch.observe(state(phase='done'), 2.0)


def test_nothing_heard_counts_from_the_start():
    watch = RunWatch(stall_s=5.0, start_wall=100.0, source='/scoring_node/status')
    assert not watch.stalled(104.0)
    assert watch.stalled(105.5)
    assert watch.describe(106.0) == 'nothing heard from /scoring_node/status in 6 s'


def test_a_waiters_own_counters_are_progress_too():
    watch = RunWatch(stall_s=5.0, start_wall=0.0)
    watch.observe(state(), 0.0)
    assert watch.observe({'path_poses': 10}, 4.0)
    assert not watch.stalled(8.0)
    assert 'path poses 10' in watch.describe(8.0)


def test_a_stall_must_be_positive():
    with pytest.raises(ValueError):
        RunWatch(stall_s=0)
