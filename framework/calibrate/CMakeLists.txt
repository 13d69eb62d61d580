# SPDX-License-Identifier: Apache-2.0
# furrow_calibrate_cli: chessboard camera / stereo calibration and the disparity -> range curve fit
# (thesis 5.5), behind the `furrow calibrate` verb (framework/tools links this target by name).
# Plain OpenCV + C++: no framework types, so tests call the library functions directly.
add_library(furrow_calibrate_cli STATIC
  src/calibration.cpp
  src/range_curve.cpp
  src/calibrate_cli.cpp)
add_library(Furrow::calibrate ALIAS furrow_calibrate_cli)
set_target_properties(furrow_calibrate_cli PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_features(furrow_calibrate_cli PUBLIC cxx_std_17)
target_include_directories(furrow_calibrate_cli PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(furrow_calibrate_cli
  PUBLIC opencv_core
  PRIVATE opencv_calib3d opencv_imgproc opencv_imgcodecs furrow_cli_parse yaml-cpp furrow_warnings)
