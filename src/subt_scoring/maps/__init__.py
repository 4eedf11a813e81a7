"""Maps scored against the survey (coverage, deviation; the paper's Fig. 6); imports the base modules, core, bags and offline.

ROS-free. A SLAM's map and the surveyors' point cloud are `core.cloud.Cloud`s (an (N, 3)
array of metres and the frame it is in); `cloud_io` reads and writes them (PCD, PLY);
`metrics` compares two of them (voxel filter, crop box, coverage, deviation, distance
statistics) on a k-d tree. Where a map comes from (a PointCloud2 topic in a bag, a
file, the bag's scans placed by the system's TF) and how it is moved into `darpa` is
`sources`.
"""
