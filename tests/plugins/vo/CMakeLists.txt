# SPDX-License-Identifier: Apache-2.0
furrow_add_test(test_vo_core
  SOURCES
    test_phase_correlation.cpp
    test_klt_tracker.cpp
    test_icr_rigid_motion.cpp
    test_ground_fusion_odometry.cpp
    test_bad_input.cpp
    test_plane_motion.cpp
  LIBS furrow_vo_core)

# Node wrappers driven through furrow::testing::NodeHarness (no dlopen).
furrow_add_test(test_vo_nodes
  SOURCES
    test_vo_nodes.cpp
  LIBS furrow_vo_nodes)

# Whole graphs (graphs/vo_*.yaml) on `furrow sim` datasets against ground truth; skips when the
# furrow binary or the io / undistort plugins are not built.
furrow_add_test(test_vo_nodes_integration
  SOURCES
    test_vo_nodes_integration.cpp
  LIBS furrow_vo_nodes)
foreach(_dep furrow furrow_vo furrow_io furrow_undistort furrow_capture)
  if(TARGET ${_dep})
    add_dependencies(test_vo_nodes_integration ${_dep})
  endif()
endforeach()

# The real recording ../shared/data/real/opticflow_direct_dev imported with `furrow import` and run
# through every downward VO graph and the OpenCV baseline (skips without ../shared/data). About
# 100 s on two loaded cores (an import and four graphs over 1366 frames): labelled slow.
if(TARGET furrow_eval)
  furrow_add_test(test_vo_real_recording
    SOURCES
      test_vo_real_recording.cpp
    LIBS furrow_eval Furrow::furrow
    LABELS slow)
  foreach(_dep furrow furrow_vo furrow_io furrow_undistort)
    if(TARGET ${_dep})
      add_dependencies(test_vo_real_recording ${_dep})
    endif()
  endforeach()
endif()
