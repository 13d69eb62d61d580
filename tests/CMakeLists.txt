# SPDX-License-Identifier: Apache-2.0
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
  get_filename_component(_area ${_dir} NAME)
  if(IS_DIRECTORY ${_dir} AND EXISTS ${_dir}/CMakeLists.txt)
    if(FURROW_PLUGINS STREQUAL "all" OR _area IN_LIST FURROW_PLUGINS)
      add_subdirectory(${_dir})
    endif()
  endif()
endforeach()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/integration/CMakeLists.txt)
  add_subdirectory(integration)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/eval/CMakeLists.txt)
  add_subdirectory(eval)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/calibrate/CMakeLists.txt)
  add_subdirectory(calibrate)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/ab/CMakeLists.txt)
  add_subdirectory(ab)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/packaging/CMakeLists.txt)
  add_subdirectory(packaging)
endif()
if(FURROW_HAVE_PYTHON AND TARGET furrow_pymodule)
  add_subdirectory(python)
endif()
if(FURROW_HAVE_PYTHON)
  add_subdirectory(docs)  # the examples in docs/ work (needs the interpreter only)
endif()
if(TARGET furrow_view AND FURROW_HAVE_PYTHON)
  add_subdirectory(view)
endif()

# ---- libFuzzer targets (FURROW_FUZZ=ON, clang; cmake/FurrowTesting.cmake furrow_add_fuzzer). One
# per parser of outside input, next to the tests of its area, seeds in the area's fuzz_corpus/;
# setup.sh's test_fuzz runs every one (docs/testing.md). The graph loader's is in
# tests/framework/CMakeLists.txt. The frame decoder compiles frame.cpp in, so it builds whatever
# FURROW_PLUGINS selects.
if(FURROW_FUZZ)
  furrow_add_fuzzer(fuzz_frame_decoder SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/plugins/actuation/fuzz_frame_decoder.cpp
    ${PROJECT_SOURCE_DIR}/plugins/actuation/frame.cpp)
  target_include_directories(fuzz_frame_decoder PRIVATE ${PROJECT_SOURCE_DIR}/plugins
                             ${PROJECT_SOURCE_DIR}/framework/include)
  if(TARGET furrow_dataset)
    furrow_add_fuzzer(fuzz_png_reader SOURCES plugins/io/fuzz_png_reader.cpp LIBS furrow_dataset)
    furrow_add_fuzzer(fuzz_dataset SOURCES plugins/io/fuzz_dataset.cpp LIBS furrow_dataset)
  endif()
  if(TARGET furrow_wire)
    furrow_add_fuzzer(fuzz_wire SOURCES plugins/io/fuzz_wire.cpp LIBS furrow_wire)
  endif()
  if(TARGET furrow_sim_cli)
    furrow_add_fuzzer(fuzz_scenario SOURCES plugins/sim/fuzz_scenario.cpp LIBS furrow_sim_cli)
  endif()
  if(TARGET furrow_eval)
    furrow_add_fuzzer(fuzz_tum SOURCES eval/fuzz_tum.cpp LIBS furrow_eval)
  endif()
  if(TARGET furrow_ab_cli)
    furrow_add_fuzzer(fuzz_experiment SOURCES ab/fuzz_experiment.cpp LIBS furrow_ab_cli)
  endif()
  get_property(_fuzzers GLOBAL PROPERTY FURROW_FUZZERS)
  add_custom_target(furrow_fuzzers DEPENDS ${_fuzzers})
endif()

# The plugins that handle no images preprocess without OpenCV's include path
# (tests/build/no_opencv_headers.cmake).
add_test(NAME build.no_opencv_headers
  COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          "-DEIGEN_DIRS=$<JOIN:$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>,|>"
          "-DAREAS=fusion|control|actuation|util|sim/power_tiller_model|sim/manoeuvre"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/build/no_opencv_headers.cmake)
set_tests_properties(build.no_opencv_headers PROPERTIES LABELS framework)
