# SPDX-License-Identifier: Apache-2.0
# Field control (issue #9): the tilling-pattern planner and the clutch-and-brake path follower
# (thesis 3.1-3.2, 7.1). The math is plain C++ in furrow_control_core (no framework types), so the
# nodes and the tests share exactly the same code; the nodes are thin wrappers.
add_library(furrow_control_core STATIC
  path.cpp
  follower.cpp)
set_target_properties(furrow_control_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(furrow_control_core PUBLIC ${PROJECT_SOURCE_DIR}/plugins)
target_link_libraries(furrow_control_core
  PUBLIC Eigen3::Eigen furrow_headers
  PRIVATE yaml-cpp furrow_warnings)

furrow_add_plugin(control SOURCES
  path_follower_node.cpp
  cross_track_node.cpp
  path_params.cpp
  plugin.cpp
  LIBS furrow_control_core)
