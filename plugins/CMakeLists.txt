# SPDX-License-Identifier: Apache-2.0
# Every folder here with a CMakeLists.txt is one plugin area (capture, undistort, vo, ...).
# FURROW_PLUGINS selects areas (e.g. -DFURROW_PLUGINS="util;vo"); "all" builds every one.
set(FURROW_PLUGINS "all" CACHE STRING "Plugin areas to build (semicolon list, or all)")
# common/ is not a plugin but libraries the areas share (furrow_serial): always added, first.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/common/CMakeLists.txt)
  add_subdirectory(common)
endif()
file(GLOB _areas LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(_dir ${_areas})
  get_filename_component(_area ${_dir} NAME)
  if(_area STREQUAL "common")
    continue()
  endif()
  if(IS_DIRECTORY ${_dir} AND EXISTS ${_dir}/CMakeLists.txt)
    if(FURROW_PLUGINS STREQUAL "all" OR _area IN_LIST FURROW_PLUGINS)
      add_subdirectory(${_dir})
    endif()
  endif()
endforeach()
