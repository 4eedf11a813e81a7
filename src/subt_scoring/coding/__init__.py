"""The coding web page without ROS: tag detection, depth picking, the page, its server and
session and the coding node's run; imports the base modules and core.

AprilTag detection and tag poses (`detector`), the 3-D point of a clicked pixel from a
depth image (`depth`), image codecs, the session, the page's server and the node's run
(`run`: frames, clicks and TF in, coded lines out; numpy, cv2 and apriltag; no rospy:
`scripts/coding_node` is the ROS shell, `ros.coding_node` its conversions)."""
