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

# ---- libFuzzer target for the actuator frame decoder (clang only; tests/framework/CMakeLists.txt
# stops with a clear message for another compiler). frame.cpp is compiled into the fuzzer itself
# (coverage + sanitizers, no plugin needed), so it builds whatever FURROW_PLUGINS selects.
# Run it on a copy of the seeds (libFuzzer adds what it finds to the first corpus folder):
#   corpus=$(mktemp -d) && cp tests/plugins/actuation/fuzz_corpus/* "$corpus"/
#   build-fuzz/tests/fuzz_frame_decoder -max_total_time=60 "$corpus"
if(FURROW_FUZZ)
  add_executable(fuzz_frame_decoder
    ${CMAKE_CURRENT_SOURCE_DIR}/plugins/actuation/fuzz_frame_decoder.cpp
    ${PROJECT_SOURCE_DIR}/plugins/actuation/frame.cpp)
  target_include_directories(fuzz_frame_decoder PRIVATE ${PROJECT_SOURCE_DIR}/plugins)
  target_compile_features(fuzz_frame_decoder PRIVATE cxx_std_17)
  target_compile_options(fuzz_frame_decoder PRIVATE
    -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer -g)
  target_link_options(fuzz_frame_decoder PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_frame_decoder PRIVATE furrow_warnings)
  set_target_properties(fuzz_frame_decoder PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
endif()
