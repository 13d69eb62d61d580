# SPDX-License-Identifier: Apache-2.0
include(${CMAKE_CURRENT_SOURCE_DIR}/model.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/render.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/nodes.cmake OPTIONAL)
