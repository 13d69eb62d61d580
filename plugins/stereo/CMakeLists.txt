# SPDX-License-Identifier: Apache-2.0
# Stereo station (thesis chapter 5): tag detection, scan-line matching, range and bearing, pan
# servo tracking. The math is plain C++ in furrow_stereo_core (no framework types), so the nodes,
# the tests and the benchmark share exactly the same code; the nodes are thin wrappers. The serial
# port / dry-run file is furrow_serial (plugins/common), shared with the actuation plugin.
add_library(furrow_stereo_core STATIC
  tag_detector.cpp
  scanline_matcher.cpp
  stereo_geometry.cpp
  servo.cpp)
set_target_properties(furrow_stereo_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(furrow_stereo_core PUBLIC ${PROJECT_SOURCE_DIR}/plugins)
target_link_libraries(furrow_stereo_core
  PUBLIC opencv_core opencv_imgproc Eigen3::Eigen furrow_headers
  PRIVATE yaml-cpp furrow_warnings)

furrow_add_plugin(stereo SOURCES
  tag_detect_node.cpp
  match_node.cpp
  range_bearing_node.cpp
  servo_tracker_node.cpp
  plugin.cpp
  LIBS furrow_stereo_core furrow_serial)
