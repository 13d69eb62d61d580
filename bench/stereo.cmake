# SPDX-License-Identifier: Apache-2.0
# bench_stereo: stereo.tag_detect + stereo.match + stereo.range_bearing on rendered 640x480 pairs
# (plugins/stereo), per stage and for the whole chain, one core. Run: ./bin/bench_stereo
if(TARGET furrow_stereo_core AND TARGET furrow_sim_render)
  add_executable(bench_stereo ${CMAKE_CURRENT_SOURCE_DIR}/bench_stereo.cpp)
  target_link_libraries(bench_stereo PRIVATE furrow_stereo_nodes furrow_stereo_core furrow_sim_render
                        benchmark::benchmark furrow_warnings)
endif()
