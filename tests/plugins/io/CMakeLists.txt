# SPDX-License-Identifier: Apache-2.0
# Dataset reader/writer and the io nodes (capture.dataset, io.tum_sink, io.record), and the
# network bridge (io.publish / io.subscribe, wire codec; docs/network.md).
if(TARGET furrow_io_nodes)
  furrow_add_test(test_io_dataset
    SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_dataset.cpp
    LIBS furrow_io_nodes furrow_dataset)
  # CsvSinkWritesServoAndActuatorValues runs util.csv_sink from the built plugin (skips without).
  if(TARGET furrow_util)
    add_dependencies(test_io_dataset furrow_util furrow_io)
  endif()
  furrow_add_test(test_io_png_reader
    SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_png_reader.cpp
    LIBS furrow_dataset)
  furrow_add_test(test_io_wire
    SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_wire.cpp
    LIBS furrow_wire)
  # Loopback publish/subscribe, link loss, and a live graph with fusion.ekf (skips without it).
  furrow_add_test(test_io_network
    SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_network.cpp
    LIBS furrow_io_nodes furrow_wire furrow_curve)
  add_dependencies(test_io_network furrow_keygen)
  if(TARGET furrow_fusion)
    add_dependencies(test_io_network furrow_fusion)
  endif()
  # graphs/station.yaml + graphs/tractor.yaml as two `furrow` processes against
  # graphs/field_test.yaml in one; skips when the binary or a needed plugin is missing.
  furrow_add_test(test_io_split_graphs
    SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_split_graphs.cpp
    LIBS Furrow::furrow)
  foreach(_dep furrow furrow_io furrow_vo furrow_undistort furrow_stereo furrow_fusion furrow_util furrow_sim)
    if(TARGET ${_dep})
      add_dependencies(test_io_split_graphs ${_dep})
    endif()
  endforeach()
endif()
# `furrow import` (plugins/io/import/): its pieces, and the verb end to end on recordings made here.
if(TARGET furrow_import_cli)
  furrow_add_test(test_io_import
    SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_import.cpp
    LIBS furrow_import_cli)
  furrow_add_test(test_io_import_cli
    SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_import_cli.cpp
    LIBS furrow_import_cli furrow_dataset)
endif()
