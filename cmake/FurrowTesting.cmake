# SPDX-License-Identifier: Apache-2.0
include(GoogleTest)
# furrow_add_test(NAME SOURCES src... [LIBS lib...] [LABELS label...])
# One GoogleTest executable; its tests are registered with CTest one by one, labelled by the folder
# below tests/ they live in (framework, eval, plugins + the area, ...), so `ctest -L framework`
# or `ctest -L vo` runs a part.
function(furrow_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  file(RELATIVE_PATH _rel ${PROJECT_SOURCE_DIR}/tests ${CMAKE_CURRENT_SOURCE_DIR})
  string(REPLACE "/" ";" _labels "${_rel}")
  # The folder labels go on the directory (CTest gives them to every test defined there): passed
  # through gtest_discover_tests' PROPERTIES, a list of labels is split into separate arguments
  # and only the first survives (`ctest -L vo` used to match nothing).
  set_property(DIRECTORY APPEND PROPERTY LABELS ${_labels})
  set(_props ENVIRONMENT "FURROW_PLUGIN_PATH=${FURROW_PLUGIN_OUTPUT_DIR}")
  if(ARG_LABELS)
    list(LENGTH ARG_LABELS _n)
    if(_n GREATER 1)
      message(FATAL_ERROR "furrow_add_test(${name}): give at most one extra label (same reason)")
    endif()
    list(APPEND _props LABELS ${ARG_LABELS})
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} furrow_test_support GTest::gtest GTest::gtest_main furrow_warnings)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ${_props})
endfunction()

# furrow_add_fuzzer(NAME SOURCES src... [LIBS lib...]): a libFuzzer target in build/tests/ (only
# with FURROW_FUZZ=ON and clang, which instruments every library of the tree for coverage, ASan
# and UBSan; the top-level CMakeLists.txt). setup.sh's test_fuzz runs each one on a copy of its
# seeds, for a fixed time; docs/testing.md says how to run one alone and replay a crash.
function(furrow_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_features(${name} PRIVATE cxx_std_17)
  target_compile_options(${name} PRIVATE -g)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} furrow_warnings)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  set_property(GLOBAL APPEND PROPERTY FURROW_FUZZERS ${name})
endfunction()
