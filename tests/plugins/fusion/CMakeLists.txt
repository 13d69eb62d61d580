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
