# SPDX-License-Identifier: Apache-2.0
# Fusion math (thesis chapter 6): EKF, validation gates, chi-square, NIS monitor, lagged-fix
# history. Plain C++ with fixed-size Eigen, no framework types; node wrappers link this library.
add_library(furrow_fusion_core STATIC
  chi_square.cpp
  consistency.cpp
  ekf.cpp
  gate.cpp
  lagged_ekf.cpp)
add_library(Furrow::fusion_core ALIAS furrow_fusion_core)
set_target_properties(furrow_fusion_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_features(furrow_fusion_core PUBLIC cxx_std_17)
target_include_directories(furrow_fusion_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/plugins>)
target_link_libraries(furrow_fusion_core PUBLIC Eigen3::Eigen furrow_headers PRIVATE furrow_warnings)

# Nodes around the core library: fusion.ekf, fusion.gate, fusion.fix_position (thesis ch. 6).
furrow_add_plugin(fusion SOURCES
  ekf_node.cpp
  gate_node.cpp
  fix_position_node.cpp
  plugin.cpp
  LIBS furrow_fusion_core)
