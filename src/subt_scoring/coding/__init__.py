"""The coding web page without ROS: tag detection, depth picking, the page, its server and session; imports the base modules only.

AprilTag detection and tag poses (`detector`), the 3-D point of a clicked pixel from a
depth image (`depth`), image codecs, the session and the page's server (numpy, cv2 and
apriltag; no rospy: `scripts/coding_node` is the ROS shell)."""
