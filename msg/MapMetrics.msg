# A SLAM map scored against the surveyed point cloud (map_scoring), as DARPA's map_analysis
# scored the SubT Final: coverage and deviation at a tolerance, and their curve.
#
# header.stamp: ROS time of the newest map message in the scored map.
# header.frame_id: the darpa (surveyed) frame the comparison was made in.
# Percentages are 0-100; NaN where undefined (deviation and the distances of an empty map).
Header header
float64 coverage                  # % of ground-truth points within `tolerance` of a map point
float64 deviation                 # % of map points farther than `tolerance` from the survey
float64 tolerance                 # metres
uint32 points                     # map points compared (after the voxel filter and crop)
uint32 ground_truth_points        # ground-truth points compared (after the same)
float64[] curve_tolerances        # metres: coverage and deviation at each of these too
float64[] curve_coverage
float64[] curve_deviation
float64 mean                      # map to truth: mean, median, 95th percentile, metres
float64 median
float64 p95
float64 voxel                     # the voxel filter's leaf, metres (0: none)
uint32 updates                    # map messages taken so far
uint32 scored_updates             # comparisons made so far (this one included)
uint32 skipped_updates            # map states replaced by a newer one before they were scored
string source                     # where the map comes from (topic, mode)
