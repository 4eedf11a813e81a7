#!/usr/bin/env python3
"""TF bags made to be hard, for the TF buffer's parity test with tf2 (test_tf_parity.cpp).

Writes into OUT_DIR (default artifacts/tf_parity/, git-ignored) one small bag per case,
each /tf (and /tf_static where the case needs it), every message recorded at a record
time chosen here (the parity test feeds both buffers in record-time order, as
offline scoring does):

- duplicate_stamps.bag: samples repeated at a stamp with other values, right after
  and seconds later in the record order;
- out_of_order.bag: records out of stamp order (shuffled in windows, some far back,
  some older than a short cache time behind the newest);
- quaternions.bag: quaternions off unit length within tf2's tolerance and just outside
  it, sign flips between consecutive samples, a zero quaternion, NaN and infinite values;
- large_rotations.bag: 90 to 359 degrees between consecutive samples (the shortest
  path then goes the other way), exactly 180, identical and nearly identical samples;
- static_twice.bag: a static transform published twice with other values, a static
  transform of a child that has dynamic ones and dynamic ones of a static child;
- leading_slashes.bag: frame ids with one and two leading slashes, mixed with the bare
  ids, and "/" alone;
- parent_changes.bag: a child whose parent changes over time (and back), across
  static and dynamic links;
- trees.bag: two unconnected trees, a loop, a chain deeper than tf2's 1000 links,
  single-sample links, a sample at stamp 0;
- odd_stamps.bag: stamps whose nanoseconds overflow a second, near the top of the
  32-bit seconds, and 1 ns apart.
"""

import argparse
import math
import os

import numpy as np
import rosbag
import rospy
from geometry_msgs.msg import TransformStamped
from tf2_msgs.msg import TFMessage

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
T0 = 1566248000  # s, the sample run's epoch


def transform(stamp, parent, child, t=(0.0, 0.0, 0.0), q=(0.0, 0.0, 0.0, 1.0)):
    """A TransformStamped; `stamp` a rospy.Time or (secs, nsecs) written as given."""
    m = TransformStamped()
    if isinstance(stamp, tuple):
        m.header.stamp.secs, m.header.stamp.nsecs = stamp  # (not normalized)
    else:
        m.header.stamp = stamp
    m.header.frame_id, m.child_frame_id = parent, child
    m.transform.translation.x, m.transform.translation.y, m.transform.translation.z = t
    (m.transform.rotation.x, m.transform.rotation.y, m.transform.rotation.z,
     m.transform.rotation.w) = q
    return m


def yaw_quat(a, axis=(0.0, 0.0, 1.0)):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    s = math.sin(a / 2.0)
    return (axis[0] * s, axis[1] * s, axis[2] * s, math.cos(a / 2.0))


def at(seconds):
    return rospy.Time.from_sec(T0 + seconds)


class Writer:
    """A bag whose messages get increasing record times unless one is given."""

    def __init__(self, path):
        self.bag = rosbag.Bag(path, 'w')
        self.clock = rospy.Time(T0 - 10)

    def write(self, transforms, static=False, record=None):
        if record is None:
            self.clock += rospy.Duration(0, 1000)
            record = self.clock
        self.bag.write('/tf_static' if static else '/tf', TFMessage(list(transforms)), t=record)

    def close(self):
        self.bag.close()


def duplicate_stamps(w, rng):
    for k in range(50):
        w.write([transform(at(0.1 * k), 'odom', 'base', (0.1 * k, 0.0, 0.0), yaw_quat(0.02 * k))])
        if k % 7 == 3:  # the same stamp at once, other values
            w.write([transform(at(0.1 * k), 'odom', 'base', (5.0, 1.0, 0.0), yaw_quat(1.0))])
    for k in range(0, 50, 9):  # and seconds later
        w.write([transform(at(0.1 * k), 'odom', 'base', (-3.0, 0.0, 2.0), yaw_quat(-0.5))])
    # two transforms at one stamp in one message
    w.write([transform(at(6.0), 'odom', 'base', (1.0, 0.0, 0.0)),
             transform(at(6.0), 'odom', 'base', (2.0, 0.0, 0.0))])
    w.write([transform(at(0.0), 'base', 'camera', (0.2, 0.0, 0.5), yaw_quat(0.3, (1, 1, 0)))],
            static=True)


def out_of_order(w, rng):
    stamps = [0.05 * k for k in range(200)]
    order = []
    for start in range(0, 200, 10):  # shuffled within windows of 10 samples
        window = list(range(start, min(start + 10, 200)))
        rng.shuffle(window)
        order += window
    for k in order:
        a = 0.03 * k
        w.write([transform(at(stamps[k]), 'odom', 'base', (math.cos(a), math.sin(a), 0.01 * k),
                           yaw_quat(a))])
    for k in (3, 50, 101):  # far back in stamp, already there: repeats; new ones: taken
        w.write([transform(at(stamps[k] + 0.001), 'odom', 'base', (9.0, 9.0, 9.0))])
    # record times out of order too (the reader sorts by record time, stably)
    base = w.clock
    for k, dt in enumerate((5, 3, 4, 1, 2)):
        w.write([transform(at(20.0 + 0.1 * dt), 'odom', 'base', (float(k), 0.0, 0.0))],
                record=base + rospy.Duration(0, 1000 * dt))
    w.clock = base + rospy.Duration(0, 10000)
    w.write([transform(at(0.0), 'map', 'odom', (1.0, 2.0, 0.0), yaw_quat(0.7))], static=True)


def quaternions(w, rng):
    for k in range(60):
        q = np.array(yaw_quat(0.05 * k, (0.2, -0.3, 1.0)))
        if k % 2:
            q = -q  # the same rotation, the other sign
        if k % 5 == 1:
            q = q * math.sqrt(1.0 + 0.0099)  # squared norm 1.0099: within 10e-3
        if k % 5 == 2:
            q = q * math.sqrt(1.0 - 0.0099)
        if k % 11 == 4:
            q = q * math.sqrt(1.0 + 0.0101)  # just outside: refused
        w.write([transform(at(0.1 * k), 'odom', 'base', (0.1 * k, 0.0, 0.0), tuple(q))])
    w.write([transform(at(10.0), 'odom', 'base', q=(0.0, 0.0, 0.0, 0.0))])
    w.write([transform(at(10.1), 'odom', 'base', (float('nan'), 0.0, 0.0))])
    w.write([transform(at(10.2), 'odom', 'base', q=(float('nan'), 0.0, 0.0, 1.0))])
    w.write([transform(at(10.3), 'odom', 'base', q=(float('inf'), 0.0, 0.0, 1.0))])
    # an infinite translation tf2 takes: lookups through it are inf or NaN
    w.write([transform(at(0.0), 'base', 'far', (float('inf'), 0.0, 0.0))])
    w.write([transform(at(1.0), 'base', 'far', (1.0, 0.0, 0.0))])


def large_rotations(w, rng):
    angles = [0.0]
    for step in (90, 170, 179.9, 180, 180.1, 190, 270, 359, 0, 1e-9, 1e-12, 0, 45):
        angles.append(angles[-1] + math.radians(step))
    for k, a in enumerate(angles):
        w.write([transform(at(0.2 * k), 'odom', 'base', (k, -k, 0.5 * k), yaw_quat(a))])
    axes = rng.normal(size=(30, 3))
    for k, axis in enumerate(axes):
        w.write([transform(at(0.2 * k), 'base', 'arm', (0.1, 0.0, 0.0),
                           yaw_quat(rng.uniform(-math.pi, math.pi), axis))])
    # exactly 180 degrees apart with a zero dot product, and w flipping sign
    w.write([transform(at(0.0), 'base', 'flip', q=(0.0, 0.0, 0.0, 1.0))])
    w.write([transform(at(1.0), 'base', 'flip', q=(0.0, 0.0, 1.0, 0.0))])
    w.write([transform(at(2.0), 'base', 'flip', q=(0.0, 0.0, 0.0, -1.0))])


def static_twice(w, rng):
    w.write([transform(at(0.0), 'base', 'camera', (0.1, 0.0, 0.0), yaw_quat(0.1))], static=True)
    for k in range(20):
        w.write([transform(at(0.5 * k), 'odom', 'base', (0.5 * k, 0.0, 0.0), yaw_quat(0.05 * k))])
        if k == 10:  # the static one again, other values: it replaces the first
            w.write([transform(at(5.0), 'base', 'camera', (0.3, 0.1, 0.0), yaw_quat(-0.2))],
                    static=True)
    # a static transform of a child that has dynamic ones: a timed sample at its stamp
    w.write([transform(at(3.25), 'odom', 'base', (7.0, 7.0, 7.0))], static=True)
    w.write([transform(at(100.0), 'odom', 'base', (8.0, 8.0, 8.0))], static=True)
    # dynamic transforms of a child that came static first: each replaces it
    w.write([transform(at(0.0), 'base', 'lidar', (0.0, 0.0, 1.0))], static=True)
    w.write([transform(at(2.0), 'base', 'lidar', (0.0, 0.0, 2.0))])
    w.write([transform(at(4.0), 'base', 'lidar', (0.0, 0.0, 4.0))])
    # a static chain above
    w.write([transform(rospy.Time(0), 'world', 'map', (10.0, 0.0, 0.0), yaw_quat(1.0))],
            static=True)
    w.write([transform(rospy.Time(0), 'map', 'odom', (0.0, 5.0, 0.0), yaw_quat(-0.4))],
            static=True)


def leading_slashes(w, rng):
    for k in range(20):
        parent = '/odom' if k % 2 else 'odom'
        child = '/base' if k % 3 else 'base'
        w.write([transform(at(0.1 * k), parent, child, (0.1 * k, 0.0, 0.0), yaw_quat(0.1 * k))])
    w.write([transform(at(0.0), '/base', '//camera', (0.0, 0.2, 0.0))], static=True)
    w.write([transform(at(0.0), 'base', '/', (0.0, 0.2, 0.0))], static=True)
    w.write([transform(at(0.0), '/', 'nowhere', (0.0, 0.2, 0.0))], static=True)
    w.write([transform(at(0.0), '/base', 'base', (0.0, 0.2, 0.0))], static=True)
    w.write([transform(at(0.0), '', 'unnamed', (0.0, 0.2, 0.0))], static=True)


def parent_changes(w, rng):
    for k in range(40):
        s = 0.1 * k
        parent = 'map' if 10 <= k < 20 else 'odom'
        w.write([transform(at(s), parent, 'base', (s, 1.0, 0.0), yaw_quat(0.1 * s))])
        w.write([transform(at(s), 'world', 'odom', (0.0, -s, 0.0), yaw_quat(-0.05 * s))])
    w.write([transform(at(0.0), 'world', 'map', (3.0, 0.0, 0.0), yaw_quat(0.5))], static=True)
    w.write([transform(at(0.0), 'base', 'camera', (0.0, 0.0, 0.4))], static=True)


def trees(w, rng):
    for k in range(10):
        w.write([transform(at(k), 'odom', 'base', (k, 0.0, 0.0)),
                 transform(at(k + 0.5), 'odom2', 'base2', (0.0, k, 0.0))])
    # a loop: a -> b -> c -> a
    w.write([transform(at(1.0), 'a', 'b'), transform(at(1.0), 'b', 'c'), transform(at(1.0), 'c', 'a')])
    w.write([transform(at(1.0), 'c', 'd')])
    # 1003 static links in a chain: deeper than tf2 walks
    w.write([transform(rospy.Time(0), 'chain%d' % i, 'chain%d' % (i + 1), (0.001, 0.0, 0.0))
             for i in range(1003)], static=True)
    w.write([transform(at(3.0), 'base', 'once', (1.0, 1.0, 1.0))])
    w.write([transform(rospy.Time(0), 'base', 'zero', (2.0, 0.0, 0.0))])
    w.write([transform(at(4.0), 'base', 'zero', (3.0, 0.0, 0.0))])


def odd_stamps(w, rng):
    w.write([transform((T0, 1500000000), 'odom', 'base', (1.0, 0.0, 0.0))])
    w.write([transform((T0 + 2, 999999999), 'odom', 'base', (2.0, 0.0, 0.0))])
    w.write([transform((T0 + 3, 0), 'odom', 'base', (3.0, 0.0, 0.0))])
    w.write([transform((T0 + 3, 1), 'odom', 'base', (4.0, 0.0, 0.0))])
    w.write([transform((T0 + 3, 2), 'odom', 'base', (5.0, 0.0, 0.0))])
    top = 2 ** 32 - 1
    w.write([transform((top - 100, 0), 'odom', 'late', (1.0, 0.0, 0.0))])
    w.write([transform((top - 50, 0), 'odom', 'late', (2.0, 0.0, 0.0))])
    w.write([transform((top, 999999999), 'odom', 'last', (2.0, 0.0, 0.0))])
    w.write([transform((1, 0), 'odom', 'early', (1.0, 0.0, 0.0))])
    w.write([transform((2, 0), 'odom', 'early', (2.0, 0.0, 0.0))])


CASES = [duplicate_stamps, out_of_order, quaternions, large_rotations, static_twice,
         leading_slashes, parent_changes, trees, odd_stamps]


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--out-dir', default=os.path.join(REPO, 'artifacts', 'tf_parity'))
    args = p.parse_args()
    os.makedirs(args.out_dir, exist_ok=True)
    rng = np.random.RandomState(27)
    for case in CASES:
        path = os.path.join(args.out_dir, case.__name__ + '.bag')
        w = Writer(path + '.active')
        case(w, rng)
        w.close()
        os.replace(path + '.active', path)
        print('wrote', path)


if __name__ == '__main__':
    main()
