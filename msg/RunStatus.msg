# scoring_node's ~status: where the run is, for whoever waits for its end (the rostest
# checkers, score_gate). Latched; published when a field changes (at most 4 times a second)
# and once a second while none does, so a waiter tells a run that advances from one that
# has stopped (subt_scoring/online/run_watch.py) without a wall-clock deadline.
Header header            # stamp: the node's ROS time (the player's /clock)
string phase             # starting | playing | backlog | slam | map | done
uint32 reports_decided   # coded reports decided so far (every robot's)
uint32 reports_total
uint64 tf_samples        # dynamic TF samples the node has taken
int64 slam_processed     # scans the SLAM says it has processed (-1: no count)
int64 slam_scans         # scans on the SLAM's input in the played bags (-1: unknown)
int64 map_placed         # map messages map_scoring has placed (-1: no map scored)
string detail            # what the node is waiting for, in words
