"""lockstep.Lockstep: the ~progress stamp that holds rosbag play to what the node has taken.

The rule it must give rosbag play (--rate-control-max-delay LEAD: hold while the clock is
more than LEAD past the stamp): the player may publish every message recorded up to
LEAD past the oldest sample not yet received, and no more than `lead_messages` past it.
The schedules here are built by hand; the last test reads the sample run's bag with
rosbag itself and checks the schedule the C++ reader gives.
"""

import os

import numpy as np
import pytest

from subt_scoring.lockstep import NEVER_HOLD_NS, Lockstep

S = 1000000000
T0 = 1566248111 * S
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def link(stamps, records=None, parent='odom'):
    stamps = np.asarray(stamps, dtype=np.int64)
    records = stamps if records is None else np.asarray(records, dtype=np.int64)
    return (parent, stamps, records)


def ten_hz(n, start=T0):
    return [start + i * S // 10 for i in range(n)]


def test_progress_is_just_before_the_oldest_sample_not_received():
    stamps = ten_hz(20)
    ls = Lockstep({'base': link(stamps)}, lead_s=1.0, lead_messages=1000)
    assert ls.progress_ns() == stamps[0] - 1
    ls.received([('base', s) for s in stamps[:5]], 0.0)
    assert ls.progress_ns() == stamps[5] - 1
    ls.received([('base', s) for s in stamps[5:]], 0.0)
    assert ls.progress_ns() == NEVER_HOLD_NS


def test_a_sample_out_of_order_counts_once_the_ones_before_it_came():
    stamps = ten_hz(6)
    ls = Lockstep({'base': link(stamps)}, lead_s=1.0, lead_messages=1000)
    ls.received([('base', stamps[0]), ('base', stamps[2]), ('base', stamps[3])], 0.0)
    assert ls.progress_ns() == stamps[1] - 1
    ls.received([('base', stamps[1])], 0.0)
    assert ls.progress_ns() == stamps[4] - 1


def test_samples_the_bag_does_not_hold_are_ignored():
    stamps = ten_hz(4)
    ls = Lockstep({'base': link(stamps)}, lead_s=1.0, lead_messages=1000)
    ls.received([('base', stamps[0] + 7), ('odom', stamps[1]), ('elsewhere', stamps[0])], 0.0)
    assert ls.progress_ns() == stamps[0] - 1


def test_the_slowest_link_sets_the_progress():
    a, b = ten_hz(10), ten_hz(10, T0 + S // 20)
    ls = Lockstep({'base': link(a), 'arm': link(b, parent='base')}, lead_s=1.0,
                  lead_messages=1000)
    ls.received([('base', s) for s in a], 0.0)
    ls.received([('arm', s) for s in b[:3]], 0.0)
    assert ls.progress_ns() == b[3] - 1


def test_record_times_not_stamps_are_what_the_player_compares():
    # TF stamped 3 s before it was recorded: a progress in stamps would hold the player
    # 3 s short of the samples it waits for, for ever
    records = ten_hz(50)
    stamps = [r - 3 * S for r in records]
    ls = Lockstep({'base': link(stamps, records)}, lead_s=1.0, lead_messages=1000)
    ls.received([('base', s) for s in stamps[:10]], 0.0)
    assert ls.progress_ns() == records[10] - 1


def test_dense_tf_is_capped_by_messages_not_seconds():
    # 1 kHz TF: a lead of 1 s would be 1000 messages in a player's queue; 50 allowed
    records = [T0 + i * S // 1000 for i in range(3000)]
    ls = Lockstep({'base': link(records)}, lead_s=1.0, lead_messages=50)
    ls.received([('base', s) for s in records[:100]], 0.0)
    stamp = ls.progress_ns()
    assert stamp == records[150] - S
    # the player holds once its clock is past records[150]: 50 messages after the oldest
    # missing one at most
    assert stamp + S == records[150]


def test_samples_of_one_message_share_a_record_time():
    # five transforms a message: the cap counts messages (record times), not samples
    records = ten_hz(200)
    sched = {'l%d' % k: link([r + k for r in records], records) for k in range(5)}
    ls = Lockstep(sched, lead_s=100.0, lead_messages=10)
    for k in range(5):
        ls.received([('l%d' % k, r + k) for r in records[:20]], 0.0)
    assert ls.progress_ns() == records[30] - 100 * S


def test_a_player_held_by_samples_that_do_not_come_is_let_go():
    stamps = ten_hz(100)
    ls = Lockstep({'base': link(stamps)}, lead_s=1.0, lead_messages=1000, give_up_s=2.0,
                  quiet_s=0.2)
    ls.received([('base', s) for s in stamps[:10]], 100.0)
    clock = stamps[9] + 2 * S               # 1.1 s past the progress + lead: held
    assert not ls.check_held(stamps[10], 100.0)        # not held
    assert not ls.check_held(clock, 100.1)             # held: noted
    assert not ls.check_held(clock, 100.25)            # samples 0.25 s ago... quiet 0.15 s
    assert ls.check_held(clock, 100.31)                # quiet 0.21 s: let go
    assert ls.progress_ns() == stamps[30] - 1          # every sample recorded up to the clock
    assert ls.summary()['released'] == 1
    # one let past that still comes is taken as usual
    ls.received([('base', s) for s in stamps[10:31]], 101.0)
    assert ls.progress_ns() == stamps[31] - 1


def test_a_player_held_while_samples_still_come_waits_until_the_give_up():
    stamps = ten_hz(1000)
    ls = Lockstep({'base': link(stamps)}, lead_s=1.0, lead_messages=1000, give_up_s=2.0,
                  quiet_s=0.2)
    clock = stamps[500]
    ls.received([('base', stamps[0])], 10.0)
    assert not ls.check_held(clock, 10.0)
    wall = 10.0
    for i in range(1, 19):                  # a sample every 0.1 s: never quiet
        wall = 10.0 + 0.1 * i
        ls.received([('base', stamps[i])], wall)
        assert not ls.check_held(clock, wall)
    ls.received([('base', stamps[19])], 12.0)
    assert ls.check_held(clock, 12.01)      # held 2 s in all


def test_the_rate_played_is_bag_time_over_wall_time_while_the_clock_moves():
    ls = Lockstep({'base': link(ten_hz(10))}, lead_s=1.0)
    assert ls.played_rate() is None
    ls.check_held(T0, 5.0)                  # not moving yet (paused at the start)
    ls.check_held(T0, 6.0)
    ls.check_held(T0 + 10 * S, 7.0)         # first move: from 6.0
    ls.check_held(T0 + 40 * S, 8.0)
    ls.check_held(T0 + 40 * S, 9.5)         # the player has ended: no more moves
    assert ls.played_rate() == pytest.approx(20.0)
    assert ls.summary()['played_rate'] == 20.0


def test_nothing_to_wait_for_never_holds():
    ls = Lockstep({}, lead_s=1.0)
    assert ls.progress_ns() == NEVER_HOLD_NS
    assert not ls.check_held(T0, 0.0)
    assert ls.summary() == {'lead_s': 1.0, 'lead_messages': 1000, 'played_rate': None,
                            'released': 0}


def test_the_bag_readers_schedule_is_rosbags():
    rosbag = pytest.importorskip('rosbag')
    from subt_scoring.tf_source import read_bags
    path = os.path.join(ROOT, 'artifacts', 'sample_sr.bag')
    if not os.path.exists(path):
        pytest.skip('make bags first')
    expected = {}
    with rosbag.Bag(path) as bag:
        for _, msg, t in bag.read_messages(topics=['/tf']):
            for tr in msg.transforms:
                frames = (tr.header.frame_id.lstrip('/'), tr.child_frame_id.lstrip('/'))
                if 'map' in frames or 'chinook/map' in frames:
                    continue
                expected.setdefault(frames[1], []).append((tr.header.stamp.to_nsec(),
                                                           t.to_nsec()))
    schedule = read_bags([path]).schedule()
    assert sorted(schedule) == sorted(expected)
    for child, (parent, stamps, records) in schedule.items():
        assert parent == 'chinook/odom'
        assert list(zip(stamps.tolist(), records.tolist())) == expected[child]


def test_a_slam_that_says_what_it_processed_holds_the_player_too():
    stamps = ten_hz(100)
    scans = ten_hz(20, T0 + S // 20)         # 10 Hz scans between the TF samples
    ls = Lockstep({'base': link(stamps)}, lead_s=1.0, lead_messages=1000, scan_times=scans)
    ls.received([('base', s) for s in stamps[:50]], 0.0)   # TF is ahead
    assert ls.progress_ns() == scans[0] - 1                 # the SLAM has processed none
    ls.processed(7, 0.0)
    assert ls.progress_ns() == scans[7] - 1
    ls.processed(20, 0.0)                                   # every scan: TF sets it again
    assert ls.progress_ns() == stamps[50] - 1
    ls.received([('base', s) for s in stamps[50:]], 0.0)
    assert ls.progress_ns() == NEVER_HOLD_NS


def test_a_slam_still_processing_is_waited_for_an_idle_one_let_past():
    stamps = ten_hz(100)
    scans = ten_hz(50)
    ls = Lockstep({'base': link(stamps)}, lead_s=1.0, lead_messages=1000, give_up_s=2.0,
                  quiet_s=0.2, scan_times=scans)
    ls.received([('base', s) for s in stamps], 10.0)        # all TF in: only the SLAM holds
    clock = scans[30]
    assert not ls.check_held(clock, 10.0)                   # held from now
    for i in range(1, 10):                                  # a scan every 0.1 s
        ls.processed(i, 10.0 + 0.1 * i)
        assert not ls.check_held(clock, 10.0 + 0.1 * i)
    assert ls.progress_ns() == scans[9] - 1
    assert ls.check_held(clock, 11.15)                      # idle for 0.25 s: let go
    assert ls.progress_ns() == scans[31] - 1
    ls.processed(12, 11.2)                                  # its count still behind: no matter
    assert ls.progress_ns() == scans[31] - 1


def test_a_bags_record_times_of_a_topic_are_rosbags():
    rosbag = pytest.importorskip('rosbag')
    from subt_scoring.slam_input import bag_scan_times
    path = os.path.join(ROOT, 'artifacts', 'sample_sr.bag')
    if not os.path.exists(path):
        pytest.skip('make bags first')
    with rosbag.Bag(path) as bag:
        expected = sorted(t.to_nsec() for _, _, t in bag.read_messages(topics=['/tf']))
    assert bag_scan_times([path], '/tf') == expected
    assert bag_scan_times([path, path], '/tf') == sorted(expected + expected)
    assert bag_scan_times([path], '/no/such/topic') == []
