"""What every rostest checker does first: wait until scoring_node says it is done.

scoring_node publishes a latched `True` on `/scoring_node/done` after its Table I, so a
checker that subscribes at any time hears it; and `/scoring_node/status` (latched, at
least once a second) says where the run is. A checker waits for as long as the run
advances (bag clock, reports decided, TF taken, the SLAM's scans, the phase: the package's
`ros_conversions.RunStatusListener` over `run_watch.RunWatch`) and fails only after
`STALL_S` wall seconds with no progress at all, naming the last state it saw. A slow
machine makes a rostest slower, never red; a run that has stopped is red in a minute, not
at the rostest's time-limit.

`ScoringDone()` subscribes at once (a checker that acts during the playback creates it
first and waits later); `wait_for_scoring_done()` subscribes and waits in one call. Both
leave the line that says why in `checking.WHY` (and log it) when the run stalled, for the
assertion messages (`not_done()`).
"""

import rospy

from subt_scoring.ros.ros_conversions import RunStatusListener

NODE = '/scoring_node'
#: wall seconds without any progress before a checker gives up (subt_scoring.online.run_watch)
STALL_S = 60.0
#: why the last wait ended without `done` (None: it did not)
WHY = None


class ScoringDone(RunStatusListener):
    """The `done` flag of scoring_node (None until it is published, then its value), and
    its run's progress."""

    def __init__(self, node=NODE, stall_s=STALL_S):
        super().__init__(node, stall_s)

    def wait(self, timeout=None):
        """Wait while the run advances (`timeout` is not a deadline and is ignored: kept
        for the callers' signature); returns the flag, None when the run stalled."""
        global WHY
        done = self.wait_done()
        if done is None:
            WHY = '%s never said it was done: %s' % (NODE, self.why())
            rospy.logerr(WHY)
        return done


def wait_for_scoring_done(timeout=None, node=NODE):
    """Subscribe to scoring_node's `done` and wait while its run advances; returns True
    once it said so, None when the run stopped advancing (the checker's tests then fail
    with `not_done()`)."""
    return ScoringDone(node).wait()


def not_done():
    """The assertion message of a checker whose wait ended without `done`."""
    return WHY or 'scoring_node never said it was done'


def service_up(name):
    """True once the master knows the service `name`."""
    import rosgraph
    try:
        rosgraph.Master(rospy.get_name()).lookupService(name)
        return True
    except (rosgraph.MasterError, OSError):
        return False
