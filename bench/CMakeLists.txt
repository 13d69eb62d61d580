# SPDX-License-Identifier: Apache-2.0

include(${CMAKE_CURRENT_SOURCE_DIR}/fusion.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/executor.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/graph.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/render.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/vo.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/capture.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/vo_chain.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/stereo.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/replay.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/onboard.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/python.cmake OPTIONAL)
