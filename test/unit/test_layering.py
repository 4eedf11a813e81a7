"""The core stays ROS-free: only ros_conversions may import rospy or ROS messages."""

import ast
import os

CORE = os.path.join(os.path.dirname(__file__), '..', '..', 'src', 'subt_scoring')
ROS_MODULES = ('rospy', 'tf2_ros', 'geometry_msgs', 'visualization_msgs', 'std_msgs', 'nav_msgs',
               'sensor_msgs', 'tf2_msgs', 'rosgraph', 'subt_scoring.msg')
ALLOWED = {'ros_conversions.py', 'tf_source.py'}  # tf_source: the TF buffer from bags
# the sample-run generator writes bags: rosbag and message classes are its job
GENERATOR_OK = ('rosbag', 'tf2_msgs', 'geometry_msgs', 'sensor_msgs', 'std_msgs', 'nav_msgs', 'rospy')


def imports(path):
    tree = ast.parse(open(path).read(), path)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield ('.' * node.level) + node.module


def test_no_ros_outside_conversions():
    offenders = []
    for root, _, files in os.walk(CORE):
        for name in files:
            if not name.endswith('.py') or name in ALLOWED:
                continue
            path = os.path.join(root, name)
            in_sim = os.path.basename(root) == 'sim'
            for mod in imports(path):
                top = mod.lstrip('.')
                if any(top == m or top.startswith(m + '.') for m in ROS_MODULES):
                    if in_sim and any(top == m or top.startswith(m + '.') for m in GENERATOR_OK):
                        continue
                    offenders.append('%s imports %s' % (os.path.relpath(path, CORE), mod))
    assert not offenders, offenders


def test_core_imports_no_script():
    for root, _, files in os.walk(CORE):
        for name in files:
            if name.endswith('.py'):
                for mod in imports(os.path.join(root, name)):
                    assert not mod.startswith('scripts'), (name, mod)
