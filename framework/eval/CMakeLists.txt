# SPDX-License-Identifier: Apache-2.0
# furrow_eval: trajectory evaluation (TUM io, association, SE(2) alignment, ATE / relative /
# final-position / heading errors, JSON + text reports) and the `furrow eval` verb.
add_library(furrow_eval STATIC
  src/trajectory.cpp
  src/metrics.cpp
  src/report.cpp
  src/eval_cli.cpp)
add_library(Furrow::eval ALIAS furrow_eval)
add_library(furrow_eval_cli ALIAS furrow_eval)  # the `furrow eval` verb (framework/tools)
set_target_properties(furrow_eval PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_features(furrow_eval PUBLIC cxx_std_17)
target_include_directories(furrow_eval PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(furrow_eval PUBLIC Eigen3::Eigen furrow_headers PRIVATE furrow_cli_parse nlohmann_json::nlohmann_json furrow_warnings)
# Last-resort location of the plot script: the source tree (FURROW_SCRIPTS_DIR and
# <exe>/../share/furrow/scripts are searched first).
target_compile_definitions(furrow_eval PRIVATE
  FURROW_EVAL_SOURCE_SCRIPT="${PROJECT_SOURCE_DIR}/framework/eval/plot_eval.py")

# The build tree mirrors the install tree (bin/, share/furrow/scripts/), so a binary in
# build/bin or build/tests finds the script the same way an installed one does.
configure_file(plot_eval.py
  ${CMAKE_BINARY_DIR}/${CMAKE_INSTALL_DATADIR}/furrow/scripts/plot_eval.py COPYONLY)

install(FILES plot_eval.py DESTINATION ${CMAKE_INSTALL_DATADIR}/furrow/scripts)
