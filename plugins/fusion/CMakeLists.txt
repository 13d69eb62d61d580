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
target_link_libraries(furrow_fusion_core PUBLIC Eigen3::Eigen PRIVATE furrow_warnings)
