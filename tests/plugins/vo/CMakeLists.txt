furrow_add_test(test_vo_core
  SOURCES
    test_phase_correlation.cpp
    test_klt_tracker.cpp
    test_icr_rigid_motion.cpp
    test_ground_fusion_odometry.cpp
    test_bad_input.cpp
  LIBS furrow_vo_core)
