"""What the coding node knows about each input stream: decoded, refused, and why. No ROS.

A stream (the colour images, the depth images) that cannot be decoded must be said once,
clearly, not once per frame: `StreamHealth.failed(reason)` is True only the first time a
reason is seen on the stream (the node logs then), and every failure is counted for the
page, which shows the latest reason until the stream decodes again.
"""

import threading


class StreamHealth:
    """One input stream: role ('colour' or 'depth'), topic, message type; thread-safe."""

    def __init__(self, role, topic, msg_type):
        self.role, self.topic, self.msg_type = role, topic, msg_type
        self.decoded = 0
        self.refused = 0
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

    def describe(self):
        """The stream's name in log lines and refusals: role, topic and type."""
        return '%s stream %s (%s)' % (self.role, self.topic, self.msg_type)

    def state(self):
        with self._lock:
            return {'role': self.role, 'topic': self.topic, 'type': self.msg_type,
                    'decoded': self.decoded, 'refused': self.refused, 'error': self.error}
