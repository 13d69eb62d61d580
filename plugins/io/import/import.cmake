# SPDX-License-Identifier: Apache-2.0
# `furrow import` verb: outside recordings -> dataset folders (docs/dataset.md "Importing a
# recording"). The furrow CLI links furrow_import_cli when this target exists
# (framework/tools/CMakeLists.txt) and includes "import_cli.hpp". The time-offset estimate runs the
# plain OpenCV VO of plugins/vo (furrow_vo_core), so the verb needs the vo area too.
if(TARGET furrow_dataset AND (FURROW_PLUGINS STREQUAL "all" OR "vo" IN_LIST FURROW_PLUGINS))
  add_library(furrow_import_cli STATIC
    ${CMAKE_CURRENT_LIST_DIR}/text_table.cpp
    ${CMAKE_CURRENT_LIST_DIR}/image_source.cpp
    ${CMAKE_CURRENT_LIST_DIR}/groundtruth.cpp
    ${CMAKE_CURRENT_LIST_DIR}/calibration.cpp
    ${CMAKE_CURRENT_LIST_DIR}/time_offset.cpp
    ${CMAKE_CURRENT_LIST_DIR}/import_cli.cpp)
  set_target_properties(furrow_import_cli PROPERTIES POSITION_INDEPENDENT_CODE ON)
  # "import_cli.hpp" for the CLI, "io/import/*.hpp" for the rest (from plugins/).
  target_include_directories(furrow_import_cli PUBLIC ${CMAKE_CURRENT_LIST_DIR}
                             ${PROJECT_SOURCE_DIR}/plugins)
  target_link_libraries(furrow_import_cli
    PUBLIC furrow_dataset furrow_vo_core opencv_core opencv_imgcodecs opencv_imgproc
           opencv_videoio Eigen3::Eigen
    PRIVATE furrow_cli_parse yaml-cpp furrow_warnings)
endif()
