# SPDX-License-Identifier: Apache-2.0
# Simulator nodes (plugin `sim`): sim.power_tiller, sim.camera, sim.stereo_station.
# furrow_sim_scene holds the pieces the nodes share with the `furrow sim` verb (plugins/sim/cli).
if(TARGET furrow_sim_model AND TARGET furrow_sim_render)
  add_library(furrow_sim_scene STATIC ${CMAKE_CURRENT_LIST_DIR}/nodes/scene.cpp)
  set_target_properties(furrow_sim_scene PROPERTIES POSITION_INDEPENDENT_CODE ON
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  target_include_directories(furrow_sim_scene PUBLIC ${PROJECT_SOURCE_DIR}/plugins)
  target_link_libraries(furrow_sim_scene
    PUBLIC furrow_sim_model furrow_sim_render furrow_headers
    PRIVATE furrow_warnings)

  furrow_add_plugin(sim SOURCES
    ${CMAKE_CURRENT_LIST_DIR}/nodes/power_tiller_node.cpp
    ${CMAKE_CURRENT_LIST_DIR}/nodes/camera_node.cpp
    ${CMAKE_CURRENT_LIST_DIR}/nodes/stereo_station_node.cpp
    ${CMAKE_CURRENT_LIST_DIR}/nodes/plugin.cpp
    LIBS furrow_sim_scene)
endif()
