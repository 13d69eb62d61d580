# SPDX-License-Identifier: Apache-2.0
# io: dataset folders (docs/dataset.md) and the network bridge (docs/network.md).
# `furrow_dataset` is the streaming reader/writer library that the nodes, the `furrow sim` verb
# and the tests share; the plugin holds capture.dataset, io.tum_sink, io.record, and
# io.publish / io.subscribe (ZeroMQ; `furrow_wire` is their wire codec).
# libdeflate (Debian libdeflate-dev): inflates the dataset PNGs about twice as fast as zlib, which
# is most of a replay's CPU (png_reader.hpp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(DEFLATE REQUIRED IMPORTED_TARGET libdeflate)
add_library(furrow_dataset STATIC dataset.cpp png_reader.cpp png_writer.cpp)
add_library(Furrow::dataset ALIAS furrow_dataset)
set_target_properties(furrow_dataset PROPERTIES
  POSITION_INDEPENDENT_CODE ON
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
# Code includes "io/dataset.hpp".
target_include_directories(furrow_dataset PUBLIC ${PROJECT_SOURCE_DIR}/plugins)
target_link_libraries(furrow_dataset
  PUBLIC Furrow::furrow opencv_core opencv_imgcodecs opencv_imgproc
  PRIVATE yaml-cpp PkgConfig::DEFLATE furrow_warnings)

pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)
add_library(furrow_wire STATIC wire.cpp)
set_target_properties(furrow_wire PROPERTIES
  POSITION_INDEPENDENT_CODE ON
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(furrow_wire PUBLIC ${PROJECT_SOURCE_DIR}/plugins)
target_link_libraries(furrow_wire PUBLIC Furrow::furrow opencv_core PRIVATE furrow_warnings)

# Peer trust of the network nodes: CURVE key files, the ZAP handler, handshake monitoring.
add_library(furrow_curve STATIC curve.cpp)
set_target_properties(furrow_curve PROPERTIES
  POSITION_INDEPENDENT_CODE ON
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(furrow_curve PUBLIC ${PROJECT_SOURCE_DIR}/plugins)
target_link_libraries(furrow_curve PUBLIC PkgConfig::ZMQ PRIVATE furrow_warnings)

furrow_add_plugin(io SOURCES
  capture_dataset.cpp
  tum_sink.cpp
  record.cpp
  publish.cpp
  subscribe.cpp
  plugin.cpp
  LIBS furrow_dataset furrow_wire furrow_curve PkgConfig::ZMQ)

# `furrow-keygen NAME`: a CURVE key pair for a station or a tractor (docs/deploy.md).
add_executable(furrow_keygen tools/keygen.cpp)
set_target_properties(furrow_keygen PROPERTIES OUTPUT_NAME furrow-keygen)
target_link_libraries(furrow_keygen PRIVATE furrow_curve furrow_cli_parse furrow_warnings)
install(TARGETS furrow_keygen RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
include(${CMAKE_CURRENT_SOURCE_DIR}/import/import.cmake OPTIONAL)
