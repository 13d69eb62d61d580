# SPDX-License-Identifier: Apache-2.0
# Actuation (plugins/actuation): frame encoder/decoders, the sender's fail-safe rule and the
# receiver's rules as plain code, the node through the harness (replay stamps exactly; live
# sender thread against a pseudo-terminal running the receiver rules), the node in real live
# graphs run by furrow::run_graph (error elsewhere, stop flag), and a real `furrow` process killed
# while it drives (test_receiver_kill.cpp). The frame-decoder fuzzer is at the end of
# tests/CMakeLists.txt (FURROW_FUZZ).
furrow_add_test(test_actuation
  SOURCES
    test_frame.cpp
    test_supervisor.cpp
    test_sink_node.cpp
    test_sink_graph.cpp
    test_receiver.cpp
    test_receiver_kill.cpp
  LIBS furrow_actuation_nodes furrow_actuation_core furrow_serial Threads::Threads util)
# test_nodes.hpp (t.source, t.fail) from the framework tests.
target_include_directories(test_actuation PRIVATE ${PROJECT_SOURCE_DIR}/tests/framework)
# The killed-sender test runs the furrow binary with the sim and actuation plugins.
foreach(_dep furrow furrow_sim furrow_actuation)
  if(TARGET ${_dep})
    add_dependencies(test_actuation ${_dep})
  endif()
endforeach()
