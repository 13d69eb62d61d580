# SPDX-License-Identifier: Apache-2.0
# bench_fusion: EKF predict / update / step cost and lagged-fix replay cost (plugins/fusion).
if(TARGET furrow_fusion_core)
  add_executable(bench_fusion ${CMAKE_CURRENT_SOURCE_DIR}/bench_fusion.cpp)
  target_link_libraries(bench_fusion PRIVATE furrow_fusion_core benchmark::benchmark furrow_warnings)
endif()
