"""The coding core, ROS-free: AprilTag detection and tag poses (`detector`), and the
3-D point of a clicked pixel from a depth image (`depth`). numpy, cv2 and apriltag only."""
