"""The pip install (pyproject.toml: scikit-build-core + pybind11 on cpp/), with no ROS,
gives the catkin build's numbers, number for number.

The sdist is built from this checkout (`python -m build --sdist`), the wheel from that
sdist (`pip wheel`: what is not in the sdist cannot be in the wheel), and the wheel is
installed into two venvs made by `/usr/bin/python3 -m venv` WITHOUT system site packages,
one with numpy<2 and one with numpy>=2, and run with an environment of nothing but PATH
and HOME. In each:

- the compiled modules link no ROS library (ldd), and rospy, rosbag, genpy, tf2_py and
  ROS message packages are not importable;
- `subt_score --version` is package.xml's version, `python -m subt_scoring --help` runs;
- `subt_score sample sample_sr --out D` writes the bytes make bags writes;
- `subt_score score` on that sample, on ROS 1 copies of it compressed bz2 and lz4 (by
  rosbag itself), on rosbag2 sqlite3 and MCAP conversions (rosbags-convert, as
  test_rosbag2), and on sr_B_loop with its SLAM's final path (`--posterior-topic`);
  `subt_score map` on the map bag; `subt_score export-tum`; `subt_score table`: the same
  results JSON, TUM file and table, byte for byte, as this checkout's catkin build's
  `subt_score` (the private .ws/, the test process's own environment) on the same files;
- `subt_score sweep` of recorded SLAM outputs (a SLAM bag, TUM files; playback: false):
  the same table.csv and every cell's results.json as the catkin build's sweep.

Cached under .ws/pip/ (so a second run costs little): pip's download and wheel cache,
the tool venv that builds the sdist, and the built wheel, kept per content of the sdist
(its files' bytes, not its time stamps). Run it with the private .ws/ built, bags made
and sourced (make test, make workspace).
"""

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile

import progress  # (test/progress.py: no deadline, a stall)
import pytest
import recorded_outputs  # (test/recorded_outputs.py: a SLAM bag and TUM files)
from catkin_pkg.package import parse_package

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
ART = os.path.join(ROOT, 'artifacts')
GT = os.path.join(ROOT, 'ground_truth')
CACHE = os.path.join(ROOT, '.ws', 'pip')
VERSION = parse_package(os.path.join(ROOT, 'package.xml')).version
SYSTEM_PATH = '/usr/sbin:/usr/bin:/sbin:/bin'
CLI = os.path.join(ROOT, 'scripts', 'subt_score')
CONVERT = os.path.join(os.path.dirname(sys.executable), 'rosbags-convert')
NUMPY = {'numpy1': 'numpy<2', 'numpy2': 'numpy>=2'}
ROS_MODULES = ('rospy', 'rosbag', 'genpy', 'tf2_py', 'tf2_ros', 'tf2_msgs', 'geometry_msgs',
               'sensor_msgs', 'nav_msgs', 'roslz4')


def md5(path):
    with open(path, 'rb') as f:
        return hashlib.md5(f.read()).hexdigest()


def run(argv, env=None, cwd=None):
    """argv run to its end (progress.run: no deadline, a stall); its output in the
    assertion when it fails."""
    p = progress.run(argv, env=env, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                     text=True)
    assert p.returncode == 0, '%s:\n%s' % (' '.join(argv), p.stdout[-4000:])
    return p.stdout


def pip_env(home):
    """What a user without ROS has: PATH and HOME; pip's cache is the test's."""
    return {'PATH': SYSTEM_PATH, 'HOME': home, 'LANG': 'C.UTF-8',
            'PIP_CACHE_DIR': os.path.join(CACHE, 'cache'), 'PIP_DISABLE_PIP_VERSION_CHECK': '1'}


def sdist_key(sdist):
    """The sdist's content (member names and bytes), not its time stamps."""
    h = hashlib.sha256()
    with tarfile.open(sdist) as t:
        for m in sorted(t.getmembers(), key=lambda m: m.name):
            h.update(m.name.split('/', 1)[-1].encode() + b'\0')
            if m.isfile():
                h.update(t.extractfile(m).read())
    return h.hexdigest()[:16]


@pytest.fixture(scope='module')
def wheel(tmp_path_factory):
    """The wheel built from the checkout's sdist (cached per sdist content)."""
    home = str(tmp_path_factory.mktemp('home'))
    env = pip_env(home)
    tools = os.path.join(CACHE, 'tools')
    if not os.path.exists(os.path.join(tools, '.installed')):
        shutil.rmtree(tools, ignore_errors=True)
        run(['/usr/bin/python3', '-m', 'venv', tools], env=env)
        run([os.path.join(tools, 'bin', 'pip'), 'install', 'build'], env=env)
        open(os.path.join(tools, '.installed'), 'w').close()
    dist = str(tmp_path_factory.mktemp('dist'))
    run([os.path.join(tools, 'bin', 'python'), '-m', 'build', '--sdist', '--outdir', dist, ROOT],
        env=env)
    sdist = os.path.join(dist, 'subt_scoring-%s.tar.gz' % VERSION)
    assert os.path.exists(sdist), os.listdir(dist)
    with tarfile.open(sdist) as t:
        names = {m.name.split('/', 1)[-1] for m in t.getmembers()}
    # what the wheel needs and nothing of the catkin package's tests or data
    for need in ('pyproject.toml', 'package.xml', 'pip/CMakeLists.txt', 'cpp/CMakeLists.txt',
                 'cpp/src/bag_reader.cpp', 'src/subt_scoring/bags/ros1_writer.py',
                 'ground_truth/gt_sr_B.txt'):
        assert need in names, need
    assert not any(n.startswith(('test/', 'artifacts/', '.ws/', 'launch/')) for n in names)
    # (kept beside the cache for the missing-package cases)
    os.makedirs(os.path.join(CACHE, 'sdist'), exist_ok=True)
    shutil.copyfile(sdist, os.path.join(CACHE, 'sdist', os.path.basename(sdist)))
    cached = os.path.join(CACHE, 'wheels', sdist_key(sdist))
    if not os.path.isdir(cached) or not os.listdir(cached):
        os.makedirs(CACHE, exist_ok=True)
        partial = cached + '.partial'
        shutil.rmtree(partial, ignore_errors=True)
        run([os.path.join(tools, 'bin', 'pip'), 'wheel', '--no-deps', '--wheel-dir', partial,
             sdist], env=env)
        shutil.rmtree(cached, ignore_errors=True)
        os.replace(partial, cached)
    wheels = [os.path.join(cached, w) for w in os.listdir(cached) if w.endswith('.whl')]
    assert len(wheels) == 1, wheels
    return wheels[0]


@pytest.fixture(scope='module', params=sorted(NUMPY))
def venv(request, wheel, tmp_path_factory):
    """A venv without system site packages with the wheel and numpy 1 or 2:
    {'bin': its bin folder, 'env': the environment to run it in, 'numpy': its version}."""
    home = str(tmp_path_factory.mktemp('home_' + request.param))
    env = pip_env(home)
    prefix = os.path.join(home, 'venv')
    run(['/usr/bin/python3', '-m', 'venv', prefix], env=env)
    run([os.path.join(prefix, 'bin', 'pip'), 'install', wheel, NUMPY[request.param]], env=env)
    numpy = run([os.path.join(prefix, 'bin', 'python'), '-c',
                 'import numpy; print(numpy.__version__)'], env=env).strip()
    assert numpy.startswith('1.' if request.param == 'numpy1' else '2.'), numpy
    return {'bin': os.path.join(prefix, 'bin'), 'env': env, 'numpy': numpy, 'home': home}


def pip_cli(venv, *args):
    """The pip install's console script `subt_score`."""
    return run([os.path.join(venv['bin'], 'subt_score')] + [str(a) for a in args],
               env=venv['env'])


def catkin_cli(*args):
    return run([sys.executable, CLI] + [str(a) for a in args])


@pytest.fixture(scope='module')
def inputs(tmp_path_factory):
    """The bags both builds score: the sample in ROS 1 (uncompressed, bz2 and lz4, the
    last two by rosbag), rosbag2 sqlite3 and MCAP (rosbags-convert)."""
    import rosbag
    bag = os.path.join(ART, 'sample_sr.bag')
    if not os.path.exists(bag):
        pytest.fail('%s is made by make bags' % bag)
    if not os.path.exists(CONVERT):
        pytest.fail('rosbags-convert is not installed (requirements.txt)')
    out = tmp_path_factory.mktemp('inputs')
    bags = {'ros1': bag}
    with rosbag.Bag(bag) as src:
        records = list(src.read_messages(raw=True, return_connection_header=True))
    for compression in ('bz2', 'lz4'):
        path = str(out / ('sample_sr_%s.bag' % compression))
        types = {}
        with rosbag.Bag(path, 'w', compression=compression, chunk_threshold=256 * 1024) as dst:
            for topic, raw, t, header in records:
                msgtype, data, md5sum, _, _ = raw
                types.setdefault(msgtype, type('T', (), {
                    '_md5sum': md5sum, '_full_text': header['message_definition']}))
                dst.write(topic, (msgtype, data, md5sum, types[msgtype]), t, raw=True,
                          connection_header=header)
        bags[compression] = path
    for storage in ('sqlite3', 'mcap'):
        dst = str(out / ('sample_sr_%s' % storage))
        run([CONVERT, '--src', bag, '--dst', dst, '--dst-storage', storage])
        bags[storage] = dst
    return bags


def same_json(a, b):
    with open(a) as f, open(b) as g:
        x, y = json.load(f), json.load(g)
    # (NaN as its JSON text: equal to itself)
    assert json.dumps(x, sort_keys=True) == json.dumps(y, sort_keys=True), (a, b)


def test_no_ros_in_the_venv(venv):
    site = run([os.path.join(venv['bin'], 'python'), '-c',
                'import os, subt_scoring; print(os.path.dirname(subt_scoring.__file__))'],
               env=venv['env']).strip()
    assert site.startswith(venv['home']), site
    modules = [os.path.join(site, f) for f in os.listdir(site) if f.endswith('.so')]
    assert len(modules) == 3, modules
    for module in modules:
        libraries = [line.split()[0] for line in run(['ldd', module]).splitlines() if line.strip()]
        for library in libraries:
            assert not re.search(r'ros|tf2|console_bridge|boost', library), (module, library)
    probe = ('import importlib.util as u; print(" ".join(m for m in %r if u.find_spec(m)))'
             % (ROS_MODULES,))
    assert run([os.path.join(venv['bin'], 'python'), '-c', probe], env=venv['env']).strip() == ''


def test_version_and_module_entry(venv):
    assert pip_cli(venv, '--version').strip() == 'subt_score %s' % VERSION
    out = run([os.path.join(venv['bin'], 'python'), '-m', 'subt_scoring', '--help'],
              env=venv['env'])
    assert 'usage: ' in out and 'sample' in out


def test_pip_agrees_with_catkin_number_for_number(venv, inputs, tmp_path):
    sample = tmp_path / 'sample'
    out = pip_cli(venv, 'sample', 'sample_sr', '--out', sample)
    assert md5(sample / 'sample_sr.bag') == md5(os.path.join(ART, 'sample_sr.bag'))
    assert 'subt_score score --bag %s' % (sample / 'sample_sr.bag') in out
    fid, art = os.path.join(GT, 'fiducials_sr.txt'), os.path.join(ART, 'sample_sr.bag.artifacts')
    common = ['--odom-only', '--fiducials', fid, '--artifacts', art,
              '--ground-truth', os.path.join(GT, 'gt_sr_B.txt')]
    cases = {'sample': [str(sample / 'sample_sr.bag')]}
    cases.update({name: [path] for name, path in inputs.items()})
    results = []
    for name, bags in sorted(cases.items()):
        args = ['score'] + [a for b in bags for a in ('--bag', b)] + common
        pip_json, catkin_json = tmp_path / ('pip_%s.json' % name), tmp_path / ('catkin_%s.json' % name)
        pip_cli(venv, *args, '--json', pip_json)
        catkin_cli(*args, '--json', catkin_json)
        same_json(pip_json, catkin_json)
        results.append(pip_json)
    # sr_B_loop rescored with its SLAM's final path (a nav_msgs/Path read with no ROS)
    loop = ['score', '--bag', os.path.join(ART, 'sr_B_loop.bag'), '--odom-only',
            '--posterior-topic', '/sim_slam/path', '--fiducials', fid,
            '--artifacts', os.path.join(ART, 'sr_B_loop.bag.artifacts'),
            '--ground-truth', os.path.join(GT, 'gt_sr_B.txt')]
    pip_cli(venv, *loop, '--json', tmp_path / 'pip_loop.json')
    catkin_cli(*loop, '--json', tmp_path / 'catkin_loop.json')
    same_json(tmp_path / 'pip_loop.json', tmp_path / 'catkin_loop.json')
    # the map half: the map bag's partial maps on the course's survey cloud
    map_args = ['map', '--cloud-bag', os.path.join(ART, 'sample_sr_map.bag'), '--cloud-topic',
                '/slam/map', '--bag', os.path.join(ART, 'sample_sr_map.bag'), '--odom-only',
                '--fiducials', fid, '--artifacts', art,
                '--ground-truth-cloud', os.path.join(ART, 'sr_course_cloud.pcd')]
    pip_cli(venv, *map_args, '--json', tmp_path / 'pip_map.json')
    catkin_cli(*map_args, '--json', tmp_path / 'catkin_map.json')
    same_json(tmp_path / 'pip_map.json', tmp_path / 'catkin_map.json')
    tum = ['export-tum', '--bag', inputs['ros1'], '--odom-only', '--fiducials', fid,
           '--artifacts', art]
    pip_cli(venv, *tum, '-o', tmp_path / 'pip.tum')
    catkin_cli(*tum, '-o', tmp_path / 'catkin.tum')
    assert md5(tmp_path / 'pip.tum') == md5(tmp_path / 'catkin.tum')
    table = ['table'] + ['%s=%s' % (r, r.stem) for r in results] + ['--format', 'csv']
    assert pip_cli(venv, *table) == catkin_cli(*table)


def test_pip_sweeps_recorded_outputs_as_catkin(venv, tmp_path):
    """Table I of recorded outputs, no playback: the pip install's sweep (no rospkg,
    roslaunch or roscore there) and the catkin build's give the same table and JSON."""
    fid = os.path.join(GT, 'fiducials_sr.txt')

    def export_tum(bag, tum):
        catkin_cli('export-tum', '--bag', bag, '--odom-only', '--fiducials', fid,
                   '--artifacts', bag + '.artifacts', '-o', tum)
    outputs = recorded_outputs.make_outputs(tmp_path, os.path.join(ART, 'sample_sr.bag'),
                                            os.path.join(ART, 'sr_B_loop.bag'), export_tum)
    manifest = tmp_path / 'recorded.yaml'
    manifest.write_text(recorded_outputs.MANIFEST.format(
        sample=os.path.join(ART, 'sample_sr.bag'), loop=os.path.join(ART, 'sr_B_loop.bag'),
        **outputs))
    pip_cli(venv, 'sweep', manifest, '--jobs', '2', '--out', tmp_path / 'pip')
    catkin_cli('sweep', manifest, '--jobs', '2', '--out', tmp_path / 'catkin')
    with open(tmp_path / 'pip' / 'table.csv') as f, open(tmp_path / 'catkin' / 'table.csv') as g:
        pip_table, catkin_table = f.read(), g.read()
    assert pip_table == catkin_table and pip_table.count('\n') == 11, pip_table
    cells = sorted(os.path.relpath(os.path.join(d, 'results.json'), tmp_path / 'catkin')
                   for d, _, files in os.walk(tmp_path / 'catkin') if 'results.json' in files)
    assert len(cells) == 5, cells
    for cell in cells:
        same_json(tmp_path / 'pip' / cell, tmp_path / 'catkin' / cell)


@pytest.mark.parametrize('define, env, install', [
    ('CMAKE_DISABLE_FIND_PACKAGE_Eigen3=TRUE', {}, 'libeigen3-dev'),
    ('CMAKE_DISABLE_FIND_PACKAGE_BZip2=TRUE', {}, 'libbz2-dev'),
    ('SUBT_SCORING_LZ4_INCLUDE_DIR=/nonexistent', {}, 'liblz4-dev'),
    (None, {'CXX': '/nonexistent/g++'}, 'g++'),
])
def test_pip_says_in_one_line_what_to_install(wheel, tmp_path, define, env, install):
    """A build of the sdist without Eigen, libbz2, liblz4 or a C++ compiler (each hidden
    from CMake) stops with one line, in pip's output, naming the package to install."""
    sdist = os.path.join(CACHE, 'sdist', 'subt_scoring-%s.tar.gz' % VERSION)
    env = dict(pip_env(str(tmp_path)), **env)
    argv = [os.path.join(CACHE, 'tools', 'bin', 'pip'), 'wheel', '--no-deps', '--wheel-dir',
            str(tmp_path / 'out'), sdist]
    if define:
        argv.insert(3, '--config-settings=cmake.define.' + define)
    p = progress.run(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert p.returncode != 0, p.stdout[-3000:]
    said = [line.strip() for line in p.stdout.splitlines() if 'subt_scoring: ' in line
            and 'install' in line]
    assert len(said) == 1 and re.search(r'install %s(?![\w-])' % re.escape(install), said[0]), \
        p.stdout[-3000:]
