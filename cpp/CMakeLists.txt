# subt_scoring's C++ core, with no ROS in it: the Umeyama aligner (umeyama.h), the ROS
# bag reader (bag_reader), the TFMessage decoders (tf_message), the TF buffer with
# tf2's semantics (tf_buffer) and the package's TF rules (tf_rules.h), and the Python
# modules on them: subt_scoring._umeyama, _bag_tf and _cloud_io (LZF, the voxel filter).
#
# Every build of the package compiles these sources with these flags, by
# add_subdirectory of this folder (or cmake on it alone):
# - the catkin package (../CMakeLists.txt), whose ROS node frame_aligner links
#   subt_scoring::headers (the same umeyama.h and flags);
# - the pip build (scikit-build-core): its CMakeLists sets the options below and
#   add_subdirectory's this folder.
#
# Options (cache variables: -D on the command line, or set() before add_subdirectory):
#   SUBT_SCORING_PYTHON_MODULES      build the three modules (default ON; needs Python's
#                                    headers and pybind11)
#   SUBT_SCORING_MODULE_OUTPUT_DIR   where the build writes the modules (default: the
#                                    build folder)
#   SUBT_SCORING_MODULE_INSTALL_DIR  where `install` puts them, under the install prefix
#                                    (default: empty, not installed)
#   SUBT_SCORING_PACKAGE_XML         the package.xml whose <version> is the version
#                                    (default: ../package.xml)
# Python: with PYTHON_EXECUTABLE set (catkin sets it) pybind11 finds Python its older
# way from it; otherwise FindPython does (Python_EXECUTABLE picks one).
#
# Targets: subt_scoring::headers (INTERFACE: the include folder, Eigen, C++14 and the
# flags that matter for numbers), subt_scoring::core (STATIC: the reader, the decoders,
# the TF buffer), and the modules _umeyama, _bag_tf, _cloud_io.
#
# What the configure step cannot find (a C++ compiler, Eigen, libbz2, liblz4, Python's
# headers, pybind11) stops it with one line saying what to install (each message starts
# with a space: CMake then prints it as it is, not wrapped over several lines).
cmake_minimum_required(VERSION 3.15)
# (first: catkin_lint reads a subproject's CMakeLists.txt as far as its project())
project(subt_scoring_core LANGUAGES NONE)

# One version number: package.xml's, which catkin reads too; a pyproject.toml reads it
# with scikit-build-core's regex metadata provider.
if(NOT DEFINED SUBT_SCORING_PACKAGE_XML)
  set(SUBT_SCORING_PACKAGE_XML "${CMAKE_CURRENT_LIST_DIR}/../package.xml"
      CACHE FILEPATH "The package.xml whose <version> is subt_scoring's version")
endif()
if(NOT EXISTS "${SUBT_SCORING_PACKAGE_XML}")
  message(FATAL_ERROR " subt_scoring: ${SUBT_SCORING_PACKAGE_XML} not found: the version is read"
                      " from package.xml (set SUBT_SCORING_PACKAGE_XML to it)")
endif()
file(STRINGS "${SUBT_SCORING_PACKAGE_XML}" _subt_version REGEX "<version>")
if(NOT _subt_version MATCHES "<version>([0-9]+\\.[0-9]+\\.[0-9]+)</version>")
  message(FATAL_ERROR " subt_scoring: no <version>X.Y.Z</version> in ${SUBT_SCORING_PACKAGE_XML}")
endif()
set(SUBT_SCORING_VERSION "${CMAKE_MATCH_1}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${SUBT_SCORING_PACKAGE_XML}")
message(STATUS "subt_scoring ${SUBT_SCORING_VERSION}: the C++ core (${CMAKE_CURRENT_LIST_DIR})")

include(CheckLanguage)
check_language(CXX)
if(NOT CMAKE_CXX_COMPILER)
  message(FATAL_ERROR " subt_scoring: no C++ compiler found: install g++ (Debian, Ubuntu:"
                      " apt-get install g++), or set CXX to one")
endif()
enable_language(CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

# (each only where the including project has not set it: with CMake before 3.21 a
# set(CACHE) would hide the including project's value the first time, CMP0126)
option(SUBT_SCORING_PYTHON_MODULES "Build the Python modules _umeyama, _bag_tf, _cloud_io" ON)
if(NOT DEFINED SUBT_SCORING_MODULE_OUTPUT_DIR)
  set(SUBT_SCORING_MODULE_OUTPUT_DIR "" CACHE PATH "Where the build writes the Python modules")
endif()
if(NOT DEFINED SUBT_SCORING_MODULE_INSTALL_DIR)
  set(SUBT_SCORING_MODULE_INSTALL_DIR "" CACHE STRING
      "Where install puts the Python modules, under the install prefix (empty: not installed)")
endif()

# ------------------------------------------------------------------ what it needs
find_package(Eigen3 3.3 QUIET NO_MODULE)
if(NOT TARGET Eigen3::Eigen)
  message(FATAL_ERROR " subt_scoring: Eigen 3.3 or newer not found: install libeigen3-dev"
                      " (Debian, Ubuntu), eigen (Homebrew, conda), or set Eigen3_DIR")
endif()
find_package(BZip2 QUIET)
if(NOT BZIP2_FOUND)
  message(FATAL_ERROR " subt_scoring: libbz2 not found: install libbz2-dev (Debian, Ubuntu),"
                      " bzip2 (Homebrew, conda)")
endif()
find_path(SUBT_SCORING_LZ4_INCLUDE_DIR lz4frame.h)
find_library(SUBT_SCORING_LZ4_LIBRARY NAMES lz4 liblz4)
if(NOT EXISTS "${SUBT_SCORING_LZ4_INCLUDE_DIR}/lz4frame.h" OR NOT EXISTS "${SUBT_SCORING_LZ4_LIBRARY}")
  message(FATAL_ERROR " subt_scoring: liblz4 (lz4frame.h and the library) not found: install"
                      " liblz4-dev (Debian, Ubuntu), lz4 (Homebrew, conda)")
endif()
find_package(Threads REQUIRED)

# ------------------------------------------------------------------------ targets
# The headers, and the flags that matter for numbers: C++14 and no contraction of a
# multiply and an add into an FMA (GNU C++'s default allows it where the processor has
# FMA): the voxel filter's centroid sums, the TF buffer's tf2 arithmetic and Umeyama's
# give the same bits on every machine.
add_library(subt_scoring_headers INTERFACE)
add_library(subt_scoring::headers ALIAS subt_scoring_headers)
target_include_directories(subt_scoring_headers INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(subt_scoring_headers INTERFACE Eigen3::Eigen)
target_compile_features(subt_scoring_headers INTERFACE cxx_std_14)
target_compile_options(subt_scoring_headers INTERFACE
  $<$<OR:$<CXX_COMPILER_ID:GNU>,$<CXX_COMPILER_ID:Clang>,$<CXX_COMPILER_ID:AppleClang>>:-ffp-contract=off>)

# The bag reader (bounds-checked: rosbag's trusts a damaged bag's offsets), the
# TFMessage decoders (ROS 1 serialization and CDR) and the TF buffer.
add_library(subt_scoring_core STATIC src/bag_reader.cpp src/tf_buffer.cpp src/tf_message.cpp)
add_library(subt_scoring::core ALIAS subt_scoring_core)
set_target_properties(subt_scoring_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(subt_scoring_core PRIVATE "${SUBT_SCORING_LZ4_INCLUDE_DIR}")
target_link_libraries(subt_scoring_core PUBLIC subt_scoring_headers
                      PRIVATE BZip2::BZip2 "${SUBT_SCORING_LZ4_LIBRARY}" Threads::Threads)

if(NOT SUBT_SCORING_PYTHON_MODULES)
  return()
endif()

# ---------------------------------------------------------------- Python modules
if(NOT TARGET pybind11::module)
  if(NOT DEFINED PYTHON_EXECUTABLE)
    if(CMAKE_VERSION VERSION_LESS 3.18)
      find_package(Python 3.6 QUIET COMPONENTS Interpreter Development)
    else()
      find_package(Python 3.6 QUIET COMPONENTS Interpreter Development.Module)
    endif()
    if(NOT Python_FOUND)
      message(FATAL_ERROR " subt_scoring: Python 3's headers (Python.h) not found: install"
                          " python3-dev (Debian, Ubuntu), or set Python_EXECUTABLE")
    endif()
  endif()
  find_package(pybind11 2.4 CONFIG QUIET)
  if(NOT pybind11_FOUND)
    message(FATAL_ERROR " subt_scoring: pybind11 not found: install pybind11-dev (Debian, Ubuntu),"
                        " or pip install pybind11 and set pybind11_DIR to `python3 -m pybind11 --cmakedir`")
  endif()
endif()

# subt_scoring_module(NAME SOURCE...): one of the package's Python modules, written to
# SUBT_SCORING_MODULE_OUTPUT_DIR, installed to SUBT_SCORING_MODULE_INSTALL_DIR; its
# __version__ is the package's.
function(subt_scoring_module name)
  pybind11_add_module(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE subt_scoring_headers)
  target_compile_definitions(${name} PRIVATE SUBT_SCORING_VERSION="${SUBT_SCORING_VERSION}")
  if(SUBT_SCORING_MODULE_OUTPUT_DIR)
    set_target_properties(${name} PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${SUBT_SCORING_MODULE_OUTPUT_DIR}")
  endif()
  if(SUBT_SCORING_MODULE_INSTALL_DIR)
    install(TARGETS ${name} LIBRARY DESTINATION "${SUBT_SCORING_MODULE_INSTALL_DIR}")
  endif()
endfunction()

# the frame aligner's Umeyama code (umeyama.h)
subt_scoring_module(_umeyama src/umeyama_py.cpp)
# offline scoring's TF, read straight from bags into the TF buffer
subt_scoring_module(_bag_tf src/bag_tf_py.cpp)
target_link_libraries(_bag_tf PRIVATE subt_scoring_core)
# LZF for PCD's DATA binary_compressed (maps.cloud_io) and maps.metrics's voxel filter
subt_scoring_module(_cloud_io src/cloud_io_py.cpp)
