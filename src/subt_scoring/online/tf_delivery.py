"""Did the bag's TF reach the scoring node? Playback faster than the graph can carry.

`rosbag play -r 200` puts TF on the wire faster than a loaded machine's nodes take it:
the stream to the scoring node falls behind the clock (a backlog in the publishers'
queues and the sockets), and where a queue overflows, samples are dropped. Without a
word, the reports after the loss became `no_transform` ("extrapolation 16.38 s into the
future") as if the bag had no TF there.

`TfDelivery` knows, when the node is told which bag plays (`~bag`), every TF sample the
bag holds after the strip rule (read with the offline reader into a `TfGaps`), and
compares it with what the node's listener received:

- `ended()`: the run is over only once the player has gone AND TF has stopped coming
  (no new sample for `quiet_s` wall seconds: the bag's, or a SLAM's lagging it); TF
  still arriving after the player has gone is a backlog, waited for (at most
  `max_backlog_s`);
- `report()`: `tf_dropped` (true when samples of the bag never arrived; null when the
  bag is not known), and `tf_delivery`: the playback rate, the bag's and the received
  sample counts, what is missing per link (with the last stamp received and the bag's
  last), the backlog in wall seconds, and a hint (lower the rate) when something was
  lost or late.

`recording_line()` holds a `record:=` bag to the same test: every TF sample the node
took must be in the recording, or rescoring it (`--slam-bag`) cannot reproduce the
run. The node writes the recording itself from what its listener took
(`recording.Recording`), so the test is the proof that it did: it never fails unless
the recording's writer is broken (a `rosbag record` beside the node fell behind on a
loaded machine at a high rate and failed it).

Plain Python, no ROS: the node feeds it times and its listener's `TfGaps`.
"""

from typing import Dict, Optional

import numpy as np

from ..formats import format_stamp
from ..core.tf_gaps import TfGaps


def expected_samples(schedule) -> Dict[str, tuple]:
    """{child: (parent, sorted unique stamps)} of a lockstep schedule ({child: (parent,
    stamps_ns, record_ns)}, `lockstep.in_window` of what the player plays)."""
    return {child: (parent, np.unique(np.asarray(stamps, dtype=np.int64)).tolist())
            for child, (parent, stamps, _records) in schedule.items() if len(stamps)}


class TfDelivery:
    """`expected`: the samples the node should receive, a TfGaps of the bag's TF or the
    {child: (parent, stamps)} of `expected_samples`; None when the bag is not known."""

    def __init__(self, expected, rate=None, quiet_s=2.0, max_backlog_s=60.0):
        if isinstance(expected, TfGaps):
            expected = expected.samples()
        self.expected = expected
        self.rate = rate
        self.quiet_s = float(quiet_s)
        self.max_backlog_s = float(max_backlog_s)
        self.player_gone_wall: Optional[float] = None
        self.backlog_noted = False
        self.gave_up = False

    @property
    def known(self):
        return self.expected is not None

    def bag_samples(self):
        return None if self.expected is None else sum(len(s) for _, s in self.expected.values())

    def ended(self, player_gone_wall, last_new_wall, wall_now):
        """True once the player has gone (`player_gone_wall`, None while it plays) and TF
        has stopped arriving; also sets `backlog` (TF still coming after the player)."""
        self.player_gone_wall = player_gone_wall
        if player_gone_wall is None or wall_now - player_gone_wall <= self.quiet_s:
            return False
        # (every sample of the bag may have arrived while a SLAM's TF, lagging, still
        # comes: only TF that has stopped ends the run)
        last = max(player_gone_wall, last_new_wall or 0.0)
        if wall_now - last > self.quiet_s:
            return True
        if wall_now - player_gone_wall > self.max_backlog_s:
            self.gave_up = True
            return True
        return False

    def backlog_s(self, last_new_wall):
        """Wall seconds TF kept arriving after the player had gone (0: none)."""
        if self.player_gone_wall is None or last_new_wall is None:
            return 0.0
        return max(0.0, last_new_wall - self.player_gone_wall)

    def missing(self, received: TfGaps) -> Dict[str, dict]:
        """{"parent -> child": {missing, of, last_received, last_in_bag}} of every link of
        the bag some of whose samples never arrived (empty when nothing was lost)."""
        out = {}
        got = received.samples()
        for child, (parent, stamps) in sorted(self.expected.items()):
            have = np.asarray(got.get(child, (None, []))[1], dtype=np.int64)
            want = np.asarray(stamps, dtype=np.int64)
            lost = np.setdiff1d(want, have, assume_unique=True)
            if lost.size:
                out['%s -> %s' % (parent, child)] = {
                    'missing': int(lost.size), 'of': int(want.size),
                    'first_missing': format_stamp(int(lost[0])),
                    'last_received': format_stamp(int(have.max())) if have.size else None,
                    'last_in_bag': format_stamp(int(want.max()))}
        return out

    def report(self, received: TfGaps, last_new_wall):
        """(`tf_dropped`, `tf_delivery` block, the line to log or None)."""
        backlog = self.backlog_s(last_new_wall)
        rate = '%gx' % self.rate if self.rate else 'this rate'
        block = {'rate': self.rate, 'bag_samples': self.bag_samples(),
                 'received': sample_count(received),
                 'missing': None, 'backlog_s': round(backlog, 3), 'hint': None}
        line = None
        if self.expected is None:
            dropped = None
        else:
            missing = self.missing(received)
            block['missing'] = missing
            dropped = bool(missing)
            if dropped:
                lost, worst = losses(missing)
                block['hint'] = (
                    'playback at %s is faster than this machine carries TF: lower rate:= '
                    '(or score the bag offline, subt_score score, which reads every sample)' % rate)
                line = ('TF dropped: %d of the bag\'s %d TF samples never reached scoring_node '
                        '(%s: %d of %d missing from t=%s, last received t=%s, the bag\'s last '
                        't=%s)%s; a report where TF was lost is no_transform (a TF gap) or '
                        'placed across the hole: %s'
                        % (lost, block['bag_samples'], worst[0], worst[1]['missing'],
                           worst[1]['of'], worst[1]['first_missing'], worst[1]['last_received'],
                           worst[1]['last_in_bag'],
                           ' after waiting %.0f s for the backlog' % backlog if self.gave_up
                           else '', block['hint']))
        if line is None and backlog > 0.0:
            block['hint'] = ('TF arrived up to %.1f s after the player ended (waited for): '
                             'playback at %s is near what this machine carries' % (backlog, rate))
        return dropped, block, line


def sample_count(gaps: TfGaps):
    """How many dynamic TF samples `gaps` holds."""
    return sum(len(stamps) for _, stamps in gaps.samples().values())


def losses(missing: Dict[str, dict]):
    """(samples lost in all, (link, its entry) of the link that lost most) of `missing`."""
    return (sum(m['missing'] for m in missing.values()),
            max(missing.items(), key=lambda kv: kv[1]['missing']))


def recording_line(received: TfGaps, recorded: TfGaps, path, rate=None) -> Optional[str]:
    """The line to log when the recording `path` lacks TF samples the node took
    (None when it holds them all)."""
    missing = TfDelivery(received).missing(recorded)
    if not missing:
        return None
    lost, (worst, m) = losses(missing)
    return ('the recording %s lacks %d of the %d TF samples scoring_node took (%s: %d of '
            '%d, first at t=%s) at %s, so rescoring it with --slam-bag will not reproduce '
            'these results: scoring_node\'s own recording lost them (a fault of the '
            'package, not of the load: please report it with this line)'
            % (path, lost, sample_count(received), worst, m['missing'], m['of'],
               m['first_missing'], '%gx' % rate if rate else 'this rate'))
