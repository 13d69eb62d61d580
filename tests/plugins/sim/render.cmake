# SPDX-License-Identifier: Apache-2.0
# Synthetic sensor renderer (plugins/sim/render).
if(TARGET furrow_sim_render)
  furrow_add_test(test_sim_render
    SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_render.cpp
    LIBS furrow_sim_render)
endif()
