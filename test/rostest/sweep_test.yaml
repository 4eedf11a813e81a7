# The sweep rostest's manifest (sweep.test): the first 130 s of the short sample run (the
# fiducials and three reports; the later four are past the end) at 10x with two systems, the
# Odometry row and a user's launch file (an identity map, fitted yaw-only).
runs:
  - bag: ../../artifacts/sample_sr.bag
    rate: 10
    args: {play_args: -u 130}
systems:
  - name: Odometry
    system: odom_only
  - name: Identity-yaw
    system: launch
    launch: identity_slam.launch
    launch_args: {robot: chinook}
    args: {yaw_only: true}
