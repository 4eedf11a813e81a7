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

One wait cannot end by itself. rosbag's clock catches up with the wall clock in one
step after its process was descheduled (at 500x, 70 ms off the CPU moved it 35 s of
bag), and it then holds before publishing the messages it skipped over, waiting for a
progress only they can bring (measured: a hold of 2 s, then those messages in one
burst). `check_held` lets the player go: held while no sample has come for `quiet_s`
wall seconds (so the player has nothing more in flight), or for `give_up_s` in all (a
sample that will never come: `rosbag play -s` skipped it), the player is let past
every sample (and scan) recorded up to its clock (`released` counts the times). The burst that
follows is what score.launch's `--queue` (10,000 messages a subscriber) is for. A sample
let past that still arrives is taken as usual; one that never does is what
`tf_delivery` reports missing.

Plain Python and numpy, no ROS: the node feeds it samples, its clock and wall time.
"""

import bisect
import threading
from typing import Dict, Optional, Tuple

import numpy as np

#: a progress stamp that never holds the player (rosbag reads the header's seconds as an
#: int32)
NEVER_HOLD_NS = (2 ** 31 - 1) * 1000000000
DEFAULT_LEAD_S = 10.0
DEFAULT_LEAD_MESSAGES = 1000
DEFAULT_GIVE_UP_S = 2.0
DEFAULT_QUIET_S = 0.2


class _Link:
    """One transform's samples in playback order, and how far they have been received."""
    __slots__ = ('stamps', 'records', 'sorted_stamps', 'by_stamp', 'got', 'next')

    def __init__(self, stamps, records):
        order = np.argsort(records, kind='stable')
        stamps = stamps[order]
        self.stamps = stamps.tolist()
        self.records = records[order].tolist()
        self.by_stamp = np.argsort(stamps, kind='stable')
        self.sorted_stamps = stamps[self.by_stamp]
        self.got = bytearray(len(self.stamps))
        self.next = 0               # the first sample (playback order) not yet received

    def mark(self, stamp_ns):
        i = self.next
        if i < len(self.stamps) and self.stamps[i] == stamp_ns:
            self.got[i] = 1         # (the usual case: samples come in playback order)
        else:
            k = int(np.searchsorted(self.sorted_stamps, stamp_ns))
            if k == len(self.stamps) or self.sorted_stamps[k] != stamp_ns:
                return              # not one of the bag's (a SLAM's, a repeat's)
            self.got[int(self.by_stamp[k])] = 1
        self.advance()

    def advance(self):
        n, got = len(self.stamps), self.got
        while self.next < n and got[self.next]:
            self.next += 1

    def release(self, clock_ns):
        """Let the player past every sample recorded up to `clock_ns`."""
        n = len(self.stamps)
        while self.next < n and self.records[self.next] <= clock_ns:
            self.next += 1
        self.advance()


class Lockstep:
    """The `~progress` stamp of a played bag's TF: `schedule` is {child: (parent,
    stamps_ns, record_ns)} (`tf_source.BagTf.schedule`, after tf_filter's strip rule),
    `lead_s` the player's `--rate-control-max-delay` (bag seconds)."""

    def __init__(self, schedule: Dict[str, Tuple[str, np.ndarray, np.ndarray]],
                 lead_s=DEFAULT_LEAD_S, lead_messages=DEFAULT_LEAD_MESSAGES,
                 give_up_s=DEFAULT_GIVE_UP_S, quiet_s=DEFAULT_QUIET_S, scan_times=None):
        self.lead_s = float(lead_s)
        self.lead_ns = int(round(self.lead_s * 1e9))
        self.lead_messages = int(lead_messages)
        self.give_up_s = float(give_up_s)
        self.quiet_s = float(quiet_s)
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
        self._processed = 0
        self._scan_floor = 0
        self._lock = threading.Lock()
        self.released = 0           # times the player was let past samples not received
        self._held_since: Optional[float] = None
        # the clock's first and latest moves seen (clock ns, wall s): the rate played
        self._first_move: Optional[Tuple[int, float]] = None
        self._last_move: Optional[Tuple[int, float]] = None
        self._last_clock: Optional[Tuple[int, float]] = None
        self._last_sample_wall: Optional[float] = None

    def processed(self, count, wall_now):
        """The SLAM has processed `count` scans of its input (its latched count)."""
        with self._lock:
            if count != self._processed:
                self._processed = int(count)
                self._last_sample_wall = wall_now

    def received(self, samples, wall_now):
        """Note samples the node took at wall time `wall_now`: (child, stamp_ns) of
        dynamic transforms."""
        with self._lock:
            self._last_sample_wall = wall_now
            for child, stamp_ns in samples:
                link = self._links.get(child)
                if link is not None:
                    link.mark(stamp_ns)

    def progress_ns(self):
        """The stamp to publish: the player may run `lead_s` past it."""
        with self._lock:
            return self._progress_ns()

    def _progress_ns(self):
        bounds = []
        first = min((link.records[link.next] for link in self._links.values()
                     if link.next < len(link.records)), default=None)
        if first is not None:
            bounds.append(first - 1)
            j = int(np.searchsorted(self._messages, first)) + self.lead_messages
            if j < len(self._messages):
                bounds.append(int(self._messages[j]) - self.lead_ns)
        if self._scans is not None:
            k = max(self._processed, self._scan_floor)
            if k < len(self._scans):
                bounds.append(self._scans[k] - 1)
        return min(bounds) if bounds else NEVER_HOLD_NS

    def check_held(self, clock_ns, wall_now):
        """Called now and then with the node's clock (the player's /clock, ns) and wall
        time: True when the player, held by samples that do not come (none for
        `quiet_s`, or `give_up_s` in all), was just let past them (publish the progress
        again)."""
        with self._lock:
            held = clock_ns - self._progress_ns() > self.lead_ns
            if self._last_clock is not None and clock_ns > self._last_clock[0]:
                if self._first_move is None:
                    self._first_move = self._last_clock     # (it stood there until then)
                self._last_move = (clock_ns, wall_now)
            self._last_clock = (clock_ns, wall_now)
            if not held:
                self._held_since = None
                return False
            if self._held_since is None:
                self._held_since = wall_now
                return False
            quiet_since = max(self._held_since, self._last_sample_wall or self._held_since)
            if (wall_now - quiet_since < self.quiet_s
                    and wall_now - self._held_since < self.give_up_s):
                return False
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
            return {'lead_s': self.lead_s, 'lead_messages': self.lead_messages,
                    'played_rate': None if rate is None else round(rate, 2),
                    'released': self.released}
