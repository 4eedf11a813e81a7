"""The run's recording (`score.launch record:=PATH`), written by the scoring node itself.

What the scoring depended on is written by the node that scored it, from what it took:
every TF sample its listener put into its buffer (after tf_filter's strip rule; static
ones too), the aligner histories it took, the markers and paths it published, and the
user's `record_topics` it subscribed to for the recording. A `rosbag record` beside the
node (the package's recorder until issue 22) is a second subscriber with its own queue:
on a loaded machine at 25x it fell behind and dropped TF the node had scored with, and
the rescore (`subt_score score --slam-bag PATH`) then differed from the online run.

`Recording.put(topic, message, t_ns)` never blocks and never drops: it appends to an
unbounded queue, so the node's TF callback is not slowed by the disk or by compression.
One writer thread takes the queue in order and hands each item to the writer
(`open_writer(path)`: an object with `write(topic, message, t_ns)` and `close()`; the
node's is `ros_conversions.BagWriter`, rosbag's own Python writer, LZ4 chunks). The file
is written as PATH.active and renamed to PATH only once closed, as rosbag record does:
a recording cut short by a crash or a SIGKILL stays PATH.active, which `subt_score`
refuses in one line naming `rosbag reindex`, never a PATH that looks whole.

Receive times are the ROS time the node saw (the clock, sim time under playback), so
`rosbag play --clock PATH` replays the run at its pace: an item put before the clock
runs (t = 0: use_sim_time before the first /clock, e.g. a latched static transform)
is written at the first clock time that follows, and times never go back within the
file (an item put a moment late by another thread takes its predecessor's time).

A writer that fails mid-run (a full disk) stops the recording, not the scoring: the
error is kept (`error`), what follows is counted as lost, and `close()` leaves the
file as PATH.active. Plain Python: no ROS here (the writer is the node's).
"""

import logging
import os
import queue
import threading
import time
from collections import Counter
from typing import Callable, Optional

from ..errors import SubtScoringError

log = logging.getLogger(__name__)

ACTIVE_SUFFIX = '.active'
_STOP = object()


class RecordingError(SubtScoringError):
    """The recording cannot be opened (its directory or file cannot be written)."""


class Recording:
    """The queue and the writer thread of one recording at `path` (see the module).

    `open_writer(active_path)` opens the file (raising OSError or the writer's own error
    when it cannot); `clock()` gives the ROS time in ns for a `put` without a time.
    """

    def __init__(self, path, open_writer: Callable, clock: Optional[Callable[[], int]] = None):
        self.path = os.fspath(path)
        self.active_path = self.path + ACTIVE_SUFFIX
        self.clock = clock
        self.error: Optional[str] = None
        self.written = Counter()   # topic -> messages written
        self.lost = 0              # messages not written after the writer failed
        self.late = 0              # messages put after close()
        self.closed = False
        self.renamed = False
        self._queue = queue.SimpleQueue()
        self._close_lock = threading.Lock()
        self._last_ns = 0
        self._held = []            # items put before the clock ran (t = 0)
        directory = os.path.dirname(os.path.abspath(self.path))
        try:
            os.makedirs(directory, exist_ok=True)
            for stale in (self.path, self.active_path):
                # (a previous run's recording: this run's must not be mistaken for it)
                if os.path.exists(stale):
                    os.unlink(stale)
            self._writer = open_writer(self.active_path)
        except Exception as e:  # noqa: BLE001 (OSError, rosbag's errors: all mean "cannot")
            raise RecordingError('cannot write the recording %s: %s' % (self.path, e)) from e
        self._thread = threading.Thread(target=self._run, name='recording', daemon=True)
        self._thread.start()

    def put(self, topic, message, t_ns=None):
        """Queue `message` on `topic` at receive time `t_ns` (ROS time, ns; None: the
        clock now). Never blocks; any thread."""
        if self.closed:
            self.late += 1
            return
        if t_ns is None:
            t_ns = self.clock() if self.clock is not None else 0
        self._queue.put((topic, message, int(t_ns)))

    def pending(self):
        """Items queued and not written yet (approximate: the writer runs meanwhile)."""
        return self._queue.qsize() + len(self._held)

    def _run(self):
        while True:
            item = self._queue.get()
            if item is _STOP:
                break
            self._take(*item)
        if self._held:
            # the clock never ran: written at t = 0, as they came
            for topic, message in self._held:
                self._write(topic, message, 0)
            self._held = []

    def _take(self, topic, message, t_ns):
        if t_ns <= 0 and self._last_ns == 0:
            self._held.append((topic, message))
            return
        t_ns = max(t_ns, self._last_ns)
        for held_topic, held_message in self._held:
            self._write(held_topic, held_message, t_ns)
        self._held = []
        self._last_ns = t_ns
        self._write(topic, message, t_ns)

    def _write(self, topic, message, t_ns):
        if self.error is not None:
            self.lost += 1
            return
        try:
            self._writer.write(topic, message, t_ns)
        except Exception as e:  # noqa: BLE001 (a full disk, a message the writer refuses)
            self.error = '%s on %s: %s' % (type(e).__name__, topic, e)
            self.lost += 1
            log.error('the recording %s stopped: %s', self.active_path, self.error)
            return
        self.written[topic] += 1

    def close(self, stall_s=None):
        """Write what is queued, close the file and rename it to `path` (kept as
        PATH.active if the writer failed). Idempotent; returns `renamed`. The queue is
        waited for as long as the writer writes: `stall_s` (wall s, None: no limit)
        bounds only a stretch in which it writes nothing (a disk that hangs); past it
        the file stays PATH.active and `error` says why. A slow disk on a busy machine
        is waited for, however long the queue."""
        with self._close_lock:
            if self.closed:
                return self.renamed
            self.closed = True
            self._queue.put(_STOP)
            done, moved = self._done_count(), time.monotonic()
            while True:
                self._thread.join(1.0 if stall_s is None else min(1.0, stall_s))
                if not self._thread.is_alive():
                    break
                now = self._done_count()
                if now != done:
                    done, moved = now, time.monotonic()
                elif stall_s is not None and time.monotonic() - moved >= stall_s:
                    self.error = self.error or ('%d messages still queued, none written for '
                                                '%.0f s' % (self._queue.qsize(), stall_s))
                    return False
            try:
                self._writer.close()
            except Exception as e:  # noqa: BLE001
                self.error = self.error or 'closing: %s: %s' % (type(e).__name__, e)
            if self.error is None:
                os.replace(self.active_path, self.path)
                self.renamed = True
            return self.renamed

    def _done_count(self):
        """Messages the writer thread has dealt with (written, or lost after a failure)."""
        return sum(self.written.values()) + self.lost

    def summary(self):
        """One line on what the recording holds (after `close()`)."""
        total = sum(self.written.values())
        where = self.path if self.renamed else self.active_path
        size = os.path.getsize(where) / 1e6 if os.path.exists(where) else 0.0
        text = '%s (%.1f MB): %d messages (%s)' % (
            where, size, total, ', '.join('%s %d' % kv for kv in sorted(self.written.items())))
        if self.error is not None:
            text += '; INCOMPLETE, left as %s: %s, %d messages lost' % (
                os.path.basename(self.active_path), self.error, self.lost)
        return text

