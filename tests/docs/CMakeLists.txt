# SPDX-License-Identifier: Apache-2.0
# Every example in docs/ and README.md, and every contract's `Example:`, passes `furrow check`
# (tests/docs/check_docs.py says what exactly is checked). Runs with the build tree's plugins.
add_test(NAME docs.examples_check
  COMMAND ${CMAKE_COMMAND} -E env
          "FURROW_PLUGIN_PATH=${FURROW_PLUGIN_OUTPUT_DIR}"
          "PYTHONPATH=${CMAKE_BINARY_DIR}/python"
          ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_docs.py
          ${CMAKE_BINARY_DIR}/bin/furrow ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.examples_check PROPERTIES LABELS docs)

# The parameter tables in docs/*.md (<!-- params: TYPE --> regions) equal what the contracts
# print (`furrow nodes --markdown`), and every node type has one (tests/docs/param_tables.py).
add_test(NAME docs.param_tables
  COMMAND ${CMAKE_COMMAND} -E env
          "FURROW_PLUGIN_PATH=${FURROW_PLUGIN_OUTPUT_DIR}"
          ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/param_tables.py
          ${CMAKE_BINARY_DIR}/bin/furrow ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.param_tables PROPERTIES LABELS docs)

# Every source file states its licence in an SPDX line (scripts/spdx_headers.py --fix adds it).
add_test(NAME licence.spdx_headers
  COMMAND ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/spdx_headers.py ${PROJECT_SOURCE_DIR})
set_tests_properties(licence.spdx_headers PROPERTIES LABELS docs)
