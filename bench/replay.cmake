# SPDX-License-Identifier: Apache-2.0
if(TARGET furrow_io_nodes)
  add_executable(bench_replay ${CMAKE_CURRENT_SOURCE_DIR}/bench_replay.cpp)
  target_link_libraries(bench_replay PRIVATE furrow_io_nodes furrow_dataset benchmark::benchmark
                        opencv_imgcodecs opencv_imgproc furrow_warnings)
endif()
