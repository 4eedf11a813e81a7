"""The package's import graph: ROS only in `ros/`, and no import from a lower layer to a
higher one (doc/architecture.md draws the layers).

Every module of src/subt_scoring is parsed (its AST: imports inside functions count too;
scripts/ is not looked at: the nodes are ROS shells by design). An import of
`subt_scoring.X` is placed in the layer of X's folder (a top-level module such as
`errors` is in `base`); a module may import its own layer and those below it.
"""

import ast
import os

import pytest

SRC = os.path.join(os.path.dirname(__file__), '..', '..', 'src')
PACKAGE = os.path.join(SRC, 'subt_scoring')

#: The layers, lowest first: a module may import its own layer and the ones before it.
#: `base` is the package's top level (errors, atomic, formats, the C++ modules _umeyama,
#: _bag_tf, _cloud_io). ros sits below sim because the generators still write ROS bags
#: with ros_conversions' messages (issue 27 gives them a ROS-free writer).
LAYERS = ('base', 'core', 'bags', 'offline', 'maps', 'online', 'coding', 'ros', 'sim', 'cli')

#: Imports that make a module ROS-bound: allowed in `ros/` only.
ROS_PACKAGES = ('rospy', 'tf2_ros', 'tf2_py', 'rosbag', 'genpy', 'roslib', 'roslz4', 'rostest', 'tf',
                'rosgraph', 'rosservice', 'rostopic', 'message_filters', 'actionlib',
                'subt_scoring.msg', 'subt_scoring.srv')
ROS_SUFFIXES = ('_msgs', '_srvs')  # geometry_msgs, sensor_msgs, std_srvs ...

#: Modules outside ros/ that may still import ROS, each until the issue that ends it
#: (none now: the camera generator's messages are bags.ros1_messages', its lz4 chunks
#: the C++ core's liblz4).
ROS_EXEMPT = {}


def modules():
    """(module name, path) of every module under src/subt_scoring."""
    for root, dirs, files in os.walk(PACKAGE):
        dirs[:] = sorted(d for d in dirs if d != '__pycache__')
        for name in sorted(files):
            if name.endswith('.py'):
                path = os.path.join(root, name)
                parts = os.path.relpath(path, SRC)[:-3].split(os.sep)
                if parts[-1] == '__init__':
                    parts.pop()
                yield '.'.join(parts), path


def imported(module, source, is_package=False):
    """(absolute module name, line) of every import in `source` (module `module`);
    `from P import N` gives P.N where that is a module of the package, else P."""
    package = module if is_package else module.rpartition('.')[0]
    known = {m for m, _ in modules()}
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split('.')[:len(package.split('.')) - node.level + 1]
                target = '.'.join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            for alias in node.names:
                sub = target + '.' + alias.name
                yield (sub if sub in known else target), node.lineno


def layer_of(module):
    """The layer of a module of the package (None for one outside it)."""
    parts = module.split('.')
    if parts[0] != 'subt_scoring':
        return None
    if len(parts) == 1:
        return 'base'
    if parts[1] == '__main__':
        return 'cli'
    if parts[1] in LAYERS:
        return parts[1]
    if os.path.isdir(os.path.join(PACKAGE, parts[1])):
        return parts[1]  # a folder the table does not place: test_every_folder_is_a_layer
    return 'base'


def is_ros(target):
    top = target.split('.')[0]
    return (any(target == p or target.startswith(p + '.') for p in ROS_PACKAGES)
            or top.endswith(ROS_SUFFIXES))


def exempt(module, target):
    top = target.split('.')[0]
    return any((module == m or module.startswith(m + '.')) and top in allowed
               for m, allowed in ROS_EXEMPT.items())


#: Upward imports by name: the package's own __init__ hands out the Python API
#: (`subt_scoring.score`, loaded on first use by its module __getattr__), nothing else.
API_EXPORTS = {'subt_scoring': ('subt_scoring.offline.api',)}


def offences(module, source, is_package=False):
    """What is wrong with the imports of `module`, one line each."""
    found = []
    here = layer_of(module)
    for target, line in imported(module, source, is_package):
        if is_ros(target):
            if here != 'ros' and not exempt(module, target):
                found.append('%s:%d imports %s (ROS outside ros/)' % (module, line, target))
            continue
        there = layer_of(target)
        if there is None or there not in LAYERS or here not in LAYERS:
            continue
        if LAYERS.index(there) > LAYERS.index(here) and target not in API_EXPORTS.get(module, ()):
            found.append('%s:%d imports %s (%s is above %s)' % (module, line, target, there, here))
        if target.startswith('scripts'):
            found.append('%s:%d imports %s (a script)' % (module, line, target))
    return found


def test_no_module_imports_ros_outside_ros_or_a_higher_layer():
    found = []
    for module, path in modules():
        with open(path) as f:
            found += offences(module, f.read(), path.endswith('__init__.py'))
    assert not found, '\n'.join(found)


def test_every_folder_is_a_layer_whose_docstring_says_what_it_may_import():
    for name in sorted(os.listdir(PACKAGE)):
        init = os.path.join(PACKAGE, name, '__init__.py')
        if not os.path.isfile(init):
            continue
        assert name in LAYERS, '%s/ is in no layer of test_layering.LAYERS' % name
        with open(init) as f:
            doc = ast.get_docstring(ast.parse(f.read()))
        first = (doc or '').split('\n\n')[0]
        assert 'import' in first, ('%s/__init__.py: the first line of its docstring says what '
                                   'it holds and what it may import' % name)


@pytest.mark.parametrize('module, source, expected', [
    ('subt_scoring.core.geometry', 'import rospy', 'ROS outside ros/'),
    ('subt_scoring.offline.plots', 'def f():\n    from geometry_msgs.msg import Point',
     'ROS outside ros/'),
    ('subt_scoring.core.results', 'from .. import ros', 'ros is above core'),
    ('subt_scoring.bags.typed', 'from ..maps import metrics', 'maps is above bags'),
    ('subt_scoring.offline.check', 'from subt_scoring.online import live', 'online is above'),
    ('subt_scoring.bags.ros1', 'import rospy', 'ROS outside ros/'),
    ('subt_scoring.sim.camera', 'import genpy', 'ROS outside ros/'),
    ('subt_scoring.bags.ros1_writer', 'def f():\n    import roslz4', 'ROS outside ros/'),
])
def test_the_check_sees_an_upward_or_ros_import(module, source, expected):
    """The checker itself: a forbidden import in a made-up module is reported."""
    found = offences(module, source)
    assert len(found) == 1 and expected in found[0], found


@pytest.mark.parametrize('module, source', [
    ('subt_scoring.ros.ros_conversions', 'import rospy\nfrom ..core import geometry'),
    ('subt_scoring.maps.evaluation', 'from ..offline import offline\nfrom ..core import cloud'),
    ('subt_scoring.sim.camera', 'from ..bags import ros1_messages'),
    ('subt_scoring.cli.score', 'from ..sim import run\nimport numpy'),
])
def test_the_check_lets_a_downward_import_pass(module, source):
    assert offences(module, source) == []
