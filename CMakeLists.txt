cmake_minimum_required(VERSION 3.10)
project(subt_scoring)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 14)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(catkin REQUIRED COMPONENTS
  geometry_msgs message_generation roscpp std_msgs tf2 tf2_msgs tf2_ros)
find_package(Eigen3 REQUIRED)

catkin_python_setup()

add_message_files(FILES AlignmentHistory.msg ArtifactReport.msg FiducialAlignment.msg MapMetrics.msg
                  PlaybackProgress.msg RunStatus.msg)
add_service_files(FILES FinishMap.srv ReportArtifact.srv)
generate_messages(DEPENDENCIES geometry_msgs std_msgs)

# The exported include path is header-only (umeyama.h, aligner_inputs.h, the core's
# declarations); the core's library (cpp/) is a static one internal to _bag_tf, so there
# is no library to export.
#catkin_lint: ignore missing_export_lib
catkin_package(
  INCLUDE_DIRS cpp/include
  CATKIN_DEPENDS geometry_msgs message_runtime roscpp std_msgs tf2 tf2_ros
  DEPENDS EIGEN3)

include_directories(cpp/include ${catkin_INCLUDE_DIRS} ${EIGEN3_INCLUDE_DIR})

# The C++ core (cpp/CMakeLists.txt: no ROS, the same sources and flags in every build):
# the bag reader, the TF buffer, and the Python modules subt_scoring._umeyama, _bag_tf
# and _cloud_io, written next to the Python package in devel space so `import
# subt_scoring._bag_tf` works from devel and install alike. (catkin_lint skips a
# folder with a project() of its own.)
set(SUBT_SCORING_MODULE_OUTPUT_DIR ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_PYTHON_DESTINATION})
set(SUBT_SCORING_MODULE_INSTALL_DIR ${CATKIN_PACKAGE_PYTHON_DESTINATION})
#catkin_lint: ignore subproject
add_subdirectory(cpp)

# The aligner node: fiducial observations + TF -> darpa <- map, with the core's
# umeyama.h and its flags (subt_scoring::headers).
add_executable(frame_aligner src/frame_aligner.cpp)
add_dependencies(frame_aligner ${PROJECT_NAME}_generate_messages_cpp ${catkin_EXPORTED_TARGETS})
target_link_libraries(frame_aligner ${PROJECT_NAME}_headers ${catkin_LIBRARIES})

catkin_install_python(PROGRAMS
  scripts/coding_node scripts/genz_icp_node scripts/kiss_icp_node scripts/kiss_slam_node
  scripts/make_camera_bag scripts/make_challenge_run scripts/make_course_cloud
  scripts/make_lidar_run scripts/make_sample_run
  scripts/make_team_run scripts/map_scoring
  scripts/report_client scripts/score_gate scripts/scoring_node scripts/slam_replay
  scripts/subt_score scripts/tf_filter
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# the LiDAR odometry adapters' shared rospy node, imported by each from beside it
install(FILES scripts/lidar_odometry.py DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(TARGETS frame_aligner RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# (the core installs its Python modules to SUBT_SCORING_MODULE_INSTALL_DIR)
install(DIRECTORY cpp/include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
# Each directory's contents, from its real path in the private .ws/: there the entries
# are links into the checkout, and CMake installs a link as a link (one that would point
# nowhere). The sample bags, the course clouds and the fault variants and TF cases the
# tests generate (artifacts/faults/, artifacts/tf_parity/) are not installed: generate
# bags with make_sample_run.
foreach(dir artifacts config ground_truth launch)
  set(dir_path ${dir})
  if(IS_SYMLINK "${PROJECT_SOURCE_DIR}/${dir}")
    get_filename_component(dir_path ${PROJECT_SOURCE_DIR}/${dir} REALPATH)
  endif()
  install(DIRECTORY ${dir_path}/ DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/${dir}
    PATTERN "*.bag" EXCLUDE PATTERN "*.bag.active" EXCLUDE PATTERN "*.pcd" EXCLUDE
    PATTERN "*.pcd.active" EXCLUDE PATTERN "faults" EXCLUDE PATTERN "tf_parity" EXCLUDE)
endforeach()

# ---------------------------------------------------------------------------- sample bags
# The sample bags are generated, never committed, and never part of the default build
# (a package build makes no sample data): each is a target outside ALL, next to its
# committed coded-artifacts file so launch files and tests find it with
# $(find subt_scoring). A rostest lists the bag targets it plays in DEPENDENCIES
# (`catkin_make run_tests` makes them); `subt_scoring_bags` makes them all (make test);
# make demo makes its own two.
#
#   subt_generated_bag(TARGET OUTPUT SCRIPT [ARGS arg...] [DEPENDS file-or-bag-target...])
#
# NOT_FOR_TESTS: made by its own target only, not by subt_scoring_bags.
# OUTPUT and SCRIPT are relative to the package; SCRIPT runs with the build's Python from
# the package directory, with ARGS (give paths in them absolute: CMake deletes a custom
# command's output when its command line changes, and the bags made before stay valid
# only as long as it does not). DEPENDS are the sources it reads (the script itself
# is one already) and bag targets it reads the output of.
add_custom_target(${PROJECT_NAME}_bags)
function(subt_generated_bag target output script)
  cmake_parse_arguments(BAG "NOT_FOR_TESTS" "" "ARGS;DEPENDS" ${ARGN})
  # every generator writes its bag with the package's ROS 1 bag writer
  set(files ${PROJECT_SOURCE_DIR}/${script}
    ${PROJECT_SOURCE_DIR}/src/${PROJECT_NAME}/sim/bagwriting.py
    ${PROJECT_SOURCE_DIR}/src/${PROJECT_NAME}/bags/ros1_writer.py
    ${PROJECT_SOURCE_DIR}/src/${PROJECT_NAME}/bags/ros1_messages.py
    ${PROJECT_SOURCE_DIR}/src/${PROJECT_NAME}/bags/ros1_types.py)
  set(bag_targets ${PROJECT_NAME}_generate_messages_py _cloud_io _bag_tf)
  foreach(dep ${BAG_DEPENDS})
    if(TARGET ${dep})
      get_target_property(dep_output ${dep} SUBT_BAG_OUTPUT)
      list(APPEND files ${dep_output})
      list(APPEND bag_targets ${dep})
    else()
      list(APPEND files ${PROJECT_SOURCE_DIR}/${dep})
    endif()
  endforeach()
  # the devel space first: the generators that read or write point clouds need the
  # package's C++ modules (_cloud_io), built there
  add_custom_command(OUTPUT ${PROJECT_SOURCE_DIR}/${output}
    COMMAND ${CMAKE_COMMAND} -E env
      PYTHONPATH=${CATKIN_DEVEL_PREFIX}/${CATKIN_GLOBAL_PYTHON_DESTINATION}:$ENV{PYTHONPATH}
      ${PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/${script} ${BAG_ARGS}
    DEPENDS ${files}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    COMMENT "Generating ${output}")
  add_custom_target(${target} DEPENDS ${PROJECT_SOURCE_DIR}/${output})
  set_target_properties(${target} PROPERTIES SUBT_BAG_OUTPUT ${PROJECT_SOURCE_DIR}/${output})
  add_dependencies(${target} ${bag_targets})
  if(NOT BAG_NOT_FOR_TESTS)
    add_dependencies(${PROJECT_NAME}_bags ${target})
  endif()
endfunction()

set(SIM src/${PROJECT_NAME}/sim)
set(CORE src/${PROJECT_NAME}/core)
# the short sample run the rostests play (2 MB, a few seconds)
subt_generated_bag(sample_run artifacts/sample_sr.bag scripts/make_sample_run
  ARGS --out-dir ${PROJECT_SOURCE_DIR}/artifacts --bag-only
  DEPENDS ${SIM}/run.py ${CORE}/portable.py)
# fault variants of the sample run for the faults_*.test rostests (artifacts/faults/)
subt_generated_bag(fault_bags artifacts/faults/sample_sr_tf.bag test/make_fault_bags.py
  ARGS --out-dir ${PROJECT_SOURCE_DIR}/artifacts/faults
  DEPENDS sample_run)
# sr_B_loop with its SLAM-like estimate (the demo and sample_run_slam)
subt_generated_bag(sample_run_sr_B_loop artifacts/sr_B_loop.bag scripts/make_sample_run
  ARGS --run sr_B_loop --out-dir ${PROJECT_SOURCE_DIR}/artifacts --bag-only
  DEPENDS ${SIM}/run.py ${SIM}/runs.py ${CORE}/course.py ${CORE}/portable.py)
# sr_lidar (simulated Ouster) for KISS-ICP: 140 MB, about a minute
subt_generated_bag(sample_run_sr_lidar artifacts/sr_lidar.bag scripts/make_lidar_run
  ARGS --out-dir ${PROJECT_SOURCE_DIR}/artifacts --bag-only
  DEPENDS ${SIM}/lidar_run.py ${SIM}/lidar.py ${SIM}/tunnel.py ${SIM}/run.py ${SIM}/runs.py
          ${CORE}/course.py ${CORE}/portable.py)
# sr_team: two robots (chinook, husky) in one run, in a few seconds
subt_generated_bag(sample_run_sr_team artifacts/sr_team.bag scripts/make_team_run
  ARGS --out-dir ${PROJECT_SOURCE_DIR}/artifacts --bag-only
  DEPENDS ${SIM}/team_run.py ${SIM}/bagwriting.py ${SIM}/run.py ${SIM}/runs.py ${CORE}/portable.py)
# the sample run's rendered camera bag, for the coding page
subt_generated_bag(sample_run_camera artifacts/sample_sr_camera.bag scripts/make_camera_bag
  ARGS --out-dir ${PROJECT_SOURCE_DIR}/artifacts --run sample_sr
  DEPENDS ${SIM}/camera.py ${SIM}/run.py ${CORE}/portable.py)
# one camera window in every colour and depth encoding the coding node reads, for the
# same rostest (a few seconds)
subt_generated_bag(sample_run_camera_encodings artifacts/sample_sr_camera_encodings.bag
  scripts/make_camera_bag
  ARGS --out-dir ${PROJECT_SOURCE_DIR}/artifacts --run sample_sr --encodings
  DEPENDS ${SIM}/camera.py ${SIM}/run.py src/${PROJECT_NAME}/coding/image_codecs.py)

# the surveyed-cloud stand-ins the sample runs' maps are scored against: the SR and EX
# tunnels' surfaces, 1 M points each, about 40 s of CPU each. No test reads the EX one
# (NOT_FOR_TESTS: make test does not make it; `make clouds` does, for course:=ex maps).
subt_generated_bag(course_cloud_sr artifacts/sr_course_cloud.pcd scripts/make_course_cloud
  ARGS --course sr --out ${PROJECT_SOURCE_DIR}/artifacts/sr_course_cloud.pcd
  DEPENDS ${SIM}/tunnel_cloud.py ${SIM}/tunnel.py ${CORE}/course.py ${CORE}/portable.py)
subt_generated_bag(course_cloud_ex artifacts/ex_course_cloud.pcd scripts/make_course_cloud
  NOT_FOR_TESTS
  ARGS --course ex --out ${PROJECT_SOURCE_DIR}/artifacts/ex_course_cloud.pcd
  DEPENDS ${SIM}/tunnel_cloud.py ${SIM}/tunnel.py ${CORE}/course.py ${CORE}/portable.py)
# TF made to be hard, for the TF buffer's parity test with tf2 (artifacts/tf_parity/,
# under a second)
subt_generated_bag(tf_parity_bags artifacts/tf_parity/trees.bag test/make_tf_parity_bags.py
  ARGS --out-dir ${PROJECT_SOURCE_DIR}/artifacts/tf_parity)
# the sample run with a SLAM map topic (partial and whole maps of the SR course's
# surveyed-cloud stand-in), for the map scoring tests
subt_generated_bag(sample_run_map artifacts/sample_sr_map.bag test/make_map_bag.py
  ARGS --out ${PROJECT_SOURCE_DIR}/artifacts/sample_sr_map.bag
  DEPENDS sample_run course_cloud_sr ${SIM}/run.py)
# subt_challenge: a SubT Challenge run as DARPA received it (reports with DARPA's verdicts
# and map updates, all in darpa; its survey cloud beside it), 1 MB, a few seconds
subt_generated_bag(challenge_run artifacts/subt_challenge.bag scripts/make_challenge_run
  ARGS --out-dir ${PROJECT_SOURCE_DIR}/artifacts --bag-only
  DEPENDS ${SIM}/challenge_run.py ${SIM}/tunnel.py ${SIM}/tunnel_cloud.py ${CORE}/portable.py
          ${SIM}/bagwriting.py src/${PROJECT_NAME}/offline/darpa_reports.py)

# ---------------------------------------------------------------------------- tests
# subt_test_scripts(file...): rostest checkers, runnable in devel space with the build's
# Python (the relay catkin_install_python makes for scripts) but never installed.
function(subt_test_scripts)
  foreach(file ${ARGN})
    get_filename_component(name ${file} NAME)
    set(PYTHON_SCRIPT ${PROJECT_SOURCE_DIR}/${file})
    configure_file(${catkin_EXTRAS_DIR}/templates/script.py.in
      ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION}/${name} @ONLY)
  endforeach()
endfunction()

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  catkin_add_gtest(test_umeyama test/test_umeyama.cpp)
  target_link_libraries(test_umeyama ${PROJECT_NAME}_headers ${catkin_LIBRARIES})
  catkin_add_gtest(test_aligner_formats test/test_aligner_formats.cpp)
  target_link_libraries(test_aligner_formats ${PROJECT_NAME}_headers ${catkin_LIBRARIES})
  # The core's TF buffer against tf2::BufferCore itself, on every test bag's TF (the
  # sample bags and the hard cases of test/make_tf_parity_bags.py: the bags first)
  catkin_add_gtest(test_tf_parity test/test_tf_parity.cpp TIMEOUT 900)
  target_link_libraries(test_tf_parity ${PROJECT_NAME}_core ${catkin_LIBRARIES})
  target_compile_definitions(test_tf_parity PRIVATE SUBT_ARTIFACTS="${PROJECT_SOURCE_DIR}/artifacts")
  add_dependencies(test_tf_parity ${PROJECT_NAME}_bags)

  subt_test_scripts(
    test/rostest/check_coding_browser.py test/rostest/check_faults.py
    test/rostest/drifting_slam.py
    test/rostest/check_kill.py test/rostest/check_lidar_odometry.py
    test/rostest/check_live_reports.py test/rostest/check_map_scoring.py
    test/rostest/check_online_offline.py
    test/rostest/check_report_client.py test/rostest/check_rviz.py
    test/rostest/check_sample_run.py test/rostest/check_sample_run_slam.py
    test/rostest/check_slow_slam.py test/rostest/check_subt_challenge.py
    test/rostest/check_sweep.py test/rostest/check_team_run.py
    test/rostest/cpu_hog.py test/rostest/slow_slam.py)

  add_rostest(test/rostest/sample_run_odom_only.test DEPENDENCIES frame_aligner sample_run)
  add_rostest(test/rostest/sample_run_no_map.test DEPENDENCIES frame_aligner sample_run)
  add_rostest(test/rostest/sample_run_rviz.test DEPENDENCIES frame_aligner sample_run)
  add_rostest(test/rostest/sample_run_kill.test DEPENDENCIES frame_aligner sample_run)
  add_rostest(test/rostest/sample_run_rate50.test DEPENDENCIES frame_aligner sample_run)
  add_rostest(test/rostest/sample_run_lockstep.test DEPENDENCIES frame_aligner sample_run)
  add_rostest(test/rostest/online_offline_agree.test DEPENDENCIES frame_aligner sample_run)
  add_rostest(test/rostest/live_reports.test DEPENDENCIES frame_aligner sample_run)
  add_rostest(test/rostest/live_report_client.test DEPENDENCIES frame_aligner sample_run)
  foreach(FAULT tf outlier collinear loop)
    add_rostest(test/rostest/faults_${FAULT}.test DEPENDENCIES frame_aligner sample_run fault_bags)
  endforeach()
  add_rostest(test/rostest/sample_run_slam.test
    DEPENDENCIES frame_aligner sample_run sample_run_sr_B_loop)
  add_rostest(test/rostest/sample_run_kiss_icp.test
    DEPENDENCIES frame_aligner sample_run_sr_lidar)
  # (sample_run_genz_icp.test and sample_run_kiss_slam.test, the same checks with GenZ-ICP
  # and KISS-SLAM, are `make test-slam`'s: they would take make test over its budget)
  # a user's SLAM slower than the playback, beside two CPU hogs: held by the lockstep
  add_rostest(test/rostest/slow_slam.test DEPENDENCIES frame_aligner sample_run_sr_lidar)
  # the same SLAM telling what it processed by its odometry topic (slam_output:=TOPIC)
  add_rostest(test/rostest/slow_slam.test ARGS output:=odometry duration:=15
    DEPENDENCIES frame_aligner sample_run_sr_lidar)
  add_rostest(test/rostest/team_run.test DEPENDENCIES frame_aligner sample_run_sr_team)
  add_rostest(test/rostest/map_scoring.test DEPENDENCIES frame_aligner sample_run_map)
  add_rostest(test/rostest/subt_challenge.test DEPENDENCIES challenge_run)
  # subt_score sweep on a small manifest, with a local pool and on a local Ray instance
  add_rostest(test/rostest/sweep.test DEPENDENCIES frame_aligner sample_run)
  add_rostest(test/rostest/coding_browser.test
    DEPENDENCIES sample_run sample_run_camera sample_run_camera_encodings)
endif()
