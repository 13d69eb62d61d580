furrow_add_test(test_vo_core
  SOURCES
    test_phase_correlation.cpp
    test_klt_tracker.cpp
    test_icr_rigid_motion.cpp
    test_ground_fusion_odometry.cpp
    test_bad_input.cpp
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
