# SPDX-License-Identifier: Apache-2.0
# furrow ab: a toy experiment that really runs (fixture plugin: circle source + TUM sink).
set(_fixture_dir ${CMAKE_BINARY_DIR}/tests/ab_fixture_plugins)
furrow_add_plugin(ab_fixture SOURCES fixture_nodes.cpp OUTPUT_DIR ${_fixture_dir} NO_INSTALL)

furrow_add_test(test_ab
  SOURCES test_ab.cpp
  LIBS furrow_ab_cli)
add_dependencies(test_ab furrow furrow_ab_fixture)
target_compile_definitions(test_ab PRIVATE
  FURROW_AB_FIXTURE_DIR="${_fixture_dir}"
  FURROW_AB_FURROW_BIN="$<TARGET_FILE:furrow>"
  FURROW_AB_WORK_DIR="${CMAKE_BINARY_DIR}/tests/ab_work")
