"""subt_scoring: score SLAM by surveyed artifact positions (SubT-Tunnel, ICRA 2020).

The modules under this package are ROS-free except `ros_conversions`; see the
package README for the layering.
"""
