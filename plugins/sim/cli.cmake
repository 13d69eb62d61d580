# SPDX-License-Identifier: Apache-2.0
# `furrow sim` verb: scenario files -> dataset folders. The furrow CLI links furrow_sim_cli when
# this target exists (framework/tools/CMakeLists.txt) and includes "sim_cli.hpp".
if(TARGET furrow_sim_scene AND TARGET furrow_dataset AND TARGET furrow_calibrate_cli)
  add_library(furrow_sim_cli STATIC
    ${CMAKE_CURRENT_LIST_DIR}/cli/scenario.cpp
    ${CMAKE_CURRENT_LIST_DIR}/cli/generator.cpp
    ${CMAKE_CURRENT_LIST_DIR}/cli/sensor_errors.cpp
    ${CMAKE_CURRENT_LIST_DIR}/cli/sim_cli.cpp)
  set_target_properties(furrow_sim_cli PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_include_directories(furrow_sim_cli PUBLIC ${CMAKE_CURRENT_LIST_DIR}/cli)
  target_link_libraries(furrow_sim_cli
    PUBLIC furrow_sim_scene furrow_dataset
    PRIVATE yaml-cpp opencv_calib3d Furrow::calibrate furrow_cli_parse furrow_warnings)
endif()
