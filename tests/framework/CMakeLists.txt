# SPDX-License-Identifier: Apache-2.0
# Framework tests: loader, parser/validator, harness, executor, CLI; and the graph-loader fuzzer.

# ---- loader fixtures: tiny real plugins, each case in its own folder so that none of them lands in
# the main plugin folder (${FURROW_PLUGIN_OUTPUT_DIR}) where `furrow nodes` would see them.
set(FURROW_FIXTURE_DIR ${CMAKE_BINARY_DIR}/tests/plugins_fixture)
set(_fx ${CMAKE_CURRENT_SOURCE_DIR}/plugins)

# (a) a good plugin
furrow_add_plugin(fixture_good SOURCES ${_fx}/fixture_nodes.cpp ${_fx}/fixture_plugin.cpp
                  OUTPUT_DIR ${FURROW_FIXTURE_DIR}/good NO_INSTALL)
# (b) a shared library without the entry point
add_library(fixture_no_entry MODULE ${_fx}/no_entry.cpp)
set_target_properties(fixture_no_entry PROPERTIES
  PREFIX "lib" OUTPUT_NAME fixture_no_entry
  LIBRARY_OUTPUT_DIRECTORY ${FURROW_FIXTURE_DIR}/no_entry)
# (c) the same sources built for another ABI major (the definitions go to the object library,
# which is what compiles the sources)
furrow_add_plugin(fixture_abi_major SOURCES ${_fx}/fixture_nodes.cpp ${_fx}/fixture_plugin.cpp
                  OUTPUT_DIR ${FURROW_FIXTURE_DIR}/abi_major NO_INSTALL)
target_compile_definitions(furrow_fixture_abi_major_nodes PRIVATE
  FURROW_PLUGIN_ABI_MAJOR=99 FIXTURE_EXPECT_ABI_MAJOR=99)
# (d) a newer ABI minor than the runtime's
furrow_add_plugin(fixture_abi_minor SOURCES ${_fx}/fixture_nodes.cpp ${_fx}/fixture_plugin.cpp
                  OUTPUT_DIR ${FURROW_FIXTURE_DIR}/abi_minor NO_INSTALL)
target_compile_definitions(furrow_fixture_abi_minor_nodes PRIVATE
  FURROW_PLUGIN_ABI_MINOR=7 FIXTURE_EXPECT_ABI_MINOR=7)
# (e) a text file named like a plugin
file(MAKE_DIRECTORY ${FURROW_FIXTURE_DIR}/junk)
file(WRITE ${FURROW_FIXTURE_DIR}/junk/libjunk.so "this is not a shared library\n")
# (f) two plugins registering the same type name, in one folder
foreach(_which a b)
  furrow_add_plugin(fixture_dup_${_which} SOURCES ${_fx}/fixture_nodes.cpp ${_fx}/fixture_plugin.cpp
                    OUTPUT_DIR ${FURROW_FIXTURE_DIR}/dup NO_INSTALL)
  target_compile_definitions(furrow_fixture_dup_${_which}_nodes PRIVATE
    FIXTURE_TYPE_NAME="fixture.dup" FIXTURE_PLUGIN_NAME="dup_${_which}")
endforeach()
# (g) nodes that crash, abort, exit, hang or throw non-std exceptions (test_faults.cpp)
furrow_add_plugin(fixture_faults SOURCES ${_fx}/fault_nodes.cpp
                  OUTPUT_DIR ${FURROW_FIXTURE_DIR}/faults NO_INSTALL)
# (h) libraries whose static constructor segfaults / calls exit(0), each in its own folder
foreach(_how segv exit)
  furrow_add_plugin(fixture_ctor_${_how} SOURCES ${_fx}/bad_constructor.cpp
                    OUTPUT_DIR ${FURROW_FIXTURE_DIR}/ctor_${_how} NO_INSTALL)
endforeach()
target_compile_definitions(furrow_fixture_ctor_exit_nodes PRIVATE BAD_CONSTRUCTOR_EXIT=1)
set(_fixture_targets furrow_fixture_good fixture_no_entry furrow_fixture_abi_major
    furrow_fixture_abi_minor furrow_fixture_dup_a furrow_fixture_dup_b furrow_fixture_faults
    furrow_fixture_ctor_segv furrow_fixture_ctor_exit)

# ---- test executables
set(_fw_defs
  FURROW_TEST_PLUGIN_DIR="${FURROW_PLUGIN_OUTPUT_DIR}"
  FURROW_TEST_FIXTURE_DIR="${FURROW_FIXTURE_DIR}"
  FURROW_TEST_BINARY="${CMAKE_BINARY_DIR}/bin/furrow"
  FURROW_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

furrow_add_test(test_framework_loader SOURCES test_loader.cpp LIBS Furrow::furrow ${CMAKE_DL_LIBS})
furrow_add_test(test_framework_graph SOURCES test_graph.cpp LIBS Furrow::furrow)
furrow_add_test(test_framework_harness SOURCES test_harness.cpp LIBS Furrow::furrow)
furrow_add_test(test_framework_executor SOURCES test_executor.cpp LIBS Furrow::furrow)
furrow_add_test(test_framework_cli SOURCES test_cli.cpp LIBS Furrow::furrow nlohmann_json::nlohmann_json)
furrow_add_test(test_framework_typed_outputs SOURCES test_typed_outputs.cpp LIBS Furrow::furrow)
# Crash isolation and output durability through the real binary (fixture "faults" plugin).
furrow_add_test(test_framework_faults SOURCES test_faults.cpp LIBS Furrow::furrow)
furrow_add_test(test_framework_output_file SOURCES test_output_file.cpp LIBS Furrow::furrow)
# Subgraphs (include:) and every ready graph in graphs/ validated against the plugins.
furrow_add_test(test_framework_graph_include SOURCES test_graph_include.cpp LIBS Furrow::furrow)
# Header-only helpers (furrow/angle.hpp, furrow/clock.hpp): no libfurrow.
furrow_add_test(test_framework_headers SOURCES test_angle.cpp test_clock.cpp LIBS furrow_headers)
foreach(_t loader graph graph_include harness executor cli typed_outputs faults output_file)
  target_compile_definitions(test_framework_${_t} PRIVATE ${_fw_defs})
  if(TARGET furrow_util)
    add_dependencies(test_framework_${_t} furrow_util)
  endif()
endforeach()
add_dependencies(test_framework_loader ${_fixture_targets})
add_dependencies(test_framework_cli furrow)
# ReadyGraphs.AllValidate loads every plugin the ready graphs use; in a tree built with fewer
# (FURROW_PLUGINS, the sanitizer trees) it skips, naming the ones missing.
set(_missing_plugins "")
foreach(_p actuation capture control fusion io sim stereo undistort vo python)
  if(TARGET furrow_${_p})
    add_dependencies(test_framework_graph_include furrow_${_p})
  else()
    string(APPEND _missing_plugins " ${_p}")
  endif()
endforeach()
target_compile_definitions(test_framework_graph_include PRIVATE
  FURROW_TEST_MISSING_PLUGINS="${_missing_plugins}")
add_dependencies(test_framework_faults furrow furrow_plugin_scanner ${_fixture_targets})
add_dependencies(test_framework_loader furrow_plugin_scanner)

# ---- libFuzzer target (FURROW_FUZZ, clang). The parser and validator sources are compiled into the
# fuzzer itself; no dlopen.
if(FURROW_FUZZ)
  set(_src ${PROJECT_SOURCE_DIR}/framework/src)
  # Links the framework library (built instrumented in the fuzz tree) rather than a list of its
  # sources: the loader now reaches the crash context and the output files.
  furrow_add_fuzzer(fuzz_graph_loader SOURCES fuzz_graph_loader.cpp
    LIBS furrow_core yaml-cpp opencv_core Eigen3::Eigen Threads::Threads ${CMAKE_DL_LIBS})
  target_include_directories(fuzz_graph_loader PRIVATE ${PROJECT_SOURCE_DIR}/framework/include)
  target_compile_definitions(fuzz_graph_loader PRIVATE
    FURROW_PLUGIN_RELDIR="${FURROW_PLUGIN_INSTALL_DIR}")
endif()

# `ctest -L framework` runs these; `furrow_framework_tests` builds them (and what they need), for
# the sanitizer build in setup.sh.
set(_fw_tests test_framework_loader test_framework_graph test_framework_harness
    test_framework_executor test_framework_cli test_framework_typed_outputs test_framework_headers
    test_framework_graph_include test_framework_faults test_framework_output_file)
add_custom_target(furrow_framework_tests DEPENDS ${_fw_tests} furrow furrow_util ${_fixture_targets})
