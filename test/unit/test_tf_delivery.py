"""Lost and late TF at fast playback (subt_scoring.online.tf_delivery), without a master.

The node's side is fed by hand here: what the bag holds (a TfGaps as the offline
reader makes it) and what "arrived" (another TfGaps), with wall times.
"""

from subt_scoring.online.tf_delivery import TfDelivery
from subt_scoring.core.tf_gaps import TfGaps

S = 1000000000
T0 = 1566248111 * S


def gaps(stamps_by_link):
    g = TfGaps()
    for (parent, child), stamps in stamps_by_link.items():
        g.add_many(parent, child, stamps)
    g.add('chinook/base', 'cam', 0, static=True)
    return g


BAG = {('chinook/odom', 'chinook/base'): [T0 + k * S // 50 for k in range(500)],
       ('map', 'chinook/odom'): [T0 + k * S // 10 for k in range(100)]}


def test_nothing_lost():
    d = TfDelivery(gaps(BAG), rate=50.0)
    received = gaps(BAG)
    dropped, block, line = d.report(received, None)
    assert dropped is False and line is None
    assert block['missing'] == {} and block['bag_samples'] == 600 and block['received'] == 600
    assert block['hint'] is None and block['rate'] == 50.0


def test_samples_lost_in_the_middle_and_at_the_end():
    odom = BAG[('chinook/odom', 'chinook/base')]
    got = dict(BAG)
    got[('chinook/odom', 'chinook/base')] = odom[:100] + odom[150:400]  # 50 + 100 lost
    d = TfDelivery(gaps(BAG), rate=200.0)
    received = gaps(got)
    dropped, block, line = d.report(received, None)
    assert dropped is True
    m = block['missing']['chinook/odom -> chinook/base']
    assert (m['missing'], m['of']) == (150, 500)
    assert m['first_missing'] == '1566248113.000000'          # sample 100: 2 s in
    assert m['last_received'] == '1566248118.980000' and m['last_in_bag'] == '1566248120.980000'
    assert list(block['missing']) == ['chinook/odom -> chinook/base']
    assert 'lower rate:=' in block['hint'] and '200x' in block['hint']
    assert line.startswith('TF dropped: 150 of the bag\'s 600 TF samples never reached') and \
        '\n' not in line


def test_the_run_ends_once_the_player_has_gone_and_tf_has_stopped():
    d = TfDelivery(gaps(BAG), rate=200.0, quiet_s=2.0, max_backlog_s=60.0)
    assert not d.ended(None, 100.0, 101.0)          # the player plays
    assert not d.ended(100.0, 100.5, 101.0)         # gone, just now
    assert not d.ended(100.0, 103.0, 104.0)         # TF still arriving: a backlog (the
    assert d.backlog_s(103.0) == 3.0                # bag's, or a lagging SLAM's)
    assert d.ended(100.0, 103.0, 105.5)             # quiet for 2 s: over
    assert not d.gave_up
    assert d.ended(100.0, 159.9, 160.5) and d.gave_up  # the backlog wait is up


def test_unknown_bag_reports_null_and_still_waits_for_a_backlog():
    d = TfDelivery(None, rate=None)
    received = gaps(BAG)
    assert not d.ended(100.0, 102.5, 103.0)
    assert d.ended(100.0, 102.5, 104.6)
    dropped, block, line = d.report(received, 102.5)
    assert dropped is None and line is None and block['missing'] is None
    assert block['backlog_s'] == 2.5 and 'waited for' in block['hint']


def test_a_recording_that_lacks_received_tf_is_said_in_one_line():
    """record:=: every TF sample scoring_node took must be in the recording it wrote;
    one line names how many are not, the link that lost most, and where its loss starts."""
    from subt_scoring.online.tf_delivery import recording_line
    received, recorded = TfGaps(), TfGaps()
    odom = [k * 10000000 for k in range(1, 101)]            # 100 Hz for 1 s
    slam = [k * 100000000 for k in range(1, 11)]            # 10 Hz
    received.add_many('chinook/odom', 'chinook/base', odom)
    received.add_many('map', 'chinook/odom', slam)
    received.add('darpa', 'map', 0, static=True)
    recorded.add_many('chinook/odom', 'chinook/base', odom + [2000000000])  # more is fine
    recorded.add_many('map', 'chinook/odom', slam)
    assert recording_line(received, recorded, '/r/run.bag', 25.0) is None
    lossy = TfGaps()
    lossy.add_many('chinook/odom', 'chinook/base', odom[:40] + odom[45:])
    lossy.add_many('map', 'chinook/odom', slam[:5] + slam[7:])
    line = recording_line(received, lossy, '/r/run.bag', 25.0)
    assert line.startswith('the recording /r/run.bag lacks 7 of the 110 TF samples scoring_node took')
    assert '(chinook/odom -> chinook/base: 5 of 100, first at t=0.410000)' in line
    assert 'at 25x' in line and '--slam-bag' in line
