#!/usr/bin/env python3
"""A CPU hog for the rostests that must hold beside a busy machine (two of them take
both cores of the 2-core machine the suite is measured on, as `yes > /dev/null` does):
it spins until roslaunch stops it."""

import rospy


def main():
    rospy.init_node('cpu_hog', anonymous=True)
    n = 0
    while not rospy.is_shutdown():
        for _ in range(100000):
            n += 1


if __name__ == '__main__':
    main()
