"""The three ways the package is built and used, each built here and exercised.

1. The private .ws/ of `make build` (per-entry links into the checkout): its install
   space (catkin_make install) holds real files and no test checkers.
2. A user's own workspace, as README.md's "In your own Noetic workspace" says, its
   commands run as written: HOME is a temporary directory (so ~/catkin_ws is one too),
   `<this repository>` is this checkout, whose commit the clone then checks out (what
   is not committed is not tested). The environment is empty but for HOME and a PATH of
   the system directories: /usr/bin/python3 and Debian's packages only, no venv. The
   Debian apt line is not run (make system installed the packages) but checked: every
   package package.xml declares comes with the Debian packages it names. The build makes
   no sample data, and its devel space scores the sample run.
3. That workspace's install space (catkin_make install, the same build), used from an
   unrelated directory with only install/setup.bash sourced: the sample run's bag made
   there with `rosrun subt_scoring make_sample_run`, then `rosrun subt_scoring subt_score
   score` and `roslaunch subt_scoring score.launch` on it give the results of this
   checkout's devel space (the private .ws/, whose results the rostests check against
   the generator's truth).

Run it with the private .ws/ built and sourced (make test, make workspace). It builds
the package once from scratch: about 2 minutes of CPU time.
"""

import json
import math
import os
import re
import socket
import subprocess
import sys

import progress  # (test/progress.py: no deadline, a stall)
import pytest
import rospkg
from catkin_pkg.package import parse_package

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
PKG = 'subt_scoring'
SYSTEM_PATH = '/usr/sbin:/usr/bin:/sbin:/bin'
# package.xml keys that are no ROS package: a file of the Debian package they stand for
KEY_FILES = {
    'bzip2': '/usr/include/bzlib.h',
    'eigen': '/usr/include/eigen3/Eigen/Core',
    'lz4': '/usr/include/lz4frame.h',
    'pybind11-dev': '/usr/include/pybind11/pybind11.h',
}
KEY_MODULES = {'apriltag': 'apriltag', 'python3-matplotlib': 'matplotlib',
               'python3-numpy': 'numpy', 'python3-opencv': 'cv2', 'python3-rospkg': 'rospkg',
               'python3-scipy': 'scipy', 'python3-yaml': 'yaml'}
# the offline and online results agree to this (m, and for every statistic)
TOLERANCE = 1e-6


def readme_blocks():
    """The code blocks of README.md's "In your own Noetic workspace", by what they do."""
    with open(os.path.join(ROOT, 'README.md'), encoding='utf-8') as f:
        text = f.read()
    section = text.split('## In your own Noetic workspace', 1)[1].split('\n## ', 1)[0]
    blocks = re.findall(r'```\n(.*?)```', section, re.S)
    found = {}
    for kind, marker in (('clone', 'git clone'), ('rosdep', 'rosdep install'),
                         ('debian', 'apt-get install'), ('install', 'catkin_make install'),
                         ('devel', 'devel/setup.bash')):
        matching = [b for b in blocks if marker in b]
        assert len(matching) == 1, 'README: %d blocks with %r' % (len(matching), marker)
        found[kind] = matching[0]
    return found


def user_shell(home, script, log, timeout):
    """Run a bash script as a user with nothing sourced; its output goes to LOG."""
    env = {'HOME': home, 'PATH': SYSTEM_PATH, 'LANG': 'C.UTF-8', 'TERM': 'dumb'}
    with open(log, 'w') as out:
        run = progress.run(['bash', '-e', '-c', script], env=env, cwd=home, stdout=out,
                             stderr=subprocess.STDOUT)
    if run.returncode != 0:
        with open(log) as f:
            tail = f.read()[-4000:]
        pytest.fail('exit %d from\n%s\n--- %s (tail):\n%s' % (run.returncode, script, log, tail))


def free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def score_args(share, bag, out):
    return ('score --bag %s --ground-truth %s/ground_truth/gt_sr_B.txt --fiducials '
            '%s/ground_truth/fiducials_sr.txt --artifacts %s/artifacts/sample_sr.bag.artifacts '
            '--odom-only --json %s' % (bag, share, share, share, out))


@pytest.fixture(scope='module')
def user_ws(tmp_path_factory):
    """The README's workspace, built and installed, and the sample run scored in it."""
    blocks = readme_blocks()
    base = tmp_path_factory.mktemp('user')
    home, elsewhere = str(base / 'home'), str(base / 'elsewhere')
    os.makedirs(home)
    os.makedirs(elsewhere)
    commit = subprocess.run(['git', '-C', ROOT, 'rev-parse', 'HEAD'], stdout=subprocess.PIPE,
                            text=True, check=True).stdout.strip()
    clone = blocks['clone'].replace('<this repository>', ROOT)
    source = os.path.join(home, 'catkin_ws', 'src', PKG)
    user_shell(home, clone + '\ngit -C %s checkout -q --detach %s\n' % (source, commit),
               str(base / 'clone.log'), 120)
    user_shell(home, blocks['devel'], str(base / 'devel.log'), 1500)
    bags_after_build = sorted(n for n in os.listdir(os.path.join(source, 'artifacts'))
                              if n.endswith('.bag'))
    port = free_port()
    bag = os.path.join(elsewhere, 'sample_sr.bag')
    user_shell(home, blocks['install'] + '\n'.join([
        '', 'cd %s' % elsewhere,
        'export ROS_MASTER_URI=http://127.0.0.1:%d' % port,
        'share=$(rospack find %s)' % PKG,
        'rosrun %s make_sample_run --out-dir %s --bag-only' % (PKG, elsewhere),
        'rosrun %s subt_score %s' % (PKG, score_args('$share', bag, 'install_offline.json')),
        'roslaunch -p %d %s score.launch bag:=%s odom_only:=true rate:=20 '
        'results:=%s/install_online.json' % (port, PKG, bag, elsewhere), ''
    ]), str(base / 'install.log'), 600)
    user_shell(home, '\n'.join([
        'source ~/catkin_ws/devel/setup.bash', 'cd %s' % elsewhere,
        'rosrun %s subt_score %s' % (PKG, score_args('$(rospack find %s)' % PKG, bag,
                                                     'devel_offline.json')), '']),
        str(base / 'user_devel.log'), 120)
    return {'home': home, 'elsewhere': elsewhere, 'bag': bag,
            'bags_after_build': bags_after_build,
            'install': os.path.join(home, 'catkin_ws', 'install')}


@pytest.fixture(scope='module')
def devel_results(user_ws, tmp_path_factory):
    """The sample run scored by this checkout's devel space (the private .ws/)."""
    try:
        share = rospkg.RosPack().get_path(PKG)
    except rospkg.ResourceNotFound:
        pytest.fail('the private .ws/ is not sourced: run this with make test or make workspace')
    out = str(tmp_path_factory.mktemp('devel') / 'devel.json')
    run = progress.run([sys.executable, os.path.join(ROOT, 'scripts', 'subt_score')]
                         + score_args(share, user_ws['bag'], out).split(),
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert run.returncode == 0, run.stdout
    return load(out)


def load(path):
    assert os.path.exists(path), '%s was not written' % path
    with open(path) as f:
        return json.load(f)


def assert_same(a, b, where='results', skip=()):
    """Equal structure and values, numbers within TOLERANCE."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), '%s: keys %s vs %s' % (
            where, sorted(a), sorted(b) if isinstance(b, dict) else b)
        for k in a:
            if k not in skip:
                assert_same(a[k], b[k], '%s.%s' % (where, k), skip)
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), '%s: %r vs %r' % (where, a, b)
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, '%s[%d]' % (where, i), skip)
    elif isinstance(a, float) and isinstance(b, (int, float)) and not isinstance(b, bool):
        assert math.isclose(a, b, rel_tol=0, abs_tol=TOLERANCE) or (
            math.isnan(a) and math.isnan(b)), '%s: %r vs %r' % (where, a, b)
    else:
        assert a == b, '%s: %r vs %r' % (where, a, b)


def test_user_build_makes_no_sample_data(user_ws):
    assert user_ws['bags_after_build'] == []


def test_user_devel_space_gives_the_devel_results(user_ws, devel_results):
    assert_same(load(os.path.join(user_ws['elsewhere'], 'devel_offline.json')), devel_results)


def test_install_space_offline_gives_the_devel_results(user_ws, devel_results):
    assert_same(load(os.path.join(user_ws['elsewhere'], 'install_offline.json')),
                devel_results)


def test_install_space_roslaunch_gives_the_devel_results(user_ws, devel_results):
    online = load(os.path.join(user_ws['elsewhere'], 'install_online.json'))
    assert devel_results['reports_detail'], 'the sample run has reports'
    for key in ('score', 'reports', 'score_2d', 'rmse', 'min_error', 'max_error', 'rmse_2d',
                'min_error_2d', 'max_error_2d'):
        assert_same(online[key], devel_results[key], key)
    for x, y in zip(online['reports_detail'], devel_results['reports_detail']):
        assert_same(x, y, '%s at %.6f' % (y['label'], y['time']), skip=('reason',))
    assert len(online['reports_detail']) == len(devel_results['reports_detail'])


def no_links(directory):
    return [os.path.join(d, n) for d, dirs, files in os.walk(directory)
            for n in dirs + files if os.path.islink(os.path.join(d, n))]


def assert_installed(prefix):
    share = os.path.join(prefix, 'share', PKG)
    assert no_links(share) == []
    for rel in ('package.xml', 'launch/score.launch', 'launch/code.launch', 'config/subt.rviz',
                'ground_truth/gt_sr_B.txt', 'artifacts/sample_sr.bag.artifacts'):
        assert os.path.isfile(os.path.join(share, rel)), rel
    assert not [n for n in os.listdir(os.path.join(share, 'artifacts')) if n.endswith('.bag')]
    assert not os.path.exists(os.path.join(share, 'artifacts', 'faults'))
    programs = os.listdir(os.path.join(prefix, 'lib', PKG))
    assert {'subt_score', 'scoring_node', 'frame_aligner', 'make_sample_run'} <= set(programs)
    assert not [p for p in programs if p.startswith('check_')], programs


def test_user_install_space_has_real_files_and_no_test_checkers(user_ws):
    assert_installed(user_ws['install'])


def test_private_ws_install_space_has_real_files_and_no_test_checkers():
    ws = os.path.join(ROOT, '.ws')
    if not os.path.isdir(os.path.join(ws, 'build')):
        pytest.fail('the private .ws/ is not built: run this with make test or make workspace')
    env = {k: v for k, v in os.environ.items() if k not in (
        'CMAKE_PREFIX_PATH', 'ROS_PACKAGE_PATH', 'PYTHONPATH', 'LD_LIBRARY_PATH',
        'PKG_CONFIG_PATH', 'ROSLISP_PACKAGE_DIRECTORIES', 'ROS_ROOT', 'ROS_ETC_DIR')}
    run = progress.run(['make', '-C', os.path.join(ws, 'build'), 'install'], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert run.returncode == 0, run.stdout[-4000:]
    assert_installed(os.path.join(ws, 'install'))


def debian_owners(paths):
    """{path: the Debian package that installed it}, in one dpkg -S."""
    real = {p: os.path.realpath(p) for p in paths}
    run = subprocess.run(['dpkg', '-S'] + sorted(set(real.values())), stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    assert run.returncode == 0, run.stdout
    owner = {}
    for line in run.stdout.splitlines():
        package, path = line.split(': ', 1)
        owner[path] = package.split(':')[0]
    return {p: owner[r] for p, r in real.items()}


SYSTEM_ORIGINS = """
import importlib.util, json, sys, sysconfig
origins = {}
for name in sys.argv[1:]:
    spec = importlib.util.find_spec(name)
    origins[name] = spec.origin if spec is not None else None
origins['Python.h'] = sysconfig.get_paths()['include'] + '/Python.h'
print(json.dumps(origins))
"""


def declared_debian_packages():
    """{key: Debian packages of its files} for package.xml's build and run keys, as the
    system's Python (/usr/bin/python3, no venv) finds their modules."""
    pkg = parse_package(os.path.join(ROOT, 'package.xml'))
    ros = rospkg.RosPack()
    keys = sorted({d.name for d in pkg.buildtool_depends + pkg.build_depends
                   + pkg.build_export_depends + pkg.exec_depends})
    modules = [KEY_MODULES.get(k, k) for k in keys if k not in KEY_FILES]
    origins = json.loads(subprocess.run(
        ['/usr/bin/python3', '-c', SYSTEM_ORIGINS] + modules, stdout=subprocess.PIPE,
        env={'PATH': SYSTEM_PATH}, text=True, check=True).stdout)
    paths = {}
    for key in keys:
        if key in KEY_FILES:
            paths[key] = [KEY_FILES[key]]
        elif key in KEY_MODULES:
            paths[key] = [origins[KEY_MODULES[key]]]
        elif key == 'python3-dev':
            paths[key] = [origins['Python.h']]
        else:
            paths[key] = [os.path.join(ros.get_path(key), 'package.xml')]
            if origins.get(key):
                paths[key].append(origins[key])
    owner = debian_owners([p for ps in paths.values() for p in ps])
    return {key: {owner[p] for p in ps} for key, ps in paths.items()}


def test_readme_debian_line_brings_every_declared_dependency():
    line = readme_blocks()['debian'].strip()
    named = line.split('apt-get install', 1)[1].split()
    run = subprocess.run(['apt-cache', 'depends', '--recurse', '--no-recommends', '--no-suggests',
                          '--no-conflicts', '--no-breaks', '--no-replaces', '--no-enhances']
                         + named, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    brought = {ln.strip() for ln in run.stdout.splitlines() if not ln.startswith(' ')}
    missing = {key: sorted(owners - brought)
               for key, owners in declared_debian_packages().items() if owners - brought}
    assert not missing, 'not brought by the README apt line: %s' % missing
    with open(os.path.join(ROOT, 'Makefile')) as f:
        makefile = f.read()
    apt = set(re.search(r'APT_PACKAGES := (.*?)\n\n', makefile, re.S).group(1).split())
    assert set(named) <= apt, 'not in the Makefile apt list: %s' % sorted(set(named) - apt)
