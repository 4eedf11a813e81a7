cmake_minimum_required(VERSION 3.10)
project(subt_scoring)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 14)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(catkin REQUIRED COMPONENTS
  roscpp std_msgs geometry_msgs tf2 tf2_ros tf2_msgs message_generation)
find_package(Eigen3 REQUIRED)
find_package(pybind11 REQUIRED)

catkin_python_setup()

add_message_files(FILES FiducialAlignment.msg AlignmentHistory.msg ArtifactReport.msg)
add_service_files(FILES ReportArtifact.srv)
generate_messages(DEPENDENCIES std_msgs geometry_msgs)

catkin_package(
  INCLUDE_DIRS include
  CATKIN_DEPENDS roscpp std_msgs geometry_msgs tf2 tf2_ros message_runtime
  DEPENDS EIGEN3)

include_directories(include ${catkin_INCLUDE_DIRS} ${EIGEN3_INCLUDE_DIR})

# The aligner node: fiducial observations + TF -> darpa <- map.
add_executable(frame_aligner src/frame_aligner.cpp)
add_dependencies(frame_aligner ${PROJECT_NAME}_generate_messages_cpp ${catkin_EXPORTED_TARGETS})
target_link_libraries(frame_aligner ${catkin_LIBRARIES})

# The same Umeyama code for Python (subt_scoring._umeyama), next to the Python package
# in devel space so `import subt_scoring._umeyama` works from devel and install alike.
pybind11_add_module(_umeyama src/umeyama_py.cpp)
set_target_properties(_umeyama PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_PYTHON_DESTINATION})

# Offline scoring's TF buffer, read straight from bags in C++ (subt_scoring._bag_tf).
# bag_reader: a bounds-checked reader of bag files (rosbag's trusts a damaged bag's offsets)
find_package(BZip2 REQUIRED)
find_library(ROSLZ4_LIBRARY roslz4)
find_package(Threads REQUIRED)
# tf_message: the TFMessage decoders (ROS 1 serialization and CDR)
add_library(subt_bag_reader STATIC src/bag_reader.cpp src/tf_message.cpp)
set_target_properties(subt_bag_reader PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(subt_bag_reader ${BZIP2_LIBRARIES} ${ROSLZ4_LIBRARY} Threads::Threads)
pybind11_add_module(_bag_tf src/bag_tf_py.cpp)
target_link_libraries(_bag_tf PRIVATE subt_bag_reader ${catkin_LIBRARIES})
set_target_properties(_bag_tf PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_PYTHON_DESTINATION})

catkin_install_python(PROGRAMS
  scripts/scoring_node scripts/tf_filter scripts/make_sample_run scripts/subt_score
  scripts/slam_replay scripts/coding_node scripts/make_camera_bag scripts/report_client
  scripts/make_lidar_run scripts/kiss_icp_node scripts/genz_icp_node scripts/kiss_slam_node
  scripts/make_team_run
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# the LiDAR odometry adapters' shared rospy node, imported by each from beside it
install(FILES scripts/lidar_odometry.py DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

# The sample run's bag is generated, never committed: build it next to its
# coded-artifacts file so launch files and tests find it with $(find subt_scoring).
set(SAMPLE_BAG ${PROJECT_SOURCE_DIR}/artifacts/sample_sr.bag)
add_custom_command(
  OUTPUT ${SAMPLE_BAG}
  COMMAND ${PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/make_sample_run
          --out-dir ${PROJECT_SOURCE_DIR}/artifacts --bag-only
  DEPENDS ${PROJECT_SOURCE_DIR}/scripts/make_sample_run
          ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/run.py
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  COMMENT "Generating the sample run bag")
add_custom_target(sample_run ALL DEPENDS ${SAMPLE_BAG} ${PROJECT_NAME}_generate_messages_py)
# Fault variants of the sample run for the faults_*.test rostests (artifacts/faults/, git-ignored).
set(FAULT_BAG ${PROJECT_SOURCE_DIR}/artifacts/faults/sample_sr_tf.bag)
add_custom_command(
  OUTPUT ${FAULT_BAG}
  COMMAND ${PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/test/make_fault_bags.py
          --out-dir ${PROJECT_SOURCE_DIR}/artifacts/faults
  DEPENDS ${SAMPLE_BAG} ${PROJECT_SOURCE_DIR}/test/make_fault_bags.py
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  COMMENT "Generating the sample run's fault variants")
add_custom_target(fault_bags ALL DEPENDS ${FAULT_BAG})

install(TARGETS frame_aligner RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(TARGETS _umeyama _bag_tf LIBRARY DESTINATION ${CATKIN_PACKAGE_PYTHON_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY launch config ground_truth artifacts
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION} PATTERN "*.bag" EXCLUDE)

if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(test_umeyama test/test_umeyama.cpp)
  target_link_libraries(test_umeyama ${catkin_LIBRARIES})
  catkin_add_gtest(test_aligner_formats test/test_aligner_formats.cpp)
  target_link_libraries(test_aligner_formats ${catkin_LIBRARIES})

  # the rostest checker runs with the workspace Python (rospy), like the nodes
  catkin_install_python(PROGRAMS test/rostest/check_sample_run.py test/rostest/check_rviz.py test/rostest/check_kill.py
    test/rostest/check_online_offline.py
    DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
  catkin_install_python(PROGRAMS test/rostest/check_sample_run_slam.py
    DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
  find_package(rostest REQUIRED)
  add_rostest(test/rostest/sample_run_odom_only.test DEPENDENCIES frame_aligner sample_run)
  add_rostest(test/rostest/sample_run_faults.test DEPENDENCIES frame_aligner sample_run)
  add_rostest(test/rostest/sample_run_no_map.test DEPENDENCIES frame_aligner sample_run)
  add_rostest(test/rostest/sample_run_rviz.test DEPENDENCIES frame_aligner sample_run)
  add_rostest(test/rostest/sample_run_kill.test DEPENDENCIES frame_aligner sample_run)
  add_rostest(test/rostest/sample_run_rate50.test DEPENDENCIES frame_aligner sample_run)
  add_rostest(test/rostest/online_offline_agree.test DEPENDENCIES frame_aligner sample_run)
  catkin_install_python(PROGRAMS test/rostest/check_live_reports.py
    DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
  add_rostest(test/rostest/live_reports.test DEPENDENCIES frame_aligner sample_run)
  catkin_install_python(PROGRAMS test/rostest/check_report_client.py
    DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
  add_rostest(test/rostest/live_report_client.test DEPENDENCIES frame_aligner sample_run)
  catkin_install_python(PROGRAMS test/rostest/check_faults.py
    DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
  foreach(FAULT tf outlier collinear loop)
    add_rostest(test/rostest/faults_${FAULT}.test DEPENDENCIES frame_aligner sample_run fault_bags)
  endforeach()
  # sr_B_loop with its SLAM-like estimate: its bag is generated (when testing) for this test
  set(SR_B_LOOP_BAG ${PROJECT_SOURCE_DIR}/artifacts/sr_B_loop.bag)
  add_custom_command(
    OUTPUT ${SR_B_LOOP_BAG}
    COMMAND ${PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/make_sample_run
            --run sr_B_loop --out-dir ${PROJECT_SOURCE_DIR}/artifacts --bag-only
    DEPENDS ${PROJECT_SOURCE_DIR}/scripts/make_sample_run
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/run.py
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/runs.py
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/course.py
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    COMMENT "Generating the sr_B_loop bag")
  add_custom_target(sample_run_sr_B_loop ALL DEPENDS ${SR_B_LOOP_BAG})
  add_rostest(test/rostest/sample_run_slam.test
    DEPENDENCIES frame_aligner sample_run sample_run_sr_B_loop)
  # sr_lidar (simulated Ouster) with KISS-ICP as the SLAM: its bag is generated (when
  # testing) for this test, in about a minute
  catkin_install_python(PROGRAMS test/rostest/check_lidar_odometry.py
    DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
  set(SR_LIDAR_BAG ${PROJECT_SOURCE_DIR}/artifacts/sr_lidar.bag)
  add_custom_command(
    OUTPUT ${SR_LIDAR_BAG}
    COMMAND ${PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/make_lidar_run
            --out-dir ${PROJECT_SOURCE_DIR}/artifacts --bag-only
    DEPENDS ${PROJECT_SOURCE_DIR}/scripts/make_lidar_run
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/lidar_run.py
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/lidar.py
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/tunnel.py
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/run.py
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/runs.py
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/course.py
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    COMMENT "Generating the sr_lidar bag (simulated Ouster)")
  add_custom_target(sample_run_sr_lidar ALL DEPENDS ${SR_LIDAR_BAG})
  add_rostest(test/rostest/sample_run_kiss_icp.test
    DEPENDENCIES frame_aligner sample_run_sr_lidar)
  add_rostest(test/rostest/sample_run_genz_icp.test
    DEPENDENCIES frame_aligner sample_run_sr_lidar)
  # sr_team: two robots (chinook, husky) in one run, each with its own map, aligner and
  # coded artifacts: its bag is generated (when testing) for this test, in a few seconds
  catkin_install_python(PROGRAMS test/rostest/check_team_run.py
    DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
  set(SR_TEAM_BAG ${PROJECT_SOURCE_DIR}/artifacts/sr_team.bag)
  add_custom_command(
    OUTPUT ${SR_TEAM_BAG}
    COMMAND ${PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/make_team_run
            --out-dir ${PROJECT_SOURCE_DIR}/artifacts --bag-only
    DEPENDS ${PROJECT_SOURCE_DIR}/scripts/make_team_run
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/team_run.py
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/bagwriting.py
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/run.py
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/runs.py
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    COMMENT "Generating the two-robot sr_team bag")
  add_custom_target(sample_run_sr_team ALL DEPENDS ${SR_TEAM_BAG})
  add_rostest(test/rostest/team_run.test DEPENDENCIES frame_aligner sample_run_sr_team)
  # subt_score sweep on a small manifest, with a local pool and on a local Ray instance
  catkin_install_python(PROGRAMS test/rostest/check_sweep.py
    DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
  add_rostest(test/rostest/sweep.test DEPENDENCIES frame_aligner sample_run)
  # the coding page in headless Chromium: the sample run with its rendered camera bag
  catkin_install_python(PROGRAMS test/rostest/check_coding_browser.py
    DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
  set(SAMPLE_CAMERA_BAG ${PROJECT_SOURCE_DIR}/artifacts/sample_sr_camera.bag)
  add_custom_command(
    OUTPUT ${SAMPLE_CAMERA_BAG}
    COMMAND ${PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/make_camera_bag
            --out-dir ${PROJECT_SOURCE_DIR}/artifacts --run sample_sr
    DEPENDS ${PROJECT_SOURCE_DIR}/scripts/make_camera_bag
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/camera.py
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/run.py
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    COMMENT "Generating the sample run's camera bag")
  add_custom_target(sample_run_camera ALL DEPENDS ${SAMPLE_CAMERA_BAG})
  # one camera window in every colour and depth encoding the coding node reads, for the
  # same rostest (a few seconds)
  set(SAMPLE_CAMERA_ENCODINGS_BAG ${PROJECT_SOURCE_DIR}/artifacts/sample_sr_camera_encodings.bag)
  add_custom_command(
    OUTPUT ${SAMPLE_CAMERA_ENCODINGS_BAG}
    COMMAND ${PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/make_camera_bag
            --out-dir ${PROJECT_SOURCE_DIR}/artifacts --run sample_sr --encodings
    DEPENDS ${PROJECT_SOURCE_DIR}/scripts/make_camera_bag
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/camera.py
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/sim/run.py
            ${PROJECT_SOURCE_DIR}/src/subt_scoring/coding/image_codecs.py
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    COMMENT "Generating the sample run's camera bag in every encoding")
  add_custom_target(sample_run_camera_encodings ALL DEPENDS ${SAMPLE_CAMERA_ENCODINGS_BAG})
  add_rostest(test/rostest/coding_browser.test
    DEPENDENCIES sample_run sample_run_camera sample_run_camera_encodings)
endif()
