# SPDX-License-Identifier: Apache-2.0
# Undistortion benchmark (plugins/undistort): precomputed CV_16SC2 remap with the resize folded
# in vs plain cv::undistort per frame. Run: ./bin/bench_undistort (numbers in docs/capture.md).
if(TARGET furrow_undistort_core)
  add_executable(bench_undistort ${CMAKE_CURRENT_SOURCE_DIR}/bench_undistort.cpp)
  target_compile_definitions(bench_undistort PRIVATE FURROW_SHARED_DATA_DIR="${FURROW_SHARED_DATA_DIR}")
  target_link_libraries(bench_undistort PRIVATE benchmark::benchmark furrow_undistort_core
    opencv_imgcodecs furrow_warnings)
endif()
