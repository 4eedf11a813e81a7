"""coding_node's ROS side: camera messages as coding.run's plain data, TF at a stamp from a
tf2_ros.Buffer between any two frames, and the player's pause service."""

import rospy
import tf2_ros
from std_srvs.srv import SetBool

from ..coding.run import Camera, Picture
from ..coding.session import CodingError
from .ros_conversions import ns_to_time, time_to_ns, transform_to_matrix


def picture(msg):
    """sensor_msgs/Image or CompressedImage -> coding.run.Picture."""
    return Picture(time_to_ns(msg.header.stamp), msg.header.frame_id, msg.data,
                   format=getattr(msg, 'format', ''), encoding=getattr(msg, 'encoding', ''),
                   height=getattr(msg, 'height', 0), width=getattr(msg, 'width', 0),
                   step=getattr(msg, 'step', 0), is_bigendian=bool(getattr(msg, 'is_bigendian', 0)))


def camera(info):
    """sensor_msgs/CameraInfo -> coding.run.Camera."""
    return Camera(tuple(info.K), info.width, info.height)


class TfAt:
    """`tf(target, source, stamp_ns) -> (T_target_source or None, why)` and
    `tf.latest(target, source)` (ns, or None: no chain yet) over a tf2_ros.Buffer."""

    def __init__(self, buffer):
        self.buffer = buffer

    def __call__(self, target, source, stamp_ns):
        try:
            t = self.buffer.lookup_transform(target, source, ns_to_time(stamp_ns))
        except tf2_ros.TransformException as e:
            return None, str(e)
        return transform_to_matrix(t.transform), ''

    def latest(self, target, source):
        try:
            return time_to_ns(self.buffer.get_latest_common_time(target, source))
        except tf2_ros.TransformException:
            return None


def player(service):
    """`pause(paused)` through the player's std_srvs/SetBool; CodingError if unreachable."""
    def pause(paused):
        try:
            rospy.wait_for_service(service, timeout=2.0)
            rospy.ServiceProxy(service, SetBool)(bool(paused))
        except (rospy.ROSException, rospy.ServiceException) as e:
            raise CodingError('cannot reach the player (%s): %s' % (service, e))
    return pause
