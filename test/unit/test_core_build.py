"""The C++ core (cpp/) configured on its own, as a build without ROS configures it.

No ROS in its configure step: only the system's compiler, Eigen, libbz2, liblz4,
Python's headers and pybind11, with an environment of nothing but PATH. Each of them
missing stops the step with one line that says what to install. The version it reports
and the one the built modules carry are package.xml's; the modules link no ROS library.
"""

import progress  # (test/progress.py: no deadline, a stall)
import os
import re
import subprocess

import pytest
from catkin_pkg.package import parse_package

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CORE = os.path.join(REPO, 'cpp')
VERSION = parse_package(os.path.join(REPO, 'package.xml')).version


def configure(tmp_path, *args, env=None):
    """cmake on cpp/ alone, with the system Python: (exit code, output)."""
    base = {'PATH': '/usr/bin:/bin', 'HOME': str(tmp_path), 'LANG': 'C.UTF-8'}
    base.update(env or {})
    run = progress.run(['cmake', '-S', CORE, '-B', str(tmp_path / 'build'),
                          '-DPython_EXECUTABLE=/usr/bin/python3'] + list(args),
                         env=base, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return run.returncode, run.stdout


def test_the_core_configures_with_no_ros(tmp_path):
    code, out = configure(tmp_path)
    assert code == 0, out
    assert '-- subt_scoring %s: the C++ core' % VERSION in out
    with open(tmp_path / 'build' / 'CMakeCache.txt') as f:
        cache = f.read()
    for ros in ('catkin', 'rostime', 'roslz4', 'tf2', 'console_bridge', 'roscpp'):
        assert ros not in cache, ros


@pytest.mark.parametrize('args, env, install', [
    (['-DCMAKE_DISABLE_FIND_PACKAGE_Eigen3=TRUE'], {}, 'libeigen3-dev'),
    (['-DCMAKE_DISABLE_FIND_PACKAGE_BZip2=TRUE'], {}, 'libbz2-dev'),
    (['-DSUBT_SCORING_LZ4_INCLUDE_DIR=/nonexistent'], {}, 'liblz4-dev'),
    (['-DCMAKE_DISABLE_FIND_PACKAGE_Python=TRUE'], {}, 'python3-dev'),
    (['-DCMAKE_DISABLE_FIND_PACKAGE_pybind11=TRUE'], {}, 'pybind11-dev'),
    ([], {'CXX': '/nonexistent/g++'}, 'g++'),
])
def test_what_is_missing_is_one_line_naming_its_package(tmp_path, args, env, install):
    code, out = configure(tmp_path, *args, env=env)
    assert code != 0, out
    said = [line.strip() for line in out.splitlines() if 'subt_scoring:' in line]
    assert len(said) == 1, out
    assert said[0].startswith('subt_scoring: ') and re.search(r'install %s(?![\w-])' % re.escape(install),
                                                             said[0]), said[0]


def test_the_modules_carry_the_package_version():
    from subt_scoring import _bag_tf, _cloud_io, _umeyama
    assert _bag_tf.__version__ == _cloud_io.__version__ == _umeyama.__version__ == VERSION


def test_the_modules_link_no_ros_library():
    """What the catkin build's modules load (ldd): libbz2, liblz4, the C/C++ runtime."""
    from subt_scoring import _bag_tf, _cloud_io, _umeyama
    for module in (_bag_tf, _cloud_io, _umeyama):
        run = subprocess.run(['ldd', module.__file__], stdout=subprocess.PIPE, text=True, check=True)
        libraries = [line.split()[0] for line in run.stdout.splitlines() if line.strip()]
        assert libraries, run.stdout
        for library in libraries:
            assert not re.search(r'ros|tf2|console_bridge|boost', library), (module.__name__, library)
    run = subprocess.run(['ldd', _bag_tf.__file__], stdout=subprocess.PIPE, text=True, check=True)
    assert 'liblz4' in run.stdout and 'libbz2' in run.stdout


def compile_flags(build_dir):
    """{module: its CXX_FLAGS} of a configured build of the core."""
    flags = {}
    for module in ('_bag_tf', '_cloud_io', '_umeyama'):
        path = os.path.join(build_dir, 'CMakeFiles', module + '.dir', 'flags.make')
        with open(path) as f:
            flags[module] = re.search(r'^CXX_FLAGS = (.*)$', f.read(), re.M).group(1).split()
    return flags


def test_the_pip_build_compiles_the_core_with_the_catkin_builds_flags(tmp_path):
    """pip/CMakeLists.txt (what pyproject.toml's scikit-build-core configures, Release)
    against the catkin build's own configured core: the same flags on every module,
    among them -O3, -ffp-contract=off, -std=gnu++14 and no -ffast-math."""
    catkin = os.path.join(REPO, '.ws', 'build', 'subt_scoring', 'cpp')
    if not os.path.isdir(catkin):
        pytest.skip('no catkin build in .ws/ (make build)')
    env = {'PATH': '/usr/bin:/bin', 'HOME': str(tmp_path), 'LANG': 'C.UTF-8'}
    run = progress.run(['cmake', '-S', os.path.join(REPO, 'pip'), '-B', str(tmp_path / 'pip'),
                        '-DSKBUILD_PLATLIB_DIR=%s' % (tmp_path / 'wheel'),
                        '-DCMAKE_BUILD_TYPE=Release', '-DPython_EXECUTABLE=/usr/bin/python3'],
                       env=env, stdout=subprocess.PIPE,
                       stderr=subprocess.STDOUT, text=True)
    assert run.returncode == 0, run.stdout
    pip_flags = compile_flags(str(tmp_path / 'pip' / 'cpp'))
    assert pip_flags == compile_flags(catkin)
    for flags in pip_flags.values():
        assert '-O3' in flags and '-ffp-contract=off' in flags and '-std=gnu++14' in flags
        assert not any('fast-math' in f or f == '-Ofast' for f in flags), flags
