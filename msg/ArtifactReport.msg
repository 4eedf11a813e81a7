# A live artifact report on scoring_node's ~reports topic: the topic twin of the
# ReportArtifact service (same fields, same rules; the answer goes to the log and the
# results file).
string type
geometry_msgs/PointStamped position
string robot
