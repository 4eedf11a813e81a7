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

from subt_scoring.online.lockstep import NEVER_HOLD_NS, Lockstep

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


def test_a_player_held_by_a_sample_in_transit_waits_however_long_it_takes():
    # a held player waits for what it has published: on a slow machine tf_filter can take
    # seconds to relay it, and letting the player go would only pile more into the queues
    stamps = ten_hz(100)
    ls = Lockstep({'base': link(stamps)}, lead_s=1.0, lead_messages=1000, give_up_s=10.0)
    ls.received([('base', s) for s in stamps[:10]], 100.0)
    clock = stamps[9] + 2 * S               # 1.1 s past the progress + lead: held
    assert not ls.check_held(stamps[10], 100.0)        # not held
    for wall in (100.1, 101.0, 105.0, 109.9):          # held, nothing comes: it waits
        assert not ls.check_held(clock, wall)
    assert ls.progress_ns() == stamps[10] - 1
    ls.received([('base', s) for s in stamps[10:12]], 110.0)   # it came
    assert ls.progress_ns() == stamps[12] - 1
    assert ls.summary()['released'] == 0


def test_a_player_held_by_a_lost_sample_is_let_past_it_at_once():
    # a later sample of the same transform came: the one before it cannot come any more
    stamps = ten_hz(100)
    ls = Lockstep({'base': link(stamps)}, lead_s=1.0, lead_messages=1000)
    ls.received([('base', s) for s in stamps[:10]], 100.0)
    ls.received([('base', s) for s in stamps[11:13]], 100.0)   # stamps[10] lost
    assert ls.progress_ns() == stamps[10] - 1
    clock = stamps[10] + 2 * S
    assert ls.check_held(clock, 100.0)                 # let past it, no wait
    assert ls.progress_ns() == stamps[13] - 1
    assert ls.summary()['released'] == 1
    ls.received([('base', stamps[10])], 100.1)         # one let past that still comes
    assert ls.progress_ns() == stamps[13] - 1


def test_a_player_started_past_the_first_samples_is_let_past_them():
    # rosbag play -s: the first sample received is far into the bag
    stamps = ten_hz(300)
    ls = Lockstep({'base': link(stamps)}, lead_s=1.0, lead_messages=1000)
    ls.received([('base', stamps[200])], 50.0)
    assert ls.check_held(stamps[200] + S // 10, 50.0)
    assert ls.progress_ns() == stamps[201] - 1


def test_a_player_held_by_samples_that_never_come_is_let_go_after_a_silence():
    stamps = ten_hz(100)
    other = ten_hz(100, T0 + S // 20)
    ls = Lockstep({'base': link(stamps), 'arm': link(other, parent='base')}, lead_s=1.0,
                  lead_messages=1000, give_up_s=10.0)
    ls.received([('base', s) for s in stamps[:10]], 100.0)
    ls.received([('arm', s) for s in other[:50]], 100.0)
    clock = stamps[9] + 2 * S
    assert not ls.check_held(clock, 100.0)             # held from now
    assert not ls.check_held(clock, 109.9)             # silent 9.9 s: still waits
    ls.received([('arm', other[50])], 109.95)          # something came: not silent
    assert not ls.check_held(clock, 115.0)
    assert ls.check_held(clock, 120.0)                 # silent 10.05 s: let go
    assert ls.progress_ns() == stamps[30] - 1          # every sample recorded up to the clock
    assert ls.summary()['released'] == 1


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
    with_slam = Lockstep({}, lead_s=1.0, scan_times=[])
    assert with_slam.summary()['slam_silent'] == 0
    assert with_slam.summary()['max_slam_lead_s'] is None


def test_the_bag_readers_schedule_is_rosbags():
    rosbag = pytest.importorskip('rosbag')
    from subt_scoring.offline.tf_source import read_bags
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


def test_a_slow_slam_is_waited_for_a_silent_one_let_past():
    # the failure on a slow machine: a SLAM taking longer than 0.2 s a scan was let past
    # (the old rule), and ended a minute behind the bag
    stamps = ten_hz(100)
    scans = ten_hz(50)
    ls = Lockstep({'base': link(stamps)}, lead_s=1.0, lead_messages=1000, give_up_s=10.0,
                  scan_times=scans)
    ls.received([('base', s) for s in stamps], 10.0)        # all TF in: only the SLAM holds
    clock = scans[30]
    assert not ls.check_held(clock, 10.0)                   # held from now
    for i in range(1, 10):                                  # a scan every 2 s: slow
        ls.processed(i, 10.0 + 2.0 * i)
        assert not ls.check_held(clock, 10.0 + 2.0 * i + 1.9)
    assert ls.progress_ns() == scans[9] - 1
    assert ls.summary()['slam_silent'] == 0
    assert ls.summary()['max_slam_lead_s'] == pytest.approx(3.0)   # 30 - 0 scans, 10 Hz
    assert ls.check_held(clock, 28.0 + 10.01)               # silent 10 s: stopped
    assert ls.progress_ns() == scans[31] - 1
    assert ls.summary()['slam_silent'] == 1
    ls.processed(12, 40.0)                                  # its count still behind: no matter
    assert ls.progress_ns() == scans[31] - 1


def test_a_slam_without_a_count_says_what_it_processed_by_its_output_stamps():
    stamps = ten_hz(100)
    scans = ten_hz(20, T0 + S // 20)
    ls = Lockstep({'base': link(stamps)}, lead_s=1.0, lead_messages=1000, scan_times=scans,
                  slam_tf=True)
    ls.received([('base', s) for s in stamps[:50]], 0.0)
    assert ls.progress_ns() == scans[0] - 1
    ls.received([('odom', scans[6])], 0.0)                  # its TF at the 7th scan's stamp
    assert ls.processed_count == 7
    assert ls.progress_ns() == scans[7] - 1
    ls.processed_stamp(scans[9] + 1, 0.0)                   # its odometry, a little later
    assert ls.progress_ns() == scans[10] - 1
    ls.processed_stamp(scans[3], 0.0)                       # an older one: no step back
    assert ls.processed_count == 10


def test_played_window_reads_rosbag_plays_start_and_duration():
    from subt_scoring.online.lockstep import played_window
    assert played_window('', T0) == (T0, None, False)
    assert played_window('-u 130', T0) == (T0, T0 + 130 * S, False)
    assert played_window(['-s', '10', '--duration=2.5', '-l'], T0) == (
        T0 + 10 * S, T0 + 12 * S + S // 2, True)
    assert played_window('--start 1.5 -u5', T0) == (T0 + 3 * S // 2, T0 + 13 * S // 2, False)
    with pytest.raises(ValueError, match='not a number'):
        played_window('-u ten', T0)
    with pytest.raises(ValueError, match='needs a number'):
        played_window('-s', T0)


def test_in_window_keeps_what_the_player_plays():
    from subt_scoring.online.lockstep import in_window
    stamps = ten_hz(100)
    out = in_window({'base': link(stamps)}, stamps[10], stamps[20])
    parent, kept, records = out['base']
    assert parent == 'odom' and kept.tolist() == stamps[10:21] == records.tolist()
    assert in_window({'base': link(stamps)})['base'][1].tolist() == stamps


def test_a_bags_record_times_of_a_topic_are_rosbags():
    rosbag = pytest.importorskip('rosbag')
    from subt_scoring.online.slam_input import bag_scan_times
    path = os.path.join(ROOT, 'artifacts', 'sample_sr.bag')
    if not os.path.exists(path):
        pytest.skip('make bags first')
    with rosbag.Bag(path) as bag:
        expected = sorted(t.to_nsec() for _, _, t in bag.read_messages(topics=['/tf']))
    assert bag_scan_times([path], '/tf') == expected
    assert bag_scan_times([path, path], '/tf') == sorted(expected + expected)
    assert bag_scan_times([path], '/no/such/topic') == []


def test_a_report_waits_for_the_slam_scan_after_it():
    scans = ten_hz(50)
    ls = Lockstep({}, lead_s=1.0, scan_times=scans)
    assert ls.slam_pending(scans[10] + 5)          # the scan after it (11) not processed
    ls.processed(11, 0.0)
    assert ls.slam_pending(scans[10] + 5)          # scans 0..10 processed: 11 still to come
    ls.processed(12, 0.0)
    assert not ls.slam_pending(scans[10] + 5)
    assert not ls.slam_pending(scans[49] + 5)      # after the last scan: nothing to come
    assert not Lockstep({}, lead_s=1.0).slam_pending(scans[0])   # no SLAM in it
