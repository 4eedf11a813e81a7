"""subt_scoring: score SLAM by surveyed artifact positions (SubT-Tunnel, ICRA 2020).

Layers, lowest first; a module imports its own layer and those below it, never one
above (test/unit/test_layering.py checks it; doc/architecture.md explains it):

  base     errors, atomic, formats and the C++ modules (_umeyama, _bag_tf, _cloud_io)
  core     what online and offline scoring share: geometry, alignment, scoring, session
  bags     bag readers and PointCloud2 decoding
  offline  recorded runs: TF from bags, offline scoring, sweeps, check, report, plots
  maps     map scoring (coverage, deviation)
  online   the live run's decisions, without ROS
  coding   the coding web page's core
  ros      the only modules that import rospy, tf2_ros or ROS messages
  sim      the simulated runs (their ROS 1 bags written by bags.ros1_writer, no ROS)
  cli      `subt_score` (python -m subt_scoring)
"""



def __getattr__(name):
    """`subt_scoring.score(...)`: the Python API (offline.api.score: a recorded run
    scored as `subt_score score` scores it, the results as a dict).

    `subt_scoring.__version__`: package.xml's <version>, the one place it is written,
    as the C++ core's build read it into the compiled modules (cpp/CMakeLists.txt, in
    the catkin and the pip build alike): what every results file, report and JUnit file
    says made it. Looked up on first use, so `import subt_scoring` loads no module."""
    if name == 'score':  # the Python API (offline.api), imported when first used
        from .offline.api import score
        return score
    if name == '__version__':
        version = _source_tree_version()
        if version is None:
            from ._umeyama import __version__ as version
        globals()['__version__'] = version
        return version
    raise AttributeError('module %r has no attribute %r' % (__name__, name))


def _source_tree_version():
    """package.xml's <version> when this module runs from the source tree (the catkin
    devel space, a checkout on sys.path): read without loading a compiled module, so the
    JSON-only commands (check, report) stay free of them; None elsewhere (an install,
    the wheel: the compiled modules carry it)."""
    import os
    import re
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'package.xml')
    try:
        with open(path, encoding='utf-8') as f:
            text = f.read()
    except OSError:
        return None
    if '<name>subt_scoring</name>' not in text:
        return None
    m = re.search(r'<version>\s*([^<\s]+)\s*</version>', text)
    return m.group(1) if m else None
