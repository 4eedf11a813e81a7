"""core.patience: the silence after which TF at a stamp is taken as never coming, and the
blocking wait a click (coding_node) and a LiDAR scan (lidar_odometry.py) make for it,
driven by a fake clock: a chain that keeps advancing is waited for however long it takes,
one that stops is given up after the floor (or five times its longest quiet stretch), one
already past the stamp at once."""

from subt_scoring.core.patience import Patience, wait_while_advancing


class FakeChain:
    """A TF chain whose newest stamp is `arrivals[t]` at fake wall time t (s), stepped
    by each sleep; the lookup succeeds once `covers(newest stamp)` holds (never, by
    default: a lookup that keeps failing)."""

    def __init__(self, arrivals, covers=lambda latest: False):
        self.t = 0.0
        self.arrivals = sorted(arrivals.items())   # [(wall s, newest stamp)]
        self.covers = covers
        self.attempts = 0

    def wall(self):
        return self.t

    def sleep(self, s):
        self.t += s

    def latest(self):
        newest = None
        for when, stamp in self.arrivals:
            if when <= self.t:
                newest = stamp
        return newest

    def attempt(self):
        self.attempts += 1
        latest = self.latest()
        return 'T' if latest is not None and self.covers(latest) else None


def wait(chain, stamp, floor_s=0.5):
    return wait_while_advancing(chain.attempt, chain.latest, stamp, Patience(floor_s),
                                chain.wall, chain.sleep, period=0.02)


def test_a_chain_that_keeps_advancing_is_waited_for_past_the_floor():
    # a new sample every 0.4 s (under the 0.5 s floor), the stamp reached at 8 s
    arrivals = {0.4 * k: 100 + k for k in range(21)}
    chain = FakeChain(arrivals, covers=lambda latest: latest >= 120)
    assert wait(chain, 120) == 'T'
    assert 7.9 <= chain.t <= 8.1


def test_a_chain_that_stops_is_given_up_after_the_floor():
    chain = FakeChain({0.0: 100, 0.3: 101})      # nothing after 0.3 s
    assert wait(chain, 120) is None
    # quiet from 0.3 s: 5 x 0.3 = 1.5 s of silence is what this run showed to be normal
    assert 1.75 <= chain.t <= 1.85


def test_a_chain_that_never_moves_waits_the_floor_only():
    chain = FakeChain({0.0: 100})
    assert wait(chain, 120, floor_s=0.5) is None
    assert 0.49 <= chain.t <= 0.55


def test_a_chain_past_the_stamp_gives_up_at_once():
    chain = FakeChain({0.0: 130})               # newer than the stamp, and still no lookup
    assert wait(chain, 120) is None
    assert chain.t == 0.0 and chain.attempts == 1


def test_a_lookup_that_works_at_once_does_not_wait():
    chain = FakeChain({0.0: 130}, covers=lambda latest: True)
    assert wait(chain, 120) == 'T' and chain.t == 0.0


def test_patience_grows_with_the_longest_gap_and_not_with_a_restart():
    p = Patience(2.0)
    assert p.silence_s == 2.0
    p.arrived(10.0)
    p.arrived(11.0)
    assert p.silence_s == 5.0                   # 5 x 1 s
    p.restart(100.0)                            # a new wait: the 89 s before it say nothing
    p.arrived(100.5)
    assert p.silence_s == 5.0
    assert not p.exhausted(100.5, 105.4) and p.exhausted(100.5, 105.5)
