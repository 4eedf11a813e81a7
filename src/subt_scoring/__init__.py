"""subt_scoring: score SLAM by surveyed artifact positions (SubT-Tunnel, ICRA 2020).

The modules under this package are ROS-free except `ros_conversions`; see the
package README for the layering.
"""

#: The package's version, as package.xml gives it (test_provenance checks they agree):
#: what every results file, report and JUnit file says made it.
__version__ = '0.1.0'
