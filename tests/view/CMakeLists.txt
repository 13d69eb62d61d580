# SPDX-License-Identifier: Apache-2.0
# The live view (docs/view.md): a real headless browser (Debian chromium) against a replayed run.
# The screenshot stays in the build folder: build/tests/view/field_test_view.png.
# Without chromium the test fails with a message (setup.sh installs it): it never passes silently.
find_package(Boost 1.74 REQUIRED)
find_program(FURROW_CHROMIUM NAMES chromium chromium-browser)
set(_data ${CMAKE_BINARY_DIR}/tests/data/small_default)
add_test(NAME view.browser
  COMMAND ${CMAKE_COMMAND} -E env
          "FURROW_BIN=${CMAKE_BINARY_DIR}/bin/furrow"
          "FURROW_PLUGIN_PATH=${FURROW_PLUGIN_OUTPUT_DIR}"
          "FURROW_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
          "FURROW_TEST_DATASET=${_data}"
          "FURROW_CHROMIUM=${FURROW_CHROMIUM}"
          "FURROW_VIEW_ARTEFACTS=${CMAKE_BINARY_DIR}/tests/view"
          ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_view_browser.py)
set_tests_properties(view.browser PROPERTIES LABELS view FIXTURES_REQUIRED small_dataset TIMEOUT 300)
furrow_add_test(test_view SOURCES test_view_server.cpp LIBS furrow_view Boost::headers)
