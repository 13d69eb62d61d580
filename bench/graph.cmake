# SPDX-License-Identifier: Apache-2.0
add_executable(bench_graph ${CMAKE_CURRENT_SOURCE_DIR}/bench_graph.cpp)
target_link_libraries(bench_graph PRIVATE furrow_core benchmark::benchmark furrow_warnings)
