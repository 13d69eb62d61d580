# SPDX-License-Identifier: Apache-2.0
# The furrow Python module and python.node (docs/python.md), driven by Debian's python3 with the
# module from the build tree. One small dataset (scenarios/small_default.yaml, 4 s) is simulated
# once for all of them (fixture python_dataset).
set(_data ${CMAKE_BINARY_DIR}/tests/data/small_default)
set(_env
  "PYTHONPATH=${CMAKE_BINARY_DIR}/python"
  "FURROW_PLUGIN_PATH=${FURROW_PLUGIN_OUTPUT_DIR}"
  "FURROW_BIN=${CMAKE_BINARY_DIR}/bin/furrow"
  "FURROW_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
  "FURROW_TEST_DATASET=${_data}"
  "FURROW_TEST_OUT=${CMAKE_BINARY_DIR}/tests/python_out")
add_test(NAME python.dataset_fixture
  COMMAND ${CMAKE_COMMAND} -E env ${_env} ${Python_EXECUTABLE}
          ${CMAKE_CURRENT_SOURCE_DIR}/make_dataset.py)
set_tests_properties(python.dataset_fixture PROPERTIES FIXTURES_SETUP small_dataset LABELS python)
foreach(_case import graph dataset eval nodes math)
  add_test(NAME python.${_case}
    COMMAND ${CMAKE_COMMAND} -E env ${_env} ${Python_EXECUTABLE} -m unittest -v test_${_case}
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(python.${_case} PROPERTIES LABELS python FIXTURES_REQUIRED small_dataset)
endforeach()
