# SPDX-License-Identifier: Apache-2.0
# The whole KLT + ground projection + ICR chain through the vo node objects (plugins/vo), 320x240,
# one thread. Run: ./bin/bench_vo_chain
if(TARGET furrow_vo_nodes)
  add_executable(bench_vo_chain ${CMAKE_CURRENT_SOURCE_DIR}/bench_vo_chain.cpp)
  target_compile_definitions(bench_vo_chain PRIVATE FURROW_SHARED_DATA_DIR="${FURROW_SHARED_DATA_DIR}")
  target_link_libraries(bench_vo_chain PRIVATE benchmark::benchmark furrow_vo_nodes furrow_warnings)
endif()
