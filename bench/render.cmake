# SPDX-License-Identifier: Apache-2.0
# Synthetic sensor renderer benchmark (plugins/sim/render).
if(TARGET furrow_sim_render)
  add_executable(bench_render ${CMAKE_CURRENT_LIST_DIR}/bench_render.cpp)
  target_link_libraries(bench_render PRIVATE furrow_sim_render benchmark::benchmark furrow_warnings)
endif()
