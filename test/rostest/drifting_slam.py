#!/usr/bin/env python3
"""A SLAM that got worse, for the CI path's failing gate (test/unit/test_ci_path.py):
the course run's SLAM-like estimate (/sim_slam/map_odom, which slam_replay puts on /tf
unchanged) with a drift added. Each estimate of map -> <robot>/odom is moved along the
map's x axis by ~drift metres per 100 s of its stamp since the first estimate, so the
fiducials at the start still align and the reports made later land farther and
farther from their artifacts.

Parameters: ~topic (/sim_slam/map_odom), ~drift (m per 100 s, 0.65).
"""

import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped


def main():
    rospy.init_node('drifting_slam')
    topic = rospy.get_param('~topic', '/sim_slam/map_odom')
    drift = float(rospy.get_param('~drift', 0.65)) / 100.0   # m per s of stamp
    broadcaster = tf2_ros.TransformBroadcaster()
    first = []

    def on_estimate(msg):
        if not first:
            first.append(msg.header.stamp.to_sec())
        msg.transform.translation.x += drift * (msg.header.stamp.to_sec() - first[0])
        broadcaster.sendTransform(msg)

    rospy.Subscriber(topic, TransformStamped, on_estimate, queue_size=1000, tcp_nodelay=True)
    rospy.spin()


if __name__ == '__main__':
    main()
