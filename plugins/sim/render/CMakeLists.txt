# SPDX-License-Identifier: Apache-2.0
# Synthetic sensors: ground texture, downward/forward camera renderer, stereo station.
# A plain C++ library (no framework types); the sim.render node wraps it.
add_library(furrow_sim_render STATIC
  camera_model.cpp
  ground_texture.cpp
  renderer.cpp
  stereo_station.cpp
  terrain.cpp)
add_library(Furrow::sim_render ALIAS furrow_sim_render)
set_target_properties(furrow_sim_render PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_features(furrow_sim_render PUBLIC cxx_std_17)
target_include_directories(furrow_sim_render PUBLIC ${PROJECT_SOURCE_DIR}/plugins)
target_link_libraries(furrow_sim_render
  PUBLIC opencv_core opencv_imgproc opencv_imgcodecs Eigen3::Eigen yaml-cpp
  PRIVATE furrow_warnings)
# errno-free sqrt lets the per-pixel loops vectorize; results are unchanged. No multiply-add
# contraction: the AVX2 and the scalar kernels must round alike (and frames must not change with
# -march), see simd_internal.hpp.
target_compile_options(furrow_sim_render PRIVATE -fno-math-errno -ffp-contract=off)
