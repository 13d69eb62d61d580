# SPDX-License-Identifier: Apache-2.0
add_executable(bench_executor ${CMAKE_CURRENT_SOURCE_DIR}/bench_executor.cpp)
target_link_libraries(bench_executor PRIVATE furrow_core TBB::tbb benchmark::benchmark furrow_warnings)
