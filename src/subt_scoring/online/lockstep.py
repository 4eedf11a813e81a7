"""Playback in lockstep with the scoring node: rosbag play waits for it instead of dropping TF.

`rosbag play` does not wait for its subscribers: each has an outgoing queue (`--queue`,
100 messages), and when a subscriber falls behind, the oldest message is dropped. At 50x
beside two CPU hogs, 162 of the sample run's 12,016 TF samples never reached tf_filter
and the nodes after it; the aligner's fit moved by a centimetre and a report by 7 cm
(measured 2026-12-20). The numbers depended on the machine keeping up.

rosbag play can wait: with `--rate-control-topic TOPIC --rate-control-max-delay D`,
before each message it holds its clock while the clock is more than D past the header
stamp last received on TOPIC (in bag time). The scoring node publishes that stamp
(`~progress`) from what its TF listener has taken, and `Lockstep` computes it from the
bag's own TF, read offline with every sample's record time (`tf_source.BagTf.schedule`):

- the record time of the oldest sample the player has to have published that the
  node has not yet received, less 1 ns: the player may run `lead_s` (D) past it, no
  further;
- and never more than `lead_messages` of the bag's TF messages past it (a bag with
  1 kHz TF would otherwise put 10 s of it, 10,000 messages, into the player's queue);
- everything received: a stamp that never holds the player (`NEVER_HOLD_NS`).

A SLAM joins the lockstep when it says how many scans it has processed (the package's
LiDAR adapters' latched `~processed`; `processed(count)`): with `scan_times`, the record
times of its input topic's messages in the bag, the stamp is also never past the record
time of the first scan it has not processed, less 1 ns. Playback then waits for the SLAM
too, and a SLAM never lags the bag by more than the lead, whatever the machine.

So the player's lead over the slowest link, bag to tf_filter to this node, is bounded
well inside the queues, and no TF is dropped however slow the machine; playback just
takes longer. Why 10 s: a held player looks again only every 0.1 s of wall time, so a
lead shorter than what the node takes in 0.1 s leaves the node idle while the player
sleeps (`sr_B_loop` at 300x played at 50x with a 5 s lead, 84x with 10 s; rosbag play
alone, which lost TF there, gets through it at about 90x).

A SLAM that only publishes its output (a user's: no count) joins through the stamp of
what it last published (its TF out of the map frame, or an odometry topic's header stamp;
`processed_stamp(stamp_ns)`): every scan recorded up to that stamp has been processed,
since a scan is recorded after it is stamped. Counted from record times, the bound is at
most the recording latency short, on the safe side.

What it waits for has always been published: rosbag play holds before publishing a
message only while its clock is more than the lead past the stamp, and its clock never
runs past the next message it publishes. So a held player waits for what is on its way
through the graph (tf_filter, the SLAM's queue), and waiting is right however slow the
machine; letting it go early (the rule this module had: after 0.2 s without a sample)
let a SLAM that took longer than that per scan fall a minute behind the bag on a slow
machine, and its last reports came after the checker had given up. The player is let go
(`check_held`, `released` counts the times) only past what cannot come any more:

- a sample of a transform some later sample of which has arrived (a connection keeps
  its order: the sample was lost, or the player was started past it, `rosbag play -s`),
  at once;
- everything recorded up to its clock, once nothing at all (no TF sample, no count or
  output from the SLAM) has come while it was held for `give_up_s` wall seconds, or for
  `GIVE_UP_FACTOR` times the longest quiet stretch the run has had between two arrivals
  when that is longer (`silence_s`): a sample that will never come and was not followed
  by another of its transform, or a SLAM that has stopped (its hang is logged by the
  node; `slam_silent`). A machine slow enough to leave the graph quiet for seconds
  between two arrivals that did come has shown it: the wait grows with it, so how long
  a working run may be quiet is measured on the run, not assumed.

A sample let past that still arrives is taken as usual; one that never does is what
`tf_delivery` reports missing. `played_window` and `in_window` restrict what is waited
for (and expected) to what `rosbag play -s/-u` plays.

Plain Python and numpy, no ROS: the node feeds it samples, its clock and wall time.
"""

import bisect
import threading
from typing import Dict, Optional, Tuple

import numpy as np

from ..core.patience import Patience

#: a progress stamp that never holds the player (rosbag reads the header's seconds as an
#: int32)
NEVER_HOLD_NS = (2 ** 31 - 1) * 1000000000
DEFAULT_LEAD_S = 10.0
DEFAULT_LEAD_MESSAGES = 1000
#: wall seconds of complete silence (no TF, nothing from the SLAM) while held before the
#: player is let past what it waits for: far longer than any step of a working run takes
DEFAULT_GIVE_UP_S = 10.0
#: the silence that lets a held player go is at least this many times the longest quiet
#: stretch between two arrivals seen in the run (`core.patience.Patience`)
GIVE_UP_FACTOR = 5.0


class _Link:
    """One transform's samples in playback order, and how far they have been received."""
    __slots__ = ('stamps', 'records', 'sorted_stamps', 'by_stamp', 'got', 'next', 'latest')

    def __init__(self, stamps, records):
        order = np.argsort(records, kind='stable')
        stamps = stamps[order]
        self.stamps = stamps.tolist()
        self.records = records[order].tolist()
        self.by_stamp = np.argsort(stamps, kind='stable')
        self.sorted_stamps = stamps[self.by_stamp]
        self.got = bytearray(len(self.stamps))
        self.next = 0               # the first sample (playback order) not yet received
        self.latest = -1            # the latest (playback order) received

    def mark(self, stamp_ns):
        i = self.next
        if not (i < len(self.stamps) and self.stamps[i] == stamp_ns):
            k = int(np.searchsorted(self.sorted_stamps, stamp_ns))
            if k == len(self.stamps) or self.sorted_stamps[k] != stamp_ns:
                return              # not one of the bag's (a SLAM's, a repeat's)
            i = int(self.by_stamp[k])
            # (a stamp the bag holds twice: the first of them not yet received)
            while (self.got[i] and k + 1 < len(self.stamps)
                   and self.sorted_stamps[k + 1] == stamp_ns):
                k += 1
                i = int(self.by_stamp[k])
        self.got[i] = 1             # (the usual case: samples come in playback order)
        self.latest = max(self.latest, i)
        self.advance()

    def advance(self):
        n, got = len(self.stamps), self.got
        while self.next < n and got[self.next]:
            self.next += 1

    def release_lost(self):
        """Let the player past the samples before the latest received: they cannot come
        any more (their connection keeps its order). True when that moved anything."""
        if self.next >= self.latest:
            return False
        self.next = self.latest
        self.advance()
        return True

    def release(self, clock_ns):
        """Let the player past every sample recorded up to `clock_ns`."""
        n = len(self.stamps)
        while self.next < n and self.records[self.next] <= clock_ns:
            self.next += 1
        self.advance()


def in_window(schedule: Dict[str, Tuple[str, np.ndarray, np.ndarray]], start_ns=None,
              end_ns=None):
    """`schedule` ({child: (parent, stamps_ns, record_ns)}) with only the samples recorded
    in [start_ns, end_ns] (None: unbounded), what `rosbag play -s/-u` publishes."""
    out = {}
    for child, (parent, stamps, records) in schedule.items():
        stamps = np.asarray(stamps, dtype=np.int64)
        records = np.asarray(records, dtype=np.int64)
        keep = np.ones(len(records), dtype=bool)
        if start_ns is not None:
            keep &= records >= start_ns
        if end_ns is not None:
            keep &= records <= end_ns
        out[child] = (parent, stamps[keep], records[keep])
    return out


def played_window(play_args, bag_start_ns):
    """(start_ns, end_ns or None, loops) of what `rosbag play` with the extra arguments
    `play_args` (a string or a list: `-s/--start SEC`, `-u/--duration SEC`, `-l/--loop`)
    publishes of bags starting at `bag_start_ns` (the earliest message of any topic):
    rosbag plays the messages recorded in [start + s, start + s + u]. Raises ValueError
    for a value that is not a number."""
    args = play_args.split() if isinstance(play_args, str) else list(play_args or [])
    start_s, duration_s, loops = 0.0, None, False
    i = 0
    while i < len(args):
        a = args[i]
        value = None
        for short, long_ in (('-s', '--start'), ('-u', '--duration')):
            if a in (short, long_):
                if i + 1 >= len(args):
                    raise ValueError('%s needs a number of seconds' % a)
                value, i = (short, args[i + 1]), i + 1
            elif a.startswith(long_ + '='):
                value = (short, a[len(long_) + 1:])
            elif a.startswith(short) and len(a) > 2 and not a.startswith('--'):
                value = (short, a[2:])
        if value is not None:
            try:
                seconds = float(value[1])
            except ValueError:
                raise ValueError('%s: %r is not a number of seconds' % (a, value[1])) from None
            if value[0] == '-s':
                start_s = seconds
            else:
                duration_s = seconds
        elif a in ('-l', '--loop'):
            loops = True
        i += 1
    start_ns = int(bag_start_ns) + int(round(start_s * 1e9))
    end_ns = None if duration_s is None else start_ns + int(round(duration_s * 1e9))
    return start_ns, end_ns, loops


class Lockstep:
    """The `~progress` stamp of a played bag's TF: `schedule` is {child: (parent,
    stamps_ns, record_ns)} (`tf_source.BagTf.schedule`, after tf_filter's strip rule,
    `in_window` of what plays), `lead_s` the player's `--rate-control-max-delay` (bag
    seconds); `scan_times`: the record times of the SLAM's input scans, when a SLAM is in
    the lockstep (it then says `processed(count)` or `processed_stamp(stamp_ns)`)."""

    def __init__(self, schedule: Dict[str, Tuple[str, np.ndarray, np.ndarray]],
                 lead_s=DEFAULT_LEAD_S, lead_messages=DEFAULT_LEAD_MESSAGES,
                 give_up_s=DEFAULT_GIVE_UP_S, scan_times=None, slam_tf=False):
        self.lead_s = float(lead_s)
        self.lead_ns = int(round(self.lead_s * 1e9))
        self.lead_messages = int(lead_messages)
        self.give_up_s = float(give_up_s)
        self._links = {}
        records = []
        for child, (_parent, stamps, recs) in schedule.items():
            stamps = np.asarray(stamps, dtype=np.int64)
            recs = np.asarray(recs, dtype=np.int64)
            if len(stamps):
                self._links[child.lstrip('/')] = _Link(stamps, recs)
                records.append(recs)
        # the record times of the bag's TF messages (samples of one message share one)
        self._messages = np.unique(np.concatenate(records)) if records else \
            np.zeros(0, dtype=np.int64)
        # the SLAM's input (None: not in the lockstep): its scans' record times, the count
        # it has processed, and the first scan the player was let past without it
        self._scans = None if scan_times is None else [int(t) for t in scan_times]
        # slam_tf: the SLAM says what it processed with its TF only (a user's SLAM): a
        # dynamic sample of a transform the bag does not have is its output
        self._slam_tf = bool(slam_tf) and self._scans is not None
        self._processed = 0
        self._scan_floor = 0
        self._lock = threading.Lock()
        self.released = 0           # times the player was let past samples not received
        self.slam_silent = 0        # of those, times a SLAM that had stopped held it
        self._held_since: Optional[float] = None
        # the largest lead seen of the clock over the first scan the SLAM had not
        # processed (bag ns; None: no SLAM in the lockstep or never ahead)
        self.max_slam_lead_ns: Optional[int] = None
        # the clock's first and latest moves seen (clock ns, wall s): the rate played
        self._first_move: Optional[Tuple[int, float]] = None
        self._last_move: Optional[Tuple[int, float]] = None
        self._last_clock: Optional[Tuple[int, float]] = None
        # the wall time of the latest arrival (TF, the SLAM's count or output) is
        # _patience.last
        self._patience = Patience(self.give_up_s, GIVE_UP_FACTOR)

    @property
    def has_slam(self):
        return self._scans is not None

    def processed(self, count, wall_now):
        """The SLAM has processed `count` scans of its input (its latched count)."""
        with self._lock:
            if count != self._processed:
                self._processed = int(count)
                self._arrived(wall_now)

    @property
    def processed_count(self):
        """The scans the SLAM is known to have processed (its count, or those recorded up
        to its latest output)."""
        return self._processed

    def processed_stamp(self, stamp_ns, wall_now):
        """The SLAM has published output stamped `stamp_ns` (its TF, its odometry): every
        scan recorded up to then is processed (a scan is recorded after its stamp)."""
        with self._lock:
            self._processed_stamp(stamp_ns, wall_now)

    def _processed_stamp(self, stamp_ns, wall_now):
        if self._scans is None:
            return
        count = bisect.bisect_right(self._scans, int(stamp_ns))
        if count > self._processed:
            self._processed = count
            self._arrived(wall_now)

    def _arrived(self, wall_now):
        self._patience.arrived(wall_now)

    @property
    def silence_s(self):
        """The wall seconds of silence while held that let the player go: `give_up_s`, or
        `GIVE_UP_FACTOR` times the longest quiet stretch seen between two arrivals."""
        return self._patience.silence_s

    def slam_pending(self, stamp_ns):
        """True while the SLAM has still to process the first scan recorded after
        `stamp_ns` (its output there, which a report at that stamp needs, is still to
        come), unless the player was let past it (a SLAM that stopped)."""
        if self._scans is None:
            return False
        k = bisect.bisect_right(self._scans, int(stamp_ns))
        with self._lock:
            return k < len(self._scans) and self._processed <= k and self._scan_floor <= k

    def received(self, samples, wall_now):
        """Note samples the node took at wall time `wall_now`: (child, stamp_ns) of
        dynamic transforms."""
        with self._lock:
            self._arrived(wall_now)
            for child, stamp_ns in samples:
                link = self._links.get(child)
                if link is not None:
                    link.mark(stamp_ns)
                elif self._slam_tf:
                    self._processed_stamp(stamp_ns, wall_now)

    def progress_ns(self):
        """The stamp to publish: the player may run `lead_s` past it."""
        with self._lock:
            return self._progress_ns()

    def _slam_bound(self):
        if self._scans is None:
            return None
        k = max(self._processed, self._scan_floor)
        return self._scans[k] if k < len(self._scans) else None

    def _progress_ns(self):
        bounds = []
        first = min((link.records[link.next] for link in self._links.values()
                     if link.next < len(link.records)), default=None)
        if first is not None:
            bounds.append(first - 1)
            j = int(np.searchsorted(self._messages, first)) + self.lead_messages
            if j < len(self._messages):
                bounds.append(int(self._messages[j]) - self.lead_ns)
        scan = self._slam_bound()
        if scan is not None:
            bounds.append(scan - 1)
        return min(bounds) if bounds else NEVER_HOLD_NS

    def check_held(self, clock_ns, wall_now):
        """Called now and then with the node's clock (the player's /clock, ns) and wall
        time: True when the player was just let past what it waited for and cannot come
        (publish the progress again)."""
        with self._lock:
            if self._last_clock is not None and clock_ns > self._last_clock[0]:
                if self._first_move is None:
                    self._first_move = self._last_clock     # (it stood there until then)
                self._last_move = (clock_ns, wall_now)
            self._last_clock = (clock_ns, wall_now)
            scan = self._slam_bound()
            if scan is not None and clock_ns > scan:
                lead = clock_ns - scan
                if self.max_slam_lead_ns is None or lead > self.max_slam_lead_ns:
                    self.max_slam_lead_ns = lead
            held = clock_ns - self._progress_ns() > self.lead_ns
            if not held:
                self._held_since = None
                return False
            # samples some later sample of whose transform came: lost, let past at once
            lost = [link.release_lost() for link in self._links.values()]
            if any(lost):
                self.released += 1
                return True
            if self._held_since is None:
                self._held_since = wall_now
                return False
            quiet_since = max(self._held_since, self._patience.last or self._held_since)
            if not self._patience.exhausted(quiet_since, wall_now):
                return False
            # nothing at all for silence_s while held: what it waits for will not come
            if scan is not None and self._progress_ns() == scan - 1:
                self.slam_silent += 1
            for link in self._links.values():
                link.release(clock_ns)
            if self._scans is not None:
                self._scan_floor = max(self._scan_floor,
                                       bisect.bisect_right(self._scans, clock_ns))
            self.released += 1
            self._held_since = None
            return True

    def played_rate(self):
        """Bag seconds per wall second from the first to the last move of the clock seen
        (what playback achieved: below the rate asked when the player was held; None
        before the clock has moved twice)."""
        with self._lock:
            if self._first_move is None or self._last_move[1] <= self._first_move[1]:
                return None
            return ((self._last_move[0] - self._first_move[0]) / 1e9
                    / (self._last_move[1] - self._first_move[1]))

    def summary(self):
        """The results' `tf_delivery.lockstep` block."""
        rate = self.played_rate()
        with self._lock:
            out = {'lead_s': self.lead_s, 'lead_messages': self.lead_messages,
                   'played_rate': None if rate is None else round(rate, 2),
                   'released': self.released}
            if self._scans is not None:
                out['slam_silent'] = self.slam_silent
                out['max_slam_lead_s'] = (None if self.max_slam_lead_ns is None
                                          else round(self.max_slam_lead_ns / 1e9, 3))
            return out
