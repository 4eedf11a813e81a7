"""package.xml declares what the package uses, and catkin_lint finds nothing wrong.

Every module imported by the nodes and tools (scripts/), the core (src/) and the tests
(test/) is either the standard library, this package, a ROS package or a system package
declared in package.xml by its rosdep key, or pip-only and named in the README with its
install line. The scan reads the sources (ast), so an import inside a function (cv2,
apriltag, kiss_icp: loaded where they are used) counts as much as one at the top.
bench/ is not scanned: it is tooling (evo runs in its own venv, .venv-evo).
"""

import progress  # (test/progress.py: no deadline, a stall)
import ast
import os
import re
import shutil
import subprocess
import sys

import pytest
import rospkg
from catkin_pkg.package import parse_package

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
PACKAGE = 'subt_scoring'

# Python modules that rospack does not know as ROS packages: the rosdep key of each.
SYSTEM_KEYS = {
    'apriltag': 'apriltag',  # the binding; Ubuntu: the ROS package apriltag, Debian: python3-apriltag
    'catkin_pkg': 'python3-catkin-pkg',
    # a ROS package, but Debian installs its package.xml (which rospack finds) only with
    # libcv-bridge-dev, not with the Python module's python3-cv-bridge
    'cv_bridge': 'cv_bridge',
    'cv2': 'python3-opencv',
    'hypothesis': 'python3-hypothesis',
    'matplotlib': 'python3-matplotlib',
    'numpy': 'python3-numpy',
    'open3d': 'python3-open3d',
    'pytest': 'python3-pytest',
    'rospkg': 'python3-rospkg',
    'scipy': 'python3-scipy',
    'yaml': 'python3-yaml',
}
# Modules with no rosdep key: the pip requirement (as pinned in requirements.txt, or
# requirements-slam.txt for KISS-SLAM's own venv) that the README gives with its install
# line.
PIP_ONLY = {'genz_icp': 'genz-icp==0.3.2', 'kiss_icp': 'kiss-icp==1.3.0',
            'kiss_slam': 'kiss-slam==0.0.2', 'ray': 'ray==2.61.0', 'rosbags': 'rosbags==0.11.9'}
# pip-only and imported by tests alone: pinned in requirements.txt, which the README says
# to install for the tests
PIP_TEST_ONLY = {'mcap': 'mcap==1.6.0'}


def python_sources():
    """(path, tier) of every Python file of scripts/, src/ and test/; tier 'run' or 'test'."""
    for top, tier in (('scripts', 'run'), ('src', 'run'), ('test', 'test')):
        for dirpath, dirnames, filenames in os.walk(os.path.join(ROOT, top)):
            dirnames[:] = [d for d in dirnames if d != '__pycache__']
            for name in sorted(filenames):
                path = os.path.join(dirpath, name)
                if name.endswith('.py'):
                    yield path, tier
                elif '.' not in name:
                    with open(path, 'rb') as f:
                        first = f.readline()
                    if first.startswith(b'#!') and b'python' in first:
                        yield path, tier


def imported_modules(path):
    """Top-level names of the absolute imports in a Python file."""
    with open(path, encoding='utf-8') as f:
        tree = ast.parse(f.read(), path)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name.split('.')[0]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module.split('.')[0]


def local_modules():
    """This package, the nodes' shared module (lidar_odometry) and the tests' own helper
    modules (checking, reference, ...), imported from beside the importer."""
    names = {PACKAGE}
    for top in ('scripts', 'test'):
        for dirpath, _, filenames in os.walk(os.path.join(ROOT, top)):
            names.update(n[:-3] for n in filenames if n.endswith('.py'))
    return names


def declared():
    pkg = parse_package(os.path.join(ROOT, 'package.xml'))
    run = {d.name for d in pkg.exec_depends}
    return run, run | {d.name for d in pkg.test_depends}


def ros_packages():
    return set(rospkg.RosPack().list())


def undeclared_imports():
    """'file: imports X (key K), not declared' for each import package.xml lacks."""
    run_keys, test_keys = declared()
    ros = ros_packages()
    local = local_modules()
    problems = []
    for path, tier in python_sources():
        keys = run_keys if tier == 'run' else test_keys
        where = os.path.relpath(path, ROOT)
        for module in sorted(set(imported_modules(path))):
            if module in sys.stdlib_module_names or module in local or module in PIP_ONLY:
                continue
            if module in PIP_TEST_ONLY and tier == 'test':
                continue
            if module in ros:
                key = module
            elif module in SYSTEM_KEYS:
                key = SYSTEM_KEYS[module]
            else:
                problems.append('%s: imports %s, which is neither a ROS package nor in this '
                                "test's SYSTEM_KEYS or PIP_ONLY: give it its rosdep key"
                                % (where, module))
                continue
            if key not in keys:
                problems.append('%s: imports %s, but package.xml has no %s on %s'
                                % (where, module,
                                   'exec_depend' if tier == 'run' else 'exec_ or test_depend',
                                   key))
    return problems


def test_every_import_is_declared_in_package_xml():
    problems = undeclared_imports()
    assert not problems, '\n'.join(problems)


def test_the_scan_sees_the_ros_and_system_imports():
    """The scan is not vacuous: it finds the nodes' ROS and system imports."""
    found = {m for path, tier in python_sources() if tier == 'run'
             for m in imported_modules(path)}
    assert {'rospy', 'sensor_msgs', 'message_filters', 'cv2', 'matplotlib', 'apriltag',
            'kiss_icp'} <= found
    assert {'sensor_msgs', 'message_filters'} <= ros_packages()


def test_pip_only_modules_are_in_the_readme_with_their_install_line():
    with open(os.path.join(ROOT, 'README.md'), encoding='utf-8') as f:
        readme = f.read()
    pinned = set()
    for name in ('requirements.txt', 'requirements-slam.txt'):
        with open(os.path.join(ROOT, name)) as f:
            pinned.update(line.split('#')[0].strip() for line in f)
    for module, requirement in list(PIP_ONLY.items()) + list(PIP_TEST_ONLY.items()):
        assert requirement in pinned, '%s is not pinned as %s in requirements*.txt' % (
            module, requirement)
    assert 'pip install -r requirements.txt' in readme
    for module, requirement in PIP_ONLY.items():
        assert re.search(r'pip install [^\n`]*%s' % re.escape(requirement), readme), (
            'README.md has no `pip install ... %s` line for %s' % (requirement, module))


def test_catkin_lint_finds_nothing(tmp_path):
    """catkin_lint -W2 (notices included) is clean: every remaining message is ignored in
    CMakeLists.txt by a #catkin_lint pragma with the reason beside it. It looks at a link
    named like the package, since a checkout may be named anything."""
    exe = shutil.which('catkin_lint')
    if exe is None:
        pytest.fail('catkin_lint is not installed (Debian: apt-get install catkin-lint; '
                    'make system installs it)')
    link = tmp_path / PACKAGE
    link.symlink_to(ROOT)
    run = progress.run([exe, '-W2', '--strict', str(link)], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    assert run.returncode == 0, run.stdout
