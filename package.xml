<?xml version="1.0"?>
<package format="3">
  <name>subt_scoring</name>
  <version>0.1.0</version>
  <description>
    Scores a SLAM system the way the SubT-Tunnel paper ("Test Your SLAM!", ICRA 2020)
    and the DARPA Subterranean Challenge do: by how close a robot's mapped artifact
    reports land to professionally surveyed positions. Aligns the SLAM map to the
    surveyed DARPA frame on the entrance fiducials (Umeyama), scores coded artifact
    reports while a bag plays, draws them in rviz, and writes the paper's Table I.
  </description>
  <maintainer email="subt-scoring@example.org">subt_scoring maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <build_depend>message_generation</build_depend>
  <build_depend>eigen</build_depend>
  <build_depend>pybind11-dev</build_depend>
  <build_depend>python3-dev</build_depend>

  <depend>roscpp</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_msgs</depend>
  <depend>roslz4</depend>
  <build_depend>bzip2</build_depend>

  <exec_depend>message_runtime</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>rosgraph</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rviz</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- record:= and subt_score sweep: rosnode stops the recorder, rospkg finds the package,
       roslaunch runs each cell (pip-only: genz-icp, ray in requirements.txt) -->
  <exec_depend>rosnode</exec_depend>
  <exec_depend>python3-rospkg</exec_depend>
  <exec_depend>roslaunch</exec_depend>
  <!-- coding_node (and the LiDAR adapters): camera messages, their synchroniser,
       JPEG/PNG/compressedDepth decoding -->
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>message_filters</exec_depend>
  <exec_depend>python3-opencv</exec_depend>

  <test_depend>rostest</test_depend>
  <test_depend>rosunit</test_depend>
  <test_depend>gtest</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- the coding tests: cv_bridge decodes the generated camera messages independently,
       the browser rostest reads /rosout -->
  <test_depend>cv_bridge</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
</package>
