# The paper's Table I for the sample runs: `subt_score sweep examples/sweep.yaml`
# (`make sweep` generates the bags first). Each cell is one real-time playback of a run
# with a system, through score.launch with record:=, in its own ROS master. Paths are
# relative to this file.
runs:
  - bag: ../artifacts/sample_sr.bag       # the short test run: 4 minutes, SR course
    rate: 10
  - bag: ../artifacts/sr_B_loop.bag       # 10 minutes in the SR course, round a loop
    rate: 10
  - bag: ../artifacts/ex_B_drifts.bag     # 11 minutes in the EX course, round a loop
    course: ex
    rate: 10
  - bag: ../artifacts/sr_lidar.bag        # 2 minutes with a simulated 16-beam LiDAR
    rate: 2                               # GenZ-ICP keeps up at 2x here, not at 3x
    map: {topic: /chinook/ouster/points}  # every system's map: the scans placed by its TF,
                                          # against artifacts/sr_course_cloud.pcd
systems:
  - name: Odometry                        # identity map -> chinook/odom: the paper's first row
    system: odom_only
  - name: SLAM-like                       # the runs' recorded SLAM-like estimate (slam_replay)
    system: replay
    runs: [sr_B_loop, ex_B_drifts]
  - name: KISS-ICP                        # KISS-ICP on the LiDAR (kiss_icp_node)
    system: kiss_icp
    params: {voxel_size: 0.5, max_range: 60.0}
    runs: [sr_lidar]
  - name: GenZ-ICP                        # GenZ-ICP on the LiDAR (genz_icp_node)
    system: genz_icp
    runs: [sr_lidar]
