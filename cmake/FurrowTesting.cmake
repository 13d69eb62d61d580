include(GoogleTest)
# furrow_add_test(NAME SOURCES src... [LIBS lib...] [LABELS label...])
# One GoogleTest executable; its tests are registered with CTest one by one, labelled by the folder
# below tests/ they live in (framework, eval, plugins + the area, ...), so `ctest -L framework`
# or `ctest -L vo` runs a part.
function(furrow_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  file(RELATIVE_PATH _rel ${PROJECT_SOURCE_DIR}/tests ${CMAKE_CURRENT_SOURCE_DIR})
  string(REPLACE "/" ";" _labels "${_rel}")
  list(APPEND _labels ${ARG_LABELS})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} furrow_test_support GTest::gtest GTest::gtest_main furrow_warnings)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "FURROW_PLUGIN_PATH=${FURROW_PLUGIN_OUTPUT_DIR}"
                                  LABELS "${_labels}")
endfunction()
