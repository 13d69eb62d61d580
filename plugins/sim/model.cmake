# SPDX-License-Identifier: Apache-2.0
# Power-tiller vehicle model (thesis 3.3): plain C++ library, no framework types. The
# sim.power_tiller node and the `furrow sim` verb link it; tests use it directly.
add_library(furrow_sim_model STATIC
  ${CMAKE_CURRENT_LIST_DIR}/power_tiller_model.cpp
  ${CMAKE_CURRENT_LIST_DIR}/manoeuvre.cpp)
add_library(Furrow::sim_model ALIAS furrow_sim_model)
set_target_properties(furrow_sim_model PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_features(furrow_sim_model PUBLIC cxx_std_17)
# Code includes "sim/power_tiller_model.hpp".
target_include_directories(furrow_sim_model PUBLIC ${PROJECT_SOURCE_DIR}/plugins)
target_link_libraries(furrow_sim_model
  PUBLIC furrow_headers
  PRIVATE Eigen3::Eigen yaml-cpp furrow_warnings)

# Writes the thesis 3.3.5.2 validation manoeuvre as CSV (t,x,y,theta,v) to stdout;
# scripts/plot_validation_manoeuvre.py turns it into docs/img/validation_manoeuvre.png.
add_executable(sim_validation_dump ${CMAKE_CURRENT_LIST_DIR}/tools/validation_dump.cpp)
target_link_libraries(sim_validation_dump PRIVATE furrow_sim_model furrow_cli_parse furrow_warnings)
