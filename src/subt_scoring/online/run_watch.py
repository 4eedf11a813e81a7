"""Waiting for a run's end without a wall-clock deadline: give up only when it stops moving.

A run on a slow or busy machine takes longer, not a different course: a waiter (a rostest
checker, `score_gate`, a CI job) that gives up after a fixed 120 s fails the slow machine's
run, which was going to give the same numbers a minute later. `RunWatch` waits as long as
the run advances and gives up only after `stall_s` wall seconds in which nothing did:

- `observe(state, wall_now)`: the run's state as its node last published it (scoring_node's
  `~status`, subt_scoring/RunStatus: phase, bag clock, reports decided, TF samples taken,
  the SLAM's processed scans), or any other counters the waiter follows itself (its own
  count of path poses). Progress is any of the `PROGRESS` keys (or of the waiter's own)
  taking a value it did not have before; `CONTEXT` keys (the totals, the detail) are shown,
  not compared;
- `stalled(wall_now)`: no progress for `stall_s` (counted from the watch's start until
  the first state comes);
- `describe(wall_now)`: the last state in words, with how long ago it last moved, for the
  line that says why the waiter gave up ("no progress for 61 s; last at bag time
  t=1234.500, phase backlog, 3 of 12 reports decided, 11800 TF samples taken, the SLAM
  processed 800 of 1230 scans: waiting for TF still arriving").

Plain Python, no ROS: `ros_conversions.RunStatusListener` feeds it from the topic.
"""

from typing import Dict, Optional

#: keys whose change is progress
PROGRESS = ('phase', 'stamp_ns', 'reports_decided', 'tf_samples', 'slam_processed',
            'map_placed')
#: keys shown with the state, not compared
CONTEXT = ('reports_total', 'slam_scans', 'detail')
#: the default stretch without progress before a waiter gives up (wall s): longer than
#: any single step of a run takes on a slow machine (a map's metrics, a SLAM's scan)
DEFAULT_STALL_S = 60.0


class RunWatch:
    def __init__(self, stall_s=DEFAULT_STALL_S, start_wall: Optional[float] = None,
                 source='the run'):
        if not stall_s > 0:
            raise ValueError('stall_s must be > 0 s, got %r' % (stall_s,))
        self.stall_s = float(stall_s)
        self.source = source
        self.state: Dict[str, object] = {}
        self.states = 0                 # states observed
        self.started_wall = start_wall
        self.progress_wall = start_wall   # the wall time of the last progress
        self.seen_wall: Optional[float] = None   # of the last state observed

    def observe(self, state: Dict[str, object], wall_now: float) -> bool:
        """Take the run's latest `state` (a dict; missing keys keep their last value);
        True when it is progress."""
        if self.started_wall is None:
            self.started_wall = wall_now
        moved = False
        for key, value in state.items():
            if key not in CONTEXT and self.state.get(key, _NOTHING) != value:
                moved = True
            self.state[key] = value
        self.states += 1
        self.seen_wall = wall_now
        if moved or self.progress_wall is None:
            self.progress_wall = wall_now
        return moved

    def idle_s(self, wall_now: float) -> float:
        """Wall seconds since the last progress (since the start while nothing came)."""
        since = self.progress_wall if self.progress_wall is not None else self.started_wall
        return 0.0 if since is None else max(0.0, wall_now - since)

    def stalled(self, wall_now: float) -> bool:
        if self.started_wall is None:
            self.started_wall = wall_now
        return self.idle_s(wall_now) > self.stall_s

    def describe(self, wall_now: float) -> str:
        idle = self.idle_s(wall_now)
        if not self.states:
            return 'nothing heard from %s in %.0f s' % (self.source, idle)
        s = self.state
        parts = []
        if s.get('stamp_ns') is not None:
            parts.append('bag time t=%.3f' % (int(s['stamp_ns']) / 1e9))
        if s.get('phase'):
            parts.append('phase %s' % s['phase'])
        if s.get('reports_decided') is not None:
            total = s.get('reports_total')
            parts.append('%s%s reports decided' % (s['reports_decided'],
                                                    '' if total is None else ' of %s' % total))
        if s.get('tf_samples') is not None:
            parts.append('%s TF samples taken' % s['tf_samples'])
        processed = s.get('slam_processed')
        if processed is not None and processed >= 0:
            scans = s.get('slam_scans')
            parts.append('the SLAM processed %s%s scans' % (
                processed, ' of %s' % scans if scans is not None and scans >= 0 else ''))
        if s.get('map_placed') is not None and s['map_placed'] >= 0:
            parts.append('%s map messages placed' % s['map_placed'])
        for key in sorted(s):
            if key not in PROGRESS and key not in CONTEXT:
                parts.append('%s %s' % (key.replace('_', ' '), s[key]))
        line = 'last progress %.0f s ago (%s): %s' % (idle, self.source, ', '.join(parts))
        if s.get('detail'):
            line += ': %s' % s['detail']
        if self.seen_wall is not None and wall_now - self.seen_wall > 5.0:
            line += ' (its last status came %.0f s ago)' % (wall_now - self.seen_wall)
        return line


_NOTHING = object()
