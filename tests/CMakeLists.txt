add_library(furrow_test_support INTERFACE)
target_include_directories(furrow_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(furrow_test_support INTERFACE
  FURROW_SHARED_DATA_DIR="${FURROW_SHARED_DATA_DIR}"
  FURROW_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  FURROW_BINARY_DIR="${PROJECT_BINARY_DIR}")

add_subdirectory(framework)
# Tests mirror the source tree: tests/plugins/<area>/ for plugins/<area>/.
file(GLOB _areas LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/plugins/*)
foreach(_dir ${_areas})
  if(IS_DIRECTORY ${_dir} AND EXISTS ${_dir}/CMakeLists.txt)
    add_subdirectory(${_dir})
  endif()
endforeach()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/integration/CMakeLists.txt)
  add_subdirectory(integration)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/eval/CMakeLists.txt)
  add_subdirectory(eval)
endif()
