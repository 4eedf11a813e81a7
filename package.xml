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

  <!-- Every key is a rosdep key (Ubuntu 20.04: rosdep install resolves them). What has
       none is pip-only and named in the README with its install line: kiss-icp, genz-icp
       and kiss-slam (the LiDAR SLAM adapters), ray (the Ray back end of subt_score sweep).
       test/unit/test_package.py checks that every module
       the nodes, the core and the tests import is declared here. -->
  <!-- the C++ core (cpp/): bag chunks compressed bz2 (libbz2) and lz4 (liblz4's frame
       API), read without ROS -->
  <build_depend>bzip2</build_depend>
  <build_depend>lz4</build_depend>
  <build_depend>message_generation</build_depend>
  <build_depend>pybind11-dev</build_depend>
  <build_depend>python3-dev</build_depend>
  <!-- the exported headers (umeyama.h, aligner_inputs.h) include Eigen -->
  <build_depend>eigen</build_depend>
  <build_export_depend>eigen</build_export_depend>

  <depend>geometry_msgs</depend>
  <depend>roscpp</depend>
  <depend>std_msgs</depend>
  <depend>tf2</depend>
  <depend>tf2_msgs</depend>
  <depend>tf2_ros</depend>

  <exec_depend>message_runtime</exec_depend>
  <exec_depend>bzip2</exec_depend>
  <exec_depend>lz4</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <!-- bags.ros1_writer's lz4 chunks (the camera encodings test bag only; the pip
       install writes none and bz2 chunks without it) -->
  <exec_depend>roslz4</exec_depend>
  <exec_depend>rosgraph</exec_depend>
  <exec_depend>genpy</exec_depend>
  <exec_depend>message_filters</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rviz</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- record:= and subt_score sweep: rosnode stops the recorder, rospkg finds the package,
       roslaunch runs each cell, yaml reads the sweep's manifest -->
  <exec_depend>rosnode</exec_depend>
  <exec_depend>python3-rospkg</exec_depend>
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- score_gate, the rostest checker a user's .test file runs (doc/ci.md) -->
  <exec_depend>rostest</exec_depend>
  <!-- coding_node, the camera bag: images, depth, JPEG/PNG/compressedDepth decoding,
       solvePnP; tag rendering needs cv2.aruco -->
  <exec_depend>python3-opencv</exec_depend>
  <!-- maps.metrics: the k-d tree of the map and ground-truth clouds (cKDTree) -->
  <exec_depend>python3-scipy</exec_depend>
  <!-- subt_score plot -->
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- the AprilTag detector's Python binding (`from apriltag import apriltag`): on
       Ubuntu the ROS package apriltag carries it, on Debian python3-apriltag -->
  <exec_depend>apriltag</exec_depend>

  <test_depend>rostest</test_depend>
  <!-- the tests read the JUnit files subt_score check writes with catkin_test_results' reader -->
  <test_depend>catkin</test_depend>
  <test_depend>rosunit</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <test_depend>gtest</test_depend>
  <test_depend>python3-catkin-pkg</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- the coding tests: cv_bridge decodes the generated camera messages independently,
       the browser rostest reads /rosout -->
  <test_depend>cv_bridge</test_depend>
  <!-- test_tf_rules.py checks the TF rules against tf2_py's BufferCore itself -->
  <test_depend>tf2_py</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-catkin-lint</test_depend>
  <!-- test_cloud_io.py checks the PCD and PLY readers and writers against open3d's, and
       against PCL's command-line tools (pcl_convert_pcd_ascii_binary, pcl_pcd2ply, ...),
       which have no rosdep key: Debian and Ubuntu ship them as pcl-tools (make system
       installs it). python3-open3d is the one key here rosdep cannot resolve on Ubuntu
       20.04 (its rule is null there and on 24.04; Debian 11, 12 and Ubuntu 22.04 have it):
       there `rosdep install` needs -r, and the open3d tests skip and say why. -->
  <test_depend>python3-open3d</test_depend>
</package>
