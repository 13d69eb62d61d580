# SPDX-License-Identifier: Apache-2.0
furrow_add_test(test_fusion_core
  SOURCES
    test_chi_square.cpp
    test_ekf.cpp
    test_consistency.cpp
    test_gate.cpp
    test_lagged_ekf.cpp
    test_allocation.cpp
  LIBS furrow_fusion_core)

# fusion.ekf and fusion.gate through the single-node harness.
furrow_add_test(test_fusion_nodes
  SOURCES test_fusion_nodes.cpp
  LIBS furrow_fusion_nodes)

# graphs/field_test.yaml in-process on a small simulated dataset: the default noise model's NIS
# and NEES in their chi-square bands (issue 17). Needs the furrow binary (furrow sim) and plugins.
furrow_add_test(test_fusion_field_consistency
  SOURCES test_field_consistency.cpp
  LIBS furrow_fusion_core Furrow::furrow)
foreach(_dep furrow furrow_io furrow_vo furrow_undistort furrow_stereo furrow_fusion furrow_util furrow_sim)
  if(TARGET ${_dep})
    add_dependencies(test_fusion_field_consistency ${_dep})
  endif()
endforeach()
