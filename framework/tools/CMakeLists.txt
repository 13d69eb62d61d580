# SPDX-License-Identifier: Apache-2.0
add_executable(furrow furrow_main.cpp cli_common.cpp freeze.cpp)
target_link_libraries(furrow PRIVATE furrow_core furrow_cli_parse yaml-cpp furrow_warnings)
# Verbs implemented by libraries elsewhere in the tree, each exposing
#   int furrow::<verb>::run_<verb>_cli(const std::vector<std::string>&, std::ostream&, std::ostream&)
# in the header <verb>_cli.hpp of its include path (see furrow_main.cpp); `import` is in
# furrow::importer (a C++20 keyword cannot name a namespace safely).
foreach(_verb eval sim calibrate ab view import)
  if(TARGET furrow_${_verb}_cli)
    string(TOUPPER ${_verb} _VERB)
    target_link_libraries(furrow PRIVATE furrow_${_verb}_cli)
    target_compile_definitions(furrow PRIVATE FURROW_HAVE_${_VERB}_CLI=1)
  endif()
endforeach()
# The installed binary finds libfurrow in ../lib and its plugins in ../lib/furrow/plugins.
set_target_properties(furrow PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS furrow RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The plugin scanner (docs/plugin_abi.md, "Crashes"): next to the plugin folder, where
# furrow::plugin_scanner_path() looks for it (<bin>/../lib/furrow/furrow-plugin-scanner).
add_executable(furrow_plugin_scanner plugin_scanner.cpp)
target_link_libraries(furrow_plugin_scanner PRIVATE furrow_core furrow_warnings)
get_filename_component(_scanner_dir ${FURROW_PLUGIN_INSTALL_DIR} DIRECTORY)
set_target_properties(furrow_plugin_scanner PROPERTIES
  OUTPUT_NAME furrow-plugin-scanner
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/${_scanner_dir}
  INSTALL_RPATH "$ORIGIN/..")
install(TARGETS furrow_plugin_scanner RUNTIME DESTINATION ${_scanner_dir})
add_dependencies(furrow furrow_plugin_scanner)
