"""The only modules that import rospy, tf2_ros or ROS messages: conversions between ROS messages and the core's types; may import every layer below sim."""
