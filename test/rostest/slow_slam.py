#!/usr/bin/env python3
"""A deliberately slow SLAM stand-in, launched the way a user launches theirs: a node of
its own that subscribes to the bag's LiDAR topic and publishes `map -> <robot>/odom` on
/tf at each scan's stamp (identity: the odometry's estimate), after sleeping ~delay wall
seconds per scan and ~slow_delay every ~slow_every-th scan (a registration that takes
longer than the others: the lockstep once let the player go after 0.2 s without
progress), with no count of what it processed (score.launch finds out from its TF:
`slam_input:=TOPIC`, slam_output's default `tf`).

What it measures itself, independently of the scoring node, goes to ~report (a JSON file
rewritten after every scan): the scans it processed (their header stamps), and the
largest lead of the player's clock over the stamp of the scan it was working on (taken
as it starts each scan and as it ends it): the lockstep bound is that lead.

With ~odometry true it also publishes ~odometry (nav_msgs/Odometry of the base in map,
stamped as the scan), as a SLAM whose TF the scoring node is not told to read
(`slam_output:=/my_slam/odometry`).

Parameters: ~input (/chinook/ouster/points), ~delay (0.05 s), ~slow_every (10),
~slow_delay (0.5 s), ~map_frame (map), ~odom_frame (chinook/odom), ~odometry (false),
~report (a path).
"""

import json
import os
import queue
import struct
import threading
import time

import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry


def stamp_of(msg):
    secs, nsecs = struct.unpack_from('<II', msg._buff, 4)   # Header first: seq, stamp
    return secs * 1000000000 + nsecs


class SlowSlam:
    def __init__(self):
        self.delay = float(rospy.get_param('~delay', 0.05))
        self.slow_every = int(rospy.get_param('~slow_every', 10))
        self.slow_delay = float(rospy.get_param('~slow_delay', 0.5))
        self.map_frame = rospy.get_param('~map_frame', 'map')
        self.odom_frame = rospy.get_param('~odom_frame', 'chinook/odom')
        self.report = rospy.get_param('~report')
        os.makedirs(os.path.dirname(self.report) or '.', exist_ok=True)
        self.stamps = []
        self.max_lead_ns = 0
        self.broadcaster = tf2_ros.TransformBroadcaster()
        self.odometry = (rospy.Publisher('~odometry', Odometry, queue_size=100)
                         if rospy.get_param('~odometry', False) else None)
        self.inbox = queue.Queue()
        threading.Thread(target=self.work, daemon=True).start()
        # (raw bytes: only the header's stamp is read; nothing is dropped)
        rospy.Subscriber(rospy.get_param('~input', '/chinook/ouster/points'), rospy.AnyMsg,
                         self.inbox.put, queue_size=None, buff_size=2 ** 26)

    def lead(self, stamp_ns):
        self.max_lead_ns = max(self.max_lead_ns, rospy.Time.now().to_nsec() - stamp_ns)

    def work(self):
        while not rospy.is_shutdown():
            try:
                msg = self.inbox.get(timeout=0.5)
            except queue.Empty:
                continue
            stamp_ns = stamp_of(msg)
            self.lead(stamp_ns)
            slow = self.slow_every > 0 and len(self.stamps) % self.slow_every == self.slow_every - 1
            time.sleep(self.slow_delay if slow else self.delay)     # the "registration"
            self.lead(stamp_ns)
            t = TransformStamped()
            t.header.stamp = rospy.Time(stamp_ns // 1000000000, stamp_ns % 1000000000)
            t.header.frame_id = self.map_frame
            t.child_frame_id = self.odom_frame
            t.transform.rotation.w = 1.0
            self.broadcaster.sendTransform(t)
            if self.odometry is not None:
                odom = Odometry()
                odom.header = t.header
                odom.child_frame_id = 'chinook/base'
                odom.pose.pose.orientation.w = 1.0
                self.odometry.publish(odom)
            self.stamps.append(stamp_ns)
            tmp = self.report + '.tmp'
            with open(tmp, 'w') as f:
                json.dump({'stamps_ns': self.stamps, 'max_lead_s': self.max_lead_ns / 1e9}, f)
            os.replace(tmp, self.report)


def main():
    rospy.init_node('slow_slam')
    SlowSlam()
    rospy.spin()


if __name__ == '__main__':
    main()
