# SPDX-License-Identifier: Apache-2.0
# undistort: lens undistortion (thesis 4.4.5 step 1) and stereo rectification (5.5) by
# precomputed fixed-point remap tables, optionally resizing to the working resolution in the same
# remap. The map building and calibration-file code is plain C++ (furrow_undistort_core) so the
# calibration tests and the benchmark use it without the framework.
add_library(furrow_undistort_core STATIC rectify_maps.cpp)
set_target_properties(furrow_undistort_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(furrow_undistort_core PUBLIC ${PROJECT_SOURCE_DIR}/plugins)
target_link_libraries(furrow_undistort_core PUBLIC opencv_core opencv_imgproc opencv_calib3d
  PRIVATE furrow_warnings)

furrow_add_plugin(undistort SOURCES
  undistort_node.cpp
  stereo_rectify_node.cpp
  plugin.cpp
  LIBS furrow_undistort_core)
