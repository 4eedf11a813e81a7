"""Maps: the other half of the paper's evaluation (Fig. 6; DARPA's coverage and deviation).

ROS-free. A SLAM's map and the surveyors' point cloud are `cloud.Cloud`s (an (N, 3)
array of metres and the frame it is in); `cloud_io` reads and writes them (PCD, PLY);
`metrics` compares two of them (voxel filter, crop box, coverage, deviation, distance
statistics) on a k-d tree. Where a map comes from (a PointCloud2 topic in a bag, a
file, the bag's scans placed by the system's TF) and how it is moved into `darpa` is
`sources`.
"""
