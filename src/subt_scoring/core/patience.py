"""How long a node waits in silence before it takes what it waits for as never coming.

A held player's TF (online.lockstep), a report's or a fiducial's chain (core.session,
frame_aligner in C++), a map message's TF (map_scoring), a tag sighting's and a click's
(coding_node): each gives up on TF that has not come only after a silence, and a fixed
wall-clock silence is a verdict on the machine's speed: a SLAM starved for longer than
it on a loaded machine loses a report it would have made. `Patience` waits a floor, or
`factor` times the longest quiet stretch the run has had between two arrivals that did
come, whichever is longer: the run measures how quiet a working run can be here.

Plain Python, no ROS.
"""

from typing import Optional


class Patience:
    """The wall seconds of silence after which something awaited is taken as never coming:
    `floor_s`, or `factor` times the longest gap seen between two `arrived` calls when that
    is longer. A machine that has been quiet for 9 s between two samples that came has
    shown that 10 s of quiet there says nothing; the wait grows with what the run showed."""
    __slots__ = ('floor_s', 'factor', 'last', 'longest')

    def __init__(self, floor_s, factor=5.0):
        self.floor_s = float(floor_s)
        self.factor = float(factor)
        self.last: Optional[float] = None       # wall time of the latest arrival
        self.longest = 0.0                      # the longest gap between two arrivals

    def arrived(self, wall_now):
        if self.last is not None:
            self.longest = max(self.longest, wall_now - self.last)
        self.last = wall_now

    def restart(self, wall_now):
        """A new wait begins: the time until the next arrival is a gap, the time before
        it is not (a stretch with nothing awaited says nothing about the machine)."""
        self.last = wall_now

    @property
    def silence_s(self):
        return max(self.floor_s, self.factor * self.longest)

    def exhausted(self, quiet_since, wall_now):
        """True once `quiet_since` (wall s) is `silence_s` or more ago."""
        return wall_now - quiet_since >= self.silence_s


def wait_while_advancing(attempt, latest, stamp, patience: Patience, wall, sleep,
                         shutdown=lambda: False, period=0.02):
    """`attempt()` (a value, or None while what it needs has not come) retried while the
    chain it needs advances: `latest()` is the newest stamp the chain has (or None), and
    the wait ends with None once that is at or past `stamp` (it will not come now) or the
    chain has been quiet for `patience.silence_s` wall seconds. Each advance is an arrival
    for `patience`. `wall`, `sleep` and `shutdown` are the caller's clock (a fake one in
    tests). Used where a node blocks on TF at a stamp (a click, a LiDAR scan)."""
    now = wall()
    patience.restart(now)
    quiet_since, chain = now, latest()
    while not shutdown():
        seen = latest()   # (before the attempt: TF that comes in between is not missed)
        value = attempt()
        if value is not None:
            return value
        now = wall()
        if seen != chain:
            chain, quiet_since = seen, now
            patience.arrived(now)
        if (chain is not None and chain >= stamp) or patience.exhausted(quiet_since, now):
            return None
        sleep(period)
    return None
