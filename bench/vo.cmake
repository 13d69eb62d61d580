# SPDX-License-Identifier: Apache-2.0
# Visual odometry benchmarks (plugins/vo): KltTracker vs a naive per-frame detect + track loop,
# PhaseCorrelator vs cv::phaseCorrelate. Run: ./bin/bench_vo
if(TARGET furrow_vo_core)
  add_executable(bench_vo ${CMAKE_CURRENT_SOURCE_DIR}/bench_vo.cpp)
  target_compile_definitions(bench_vo PRIVATE FURROW_SHARED_DATA_DIR="${FURROW_SHARED_DATA_DIR}")
  target_link_libraries(bench_vo PRIVATE benchmark::benchmark furrow_vo_core Furrow::furrow furrow_warnings)
endif()
