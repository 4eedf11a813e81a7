# scoring_node's ~progress, the lockstep of playback (subt_scoring/online/lockstep.py): rosbag play,
# started with --rate-control-topic on this topic and --rate-control-max-delay LEAD, holds its
# clock while the clock is more than LEAD past header.stamp, so it never runs further ahead of
# the nodes than its queues hold and no TF is dropped.
#
# rosbag play reads the stamp from the first field: Header must stay first.
Header header
# header.stamp: the bag record time up to which the node has taken every TF sample of the
#   played bag (less 1 ns, capped by a number of messages); 2147483647 s when it has taken
#   all of them or does not know the bag (never holds the player)
time clock          # the node's ROS time (the player's /clock) when it published this
