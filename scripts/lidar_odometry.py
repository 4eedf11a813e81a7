"""The one rospy node behind every LiDAR odometry adapter (kiss_icp_node, genz_icp_node,
kiss_slam_node): subscribe to the cloud, estimate, publish the correction and the Path.

The estimators and the frame algebra are the ROS-free `subt_scoring.core.lidar_odometry`
(see its docstring); this module only wires them to ROS:

- subscribes to ~cloud_topic (/chinook/ouster/points, sensor_msgs/PointCloud2); clouds
  are never dropped on purpose (the odometries' constant-velocity prediction assumes
  consecutive scans): the callback only queues them (unbounded), one worker thread
  registers them in order, and `behind` counts clouds older than 1 s of ROS time when
  processed;
- looks the static base -> sensor mount and the wheel odometry T_odom_base up in TF at
  each cloud's own stamp;
- publishes `map -> <robot>/odom` on /tf at the cloud's stamp (the live correction) and
  ~path (nav_msgs/Path of `<robot>/base` in `map`, latched) every ~path_every clouds
  and within a second of wall time after the last one; for a system that revises its
  past (KISS-SLAM's pose graph) the Path holds the revised poses: the final one is the
  posterior trajectory (`subt_score score --posterior-topic /<node>/path`);
- publishes ~processed (std_msgs/UInt32, latched): the clouds registered so far, which
  scoring_node compares with the bag's count (the results' "slam_input").

Parameters: ~cloud_topic, ~robot (chinook), ~map_frame (map), ~odom_frame
(<robot>/odom), ~base_frame (<robot>/base), ~path_every (10), ~tf_timeout (10 s of wall
time in which a cloud's TF chain gets nothing newer, or five times the chain's longest such
quiet stretch, before the cloud is skipped), and the estimator's own (`subt_scoring.core.lidar_odometry.<System>.PARAMETERS`,
e.g. ~voxel_size, ~max_range).
"""

import queue
import threading
import time

import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Path
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import UInt32

from subt_scoring.core.patience import Patience, wait_while_advancing
from subt_scoring.errors import SubtScoringError
from subt_scoring.core.lidar_odometry import (ESTIMATORS, OdometryTrack, make_estimator,
                                              xyz_from_cloud)
from subt_scoring.ros.ros_conversions import (matrix_to_transform, path_message, time_to_ns,
                                              transform_to_matrix)


class LidarOdometryNode:
    def __init__(self, estimator_name):
        robot = rospy.get_param('~robot', 'chinook')
        self.name = rospy.get_name()
        self.map_frame = rospy.get_param('~map_frame', 'map')
        self.odom_frame = rospy.get_param('~odom_frame', robot + '/odom')
        self.base_frame = rospy.get_param('~base_frame', robot + '/base')
        self.path_every = max(1, int(rospy.get_param('~path_every', 10)))
        self.patience = Patience(float(rospy.get_param('~tf_timeout', 10.0)))
        parameters = {p: rospy.get_param('~' + p) for p in ESTIMATORS[estimator_name].PARAMETERS
                      if rospy.has_param('~' + p)}
        self.estimator = make_estimator(estimator_name, parameters)
        self.buffer = tf2_ros.Buffer(cache_time=rospy.Duration(120.0))
        self.listener = tf2_ros.TransformListener(self.buffer)
        self.broadcaster = tf2_ros.TransformBroadcaster()
        self.path_pub = rospy.Publisher('~path', Path, queue_size=2, latch=True)
        self.processed_pub = rospy.Publisher('~processed', UInt32, queue_size=1, latch=True)
        self.processed_pub.publish(UInt32(0))
        self.track = None
        self.dirty = False
        self.behind = 0
        self.seconds = 0.0
        topic = rospy.get_param('~cloud_topic', '/%s/ouster/points' % robot)
        # rospy runs a subscriber's callback in the thread that reads its socket: a
        # registration there stops the reading, the player's outgoing queue (rosbag play
        # --queue, 100) fills and drops, and what is in it when the player exits is lost
        # (on this machine KISS-ICP at 3x lost the last 25-127 scans). The callback only
        # queues the cloud; one worker registers them in order.
        self.inbox = queue.Queue()
        self.worker = threading.Thread(target=self.work, name='registration', daemon=True)
        self.worker.start()
        self.sub = rospy.Subscriber(topic, PointCloud2, self.inbox.put, queue_size=10000,
                                    buff_size=2 ** 26, tcp_nodelay=True)
        rospy.loginfo('%s: %s on %s, publishing %s -> %s', self.name, estimator_name, topic,
                      self.map_frame, self.odom_frame)

    @property
    def count(self):
        return len(self.track.stamps_ns) if self.track else 0

    def lookup(self, parent, child, stamp):
        """T_parent_child at `stamp`, waited for in WALL time while the chain parent <-
        child still gets newer TF and has not reached the stamp, until it has been quiet
        for ~tf_timeout or five times its longest quiet stretch so far (core.patience):
        TF relayed by tf_filter can arrive after the cloud on a loaded machine, and tf2's
        own timeout sleeps in ROS time, which stops with the bag's /clock when the player
        ends while this node is still behind (it then waited for ever, and the last scans
        were never processed)."""
        def attempt():
            try:
                return transform_to_matrix(
                    self.buffer.lookup_transform(parent, child, stamp).transform)
            except tf2_ros.TransformException:
                return None
        T = wait_while_advancing(attempt, lambda: self.latest(parent, child), stamp,
                                 self.patience, time.time, time.sleep, rospy.is_shutdown,
                                 period=0.005)
        if T is None:   # tf2's own words on why
            return transform_to_matrix(
                self.buffer.lookup_transform(parent, child, stamp).transform)
        return T

    def latest(self, parent, child):
        """The latest stamp the chain parent <- child has, or None."""
        try:
            return self.buffer.get_latest_common_time(parent, child)
        except tf2_ros.TransformException:
            return None

    def work(self):
        while not rospy.is_shutdown():
            try:
                msg = self.inbox.get(timeout=0.5)
            except queue.Empty:
                continue
            self.on_cloud(msg)

    def on_cloud(self, msg):
        stamp = msg.header.stamp
        try:
            if self.track is None:
                self.track = OdometryTrack(self.lookup(self.base_frame, msg.header.frame_id, stamp))
            T_odom_base = self.lookup(self.odom_frame, self.base_frame, stamp)
        except tf2_ros.TransformException as e:
            rospy.logwarn('%s: cloud at %.3f skipped: no TF (%s)', self.name, stamp.to_sec(), e)
            return
        if rospy.Time.now() - stamp > rospy.Duration(1.0):
            self.behind += 1
        points = xyz_from_cloud(msg)
        t0 = time.time()
        P = self.estimator.register(points)
        self.seconds += time.time() - t0
        _, T_map_odom = self.track.add(time_to_ns(stamp), P, T_odom_base)
        ts = TransformStamped()
        ts.header.stamp = stamp
        ts.header.frame_id = self.map_frame
        ts.child_frame_id = self.odom_frame
        ts.transform = matrix_to_transform(T_map_odom)
        self.broadcaster.sendTransform(ts)
        self.processed_pub.publish(UInt32(self.count))
        self.dirty = True
        if self.count % self.path_every == 1 or self.path_every == 1:
            self.publish_path()
        if self.count % 200 == 0:
            rospy.loginfo('%s: %d clouds, %.1f ms per registration, %d behind', self.name,
                          self.count, 1000.0 * self.seconds / self.count, self.behind)

    def publish_path(self):
        """The Path of the base in map: live poses, or the revised ones of a SLAM."""
        self.dirty = False
        samples = self.track.path(self.estimator.revised_poses())
        self.path_pub.publish(path_message(samples, self.map_frame))


def main(estimator_name):
    rospy.init_node(estimator_name + '_node')
    try:
        node = LidarOdometryNode(estimator_name)
    except SubtScoringError as e:
        rospy.logfatal('%s cannot start: %s', rospy.get_name(), e)
        raise SystemExit(1)
    last = 0
    while not rospy.is_shutdown():
        time.sleep(1.0)
        if node.dirty and node.count == last:      # no cloud for a second: flush the path
            node.publish_path()
        last = node.count
