# SPDX-License-Identifier: Apache-2.0
# furrow_view: the live view (docs/view.md) and the `furrow view` verb. HTTP + WebSocket by
# Boost.Beast (Debian libboost-dev, BSL-1.0, header-only with Boost.Asio): a maintained server
# instead of our own; the page (web/index.html, hand-written, no third-party script) is compiled
# into the library.
find_package(Boost 1.74 QUIET)
if(NOT Boost_FOUND)
  message(WARNING "live view skipped: install libboost-dev (Boost.Beast)")
  return()
endif()
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html FURROW_VIEW_PAGE)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html)
configure_file(src/page.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/page.cpp @ONLY)
add_library(furrow_view STATIC src/view.cpp src/taps.cpp ${CMAKE_CURRENT_BINARY_DIR}/page.cpp)
add_library(furrow_view_cli ALIAS furrow_view)  # the `furrow view` verb (framework/tools)
set_target_properties(furrow_view PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(furrow_view PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(furrow_view
  PUBLIC furrow_core
  PRIVATE Boost::headers furrow_eval furrow_cli_parse opencv_imgcodecs opencv_imgproc Threads::Threads furrow_warnings)
