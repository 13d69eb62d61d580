# SPDX-License-Identifier: Apache-2.0
# Field control (plugins/control): the planner and the steering law on synthetic poses
# (test_control), the law closing the loop on the vehicle model (test_control_model_loop), and the
# whole system in graphs/closed_loop_sim.yaml (test_control_closed_loop, LABELS slow).
furrow_add_test(test_control
  SOURCES
    test_planner.cpp
    test_steering.cpp
    test_nodes.cpp
  LIBS furrow_control_nodes furrow_control_core)

if(TARGET furrow_sim_model)
  furrow_add_test(test_control_model_loop
    SOURCES test_model_loop.cpp
    LIBS furrow_control_core furrow_sim_model)
endif()

# Renders ~860 downward frames and ~70 stereo pairs: 30-40 s of CPU; skips when the furrow
# binary or a plugin the graph needs is not built.
if(TARGET furrow_eval)
  furrow_add_test(test_control_closed_loop
    SOURCES test_closed_loop_sim.cpp
    LIBS furrow_control_core furrow_eval Furrow::furrow yaml-cpp
    LABELS slow)
  foreach(_dep furrow furrow_control furrow_sim furrow_undistort furrow_vo furrow_stereo
               furrow_fusion furrow_io furrow_util)
    if(TARGET ${_dep})
      add_dependencies(test_control_closed_loop ${_dep})
    endif()
  endforeach()
endif()
