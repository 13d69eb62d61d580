# SPDX-License-Identifier: Apache-2.0
# packaging/: the systemd unit's stop semantics against the real `furrow` binary (skips when the
# binary or the util plugin is missing).
furrow_add_test(test_packaging
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_systemd_unit.cpp
  LIBS Furrow::furrow)
foreach(_dep furrow furrow_util)
  if(TARGET ${_dep})
    add_dependencies(test_packaging ${_dep})
  endif()
endforeach()
