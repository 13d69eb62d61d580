# SPDX-License-Identifier: Apache-2.0
# furrow_add_plugin(<name> SOURCES <src>... [LIBS <lib>...] [OUTPUT_DIR <dir>] [NO_INSTALL])
#
# Builds one node plugin: a MODULE library `furrow_<name>` (file libfurrow_<name>.so) that the
# `furrow` runtime loads with dlopen. Symbols are hidden except the plugin entry point, which the
# FURROW_PLUGIN() macro exports. The node objects are also collected in an OBJECT library
# `furrow_<name>_nodes`, which unit tests link directly to drive a node through
# furrow::testing::NodeHarness without dlopen.
#
# In this repository plugins land in <build>/lib/furrow/plugins, next to where `cmake --install`
# puts them (<prefix>/lib/furrow/plugins), so the `furrow` binary finds them without environment
# variables. Out-of-tree plugins (find_package(Furrow)) land in the caller's build folder; put that
# folder on FURROW_PLUGIN_PATH.
function(furrow_add_plugin name)
  cmake_parse_arguments(ARG "NO_INSTALL" "OUTPUT_DIR" "SOURCES;LIBS" ${ARGN})
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "furrow_add_plugin(${name}): SOURCES is empty")
  endif()
  if(TARGET Furrow::furrow)
    set(_core Furrow::furrow)
  else()
    message(FATAL_ERROR "furrow_add_plugin(${name}): target Furrow::furrow not found; call find_package(Furrow) first")
  endif()

  set(_obj furrow_${name}_nodes)
  add_library(${_obj} OBJECT ${ARG_SOURCES})
  target_link_libraries(${_obj} PUBLIC ${_core} ${ARG_LIBS})
  set_target_properties(${_obj} PROPERTIES
    POSITION_INDEPENDENT_CODE ON
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  if(TARGET furrow_warnings)
    target_link_libraries(${_obj} PRIVATE furrow_warnings)
  endif()

  set(_mod furrow_${name})
  add_library(${_mod} MODULE $<TARGET_OBJECTS:${_obj}>)
  target_link_libraries(${_mod} PRIVATE ${_obj})
  set_target_properties(${_mod} PROPERTIES
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    PREFIX "lib")
  if(ARG_OUTPUT_DIR)
    set_target_properties(${_mod} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${ARG_OUTPUT_DIR})
  elseif(DEFINED FURROW_PLUGIN_OUTPUT_DIR)
    set_target_properties(${_mod} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${FURROW_PLUGIN_OUTPUT_DIR})
  endif()
  # Unresolved symbols are errors at link time, not at dlopen time on the tractor.
  target_link_options(${_mod} PRIVATE -Wl,--no-undefined)
  # Export the entry point only: static libraries linked in (built with default visibility)
  # would otherwise leak their symbols out of the plugin.
  set(_map ${CMAKE_CURRENT_BINARY_DIR}/${_mod}.map)
  file(WRITE ${_map} "{ global: furrow_plugin_entry; local: *; };\n")
  target_link_options(${_mod} PRIVATE -Wl,--version-script=${_map})
  set_property(TARGET ${_mod} APPEND PROPERTY LINK_DEPENDS ${_map})
  if(NOT ARG_NO_INSTALL AND DEFINED FURROW_PLUGIN_INSTALL_DIR AND PROJECT_NAME STREQUAL "Furrow")
    # In-tree plugins install next to the runtime and find libfurrow two folders up.
    set_target_properties(${_mod} PROPERTIES INSTALL_RPATH "$ORIGIN/../..")
    install(TARGETS ${_mod} LIBRARY DESTINATION ${FURROW_PLUGIN_INSTALL_DIR})
  endif()
endfunction()
