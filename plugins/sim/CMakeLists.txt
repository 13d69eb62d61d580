# SPDX-License-Identifier: Apache-2.0
# Simulator: vehicle model (this folder) and synthetic sensors (render/).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/model.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/model.cmake)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/render/CMakeLists.txt)
  add_subdirectory(render)
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/nodes.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/cli.cmake OPTIONAL)
