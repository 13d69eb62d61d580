# SPDX-License-Identifier: Apache-2.0
# furrow_ab_cli: the `furrow ab` verb (experiments: variants x datasets x repeats -> report).
# Cells run as `furrow run` subprocesses; evaluation is furrow_eval, in process.
add_library(furrow_ab_cli STATIC
  src/experiment.cpp
  src/runner.cpp
  src/report.cpp
  src/ab_cli.cpp)
add_library(Furrow::ab ALIAS furrow_ab_cli)
set_target_properties(furrow_ab_cli PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_features(furrow_ab_cli PUBLIC cxx_std_17)
target_include_directories(furrow_ab_cli PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(furrow_ab_cli
  PUBLIC furrow_eval
  PRIVATE Furrow::furrow furrow_cli_parse nlohmann_json::nlohmann_json yaml-cpp Threads::Threads
          furrow_warnings)
