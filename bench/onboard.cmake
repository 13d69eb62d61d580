# SPDX-License-Identifier: Apache-2.0
# Frame-to-actuator latency of the onboard chain, live (bench_onboard_latency.cpp). Runs the
# plugins through the build's plugin folder, so it needs them and `furrow` built.
if(TARGET furrow_actuation AND TARGET furrow_control AND TARGET furrow_io AND TARGET furrow)
  add_executable(bench_onboard_latency ${CMAKE_CURRENT_LIST_DIR}/bench_onboard_latency.cpp)
  target_link_libraries(bench_onboard_latency PRIVATE furrow_core benchmark::benchmark furrow_warnings)
  target_compile_definitions(bench_onboard_latency PRIVATE
    FURROW_BENCH_BINARY_DIR="${PROJECT_BINARY_DIR}" FURROW_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(bench_onboard_latency furrow furrow_actuation furrow_control furrow_io
                   furrow_vo furrow_stereo furrow_fusion furrow_undistort furrow_util furrow_sim)
endif()
