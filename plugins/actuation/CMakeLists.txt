# SPDX-License-Identifier: Apache-2.0
# Actuation (thesis 3.1-3.2): actuator frames to the power tiller's XBee serial link with a
# fail-safe. furrow_actuation_core (frame encoder/decoders, the sender's fail-safe state machine,
# the receiver's rules; no framework types) is shared by the node, the tests, the tools and the
# fuzzer (tests/CMakeLists.txt, FURROW_FUZZ); the serial port is furrow_serial (plugins/common).
add_library(furrow_actuation_core STATIC frame.cpp supervisor.cpp receiver.cpp)
set_target_properties(furrow_actuation_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(furrow_actuation_core PUBLIC ${PROJECT_SOURCE_DIR}/plugins)
target_link_libraries(furrow_actuation_core PUBLIC furrow_headers PRIVATE furrow_warnings)

furrow_add_plugin(actuation SOURCES
  actuation_sink_node.cpp
  plugin.cpp
  LIBS furrow_actuation_core furrow_serial Threads::Threads)

# Dry-run file / serial capture -> CSV.
add_executable(furrow_actuation_decode tools/decode_frames.cpp)
set_target_properties(furrow_actuation_decode PROPERTIES OUTPUT_NAME furrow-actuation-decode)
target_link_libraries(furrow_actuation_decode PRIVATE furrow_actuation_core furrow_cli_parse furrow_warnings)
install(TARGETS furrow_actuation_decode RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The reference receiver: the vehicle's rules (receiver.hpp) on a serial port or a pseudo-terminal,
# acknowledging every frame; logs what the vehicle would apply (docs/actuation.md).
add_executable(furrow_actuation_receiver tools/receiver.cpp)
set_target_properties(furrow_actuation_receiver PROPERTIES OUTPUT_NAME furrow-actuation-receiver)
target_link_libraries(furrow_actuation_receiver PRIVATE furrow_actuation_core furrow_serial furrow_cli_parse
  furrow_warnings util)
install(TARGETS furrow_actuation_receiver RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
