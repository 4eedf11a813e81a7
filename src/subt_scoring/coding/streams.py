"""What the coding node knows about each input stream: decoded, refused, and why. No ROS.

A stream (the colour images, the depth images) that cannot be decoded must be said once,
clearly, not once per frame: `StreamHealth.failed(reason)` is True only the first time a
reason is seen on the stream (the node logs then), and every failure is counted for the
page, which shows the latest reason until the stream decodes again.

A busy moment must delay frames, not lose them: rospy drops from a callback's full
queue without a word, and a frame dropped so is a frame the user cannot step back to.
The node's callbacks only put what they receive in a `Backlog`, and one worker does
the slow part (decoding, tag detection). Only past the backlog's byte bound (the
machine cannot keep up with the playback rate for long) is the oldest dropped, and
counted on its stream (`StreamHealth.dropped`: said once, shown on the page).
"""

import collections
import threading


class StreamHealth:
    """One input stream: role ('colour' or 'depth'), topic, message type; thread-safe."""

    def __init__(self, role, topic, msg_type):
        self.role, self.topic, self.msg_type = role, topic, msg_type
        self.decoded = 0
        self.refused = 0
        self.lost = 0              # messages dropped from the backlog, never decoded
        self.error = None          # the latest message's reason, None once one decodes
        self._reasons = set()
        self._lock = threading.Lock()

    def ok(self):
        """A message decoded; True if the stream was failing until now (worth a log line)."""
        with self._lock:
            self.decoded += 1
            recovered, self.error = self.error is not None, None
            return recovered

    def failed(self, reason):
        """A message was refused for `reason`; True the first time this reason is seen."""
        reason = str(reason)
        with self._lock:
            self.refused += 1
            self.error = reason
            new = reason not in self._reasons
            self._reasons.add(reason)
            return new

    def dropped(self, count=1):
        """`count` messages were dropped unread (the backlog was full); True the first
        time (worth a log line)."""
        with self._lock:
            first = self.lost == 0
            self.lost += count
            return first

    def describe(self):
        """The stream's name in log lines and refusals: role, topic and type."""
        return '%s stream %s (%s)' % (self.role, self.topic, self.msg_type)

    def state(self):
        with self._lock:
            return {'role': self.role, 'topic': self.topic, 'type': self.msg_type,
                    'decoded': self.decoded, 'refused': self.refused, 'dropped': self.lost,
                    'error': self.error}


class Backlog:
    """Work received and not yet done, oldest first, holding at most `max_bytes` (as the
    caller counts them); thread-safe. `put` never blocks: past the bound it drops the
    oldest items (never the one just put) and returns them, for the caller to count.
    The worker `get`s an item and says `done()` when it has finished with it."""

    def __init__(self, max_bytes):
        self.max_bytes = int(max_bytes)
        self._items = collections.deque()
        self._bytes = 0
        self._busy = 0                 # items taken and not yet done
        self._cond = threading.Condition()

    def put(self, item, nbytes):
        with self._cond:
            self._items.append((item, int(nbytes)))
            self._bytes += int(nbytes)
            dropped = []
            while self._bytes > self.max_bytes and len(self._items) > 1:
                old, n = self._items.popleft()
                self._bytes -= n
                dropped.append(old)
            self._cond.notify_all()
            return dropped

    def get(self, timeout):
        """The oldest item, waiting up to `timeout` s for one; None if none came."""
        with self._cond:
            if not self._items:
                self._cond.wait(timeout)
            if not self._items:
                return None
            item, n = self._items.popleft()
            self._bytes -= n
            self._busy += 1
            return item

    def done(self):
        """The item last taken is finished."""
        with self._cond:
            self._busy -= 1
            self._cond.notify_all()

    def wait_empty(self, timeout):
        """Wait up to `timeout` s until every item has been taken and done; True if so."""
        with self._cond:
            return self._cond.wait_for(lambda: not self._items and not self._busy, timeout)

    def __len__(self):
        with self._cond:
            return len(self._items)
