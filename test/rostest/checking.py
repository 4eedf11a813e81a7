"""What every rostest checker does first: wait until scoring_node says it is done.

scoring_node publishes a latched `True` on `/scoring_node/done` after its Table I, so
a checker that subscribes at any time hears it. `ScoringDone()` subscribes at once
(a checker that acts during the playback creates it first and waits later);
`wait_for_scoring_done(timeout)` subscribes and waits in one call.
"""

import time

import rospy
from std_msgs.msg import Bool

DONE_TOPIC = '/scoring_node/done'


class ScoringDone:
    """The `done` flag of scoring_node: None until it is published, then its value."""

    def __init__(self, topic=DONE_TOPIC):
        self.done = None
        self._sub = rospy.Subscriber(topic, Bool, self._on_done)

    def _on_done(self, msg):
        self.done = msg.data

    def wait(self, timeout):
        """Poll until the flag arrives or `timeout` wall seconds pass; returns it (None:
        never published)."""
        deadline = time.time() + float(timeout)
        while self.done is None and time.time() < deadline and not rospy.is_shutdown():
            time.sleep(0.1)
        return self.done


def wait_for_scoring_done(timeout, topic=DONE_TOPIC):
    """Subscribe to scoring_node's `done` and wait up to `timeout` wall seconds; returns
    True once it said so, None when it never did (the checker's tests then fail)."""
    return ScoringDone(topic).wait(timeout)
