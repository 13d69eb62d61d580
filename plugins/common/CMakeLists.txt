# SPDX-License-Identifier: Apache-2.0
# Code shared by several plugin areas; not a plugin (no FURROW_PLUGIN, nothing dlopen'ed).
# plugins/CMakeLists.txt adds this folder first, whatever FURROW_PLUGINS selects.
#
# furrow_serial: a byte sink for command frames, a raw termios serial port or a dry-run file
# (stereo.servo_tracker's Maestro frames, actuation.sink's actuator frames).
add_library(furrow_serial STATIC serial_link.cpp)
set_target_properties(furrow_serial PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(furrow_serial PUBLIC ${PROJECT_SOURCE_DIR}/plugins)
target_link_libraries(furrow_serial PRIVATE furrow_warnings)
