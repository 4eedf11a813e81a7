"""subt_scoring: score SLAM by surveyed artifact positions (SubT-Tunnel, ICRA 2020).

The modules under this package are ROS-free except `ros_conversions`; see the
package README for the layering.
"""



def __getattr__(name):
    """`subt_scoring.__version__`: package.xml's <version>, the one place it is written,
    as the C++ core's build read it into the compiled modules (cpp/CMakeLists.txt, in
    the catkin and the pip build alike): what every results file, report and JUnit file
    says made it. Looked up on first use, so `import subt_scoring` loads no module."""
    if name == '__version__':
        from ._umeyama import __version__ as version
        globals()['__version__'] = version
        return version
    raise AttributeError('module %r has no attribute %r' % (__name__, name))
