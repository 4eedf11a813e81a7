# The pip build (../pyproject.toml, scikit-build-core): the C++ core of ../cpp with the
# same sources and the same flags as the catkin build (../CMakeLists.txt), its Python
# modules installed into the wheel's subt_scoring package beside the pure-Python one,
# and the package data the offline commands read (the surveyed ground truth).
#
# Flags that matter for numbers come from cpp/ itself (C++14, -ffp-contract=off);
# scikit-build-core configures Release (pyproject: cmake.build-type), as the Makefile's
# catkin_make does: -O3 -DNDEBUG, no -ffast-math. No ROS is looked for here.
cmake_minimum_required(VERSION 3.15)
project(subt_scoring_pip LANGUAGES NONE)

if(NOT DEFINED SKBUILD_PLATLIB_DIR)
  message(FATAL_ERROR " subt_scoring: pip/ is the pip build's (pip install . from the"
                      " checkout); catkin builds the top-level CMakeLists.txt")
endif()

# (relative to the install prefix, which scikit-build-core makes the wheel's platlib)
set(SUBT_SCORING_MODULE_INSTALL_DIR subt_scoring)
# the catkin CMakeLists.txt's language level (-std=gnu++14 on every source)
set(CMAKE_CXX_STANDARD 14)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(SUBT_SCORING_PACKAGE_XML "${CMAKE_CURRENT_SOURCE_DIR}/../package.xml")
add_subdirectory("${CMAKE_CURRENT_SOURCE_DIR}/../cpp" cpp)

# The surveyed artifacts and fiducials (ground_truth/*.txt): `subt_score sample` copies
# them beside the bag it writes; the catkin build installs the same folder to its share.
install(DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}/../ground_truth/"
        DESTINATION subt_scoring/data/ground_truth FILES_MATCHING PATTERN "*.txt")
