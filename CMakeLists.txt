# SPDX-License-Identifier: Apache-2.0
cmake_minimum_required(VERSION 3.20)
project(Furrow VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Vision-based localization of small farm vehicles on a oneTBB dataflow runtime")

option(FURROW_BUILD_TESTS "Build the GoogleTest suites" ON)
option(FURROW_BUILD_BENCHMARKS "Build the Google Benchmark binaries" ON)
option(FURROW_BUILD_PLUGINS "Build the node plugins" ON)
# FURROW_SANITIZE: OFF, address (AddressSanitizer + UndefinedBehaviorSanitizer; ON means the
# same, as it did when this was a bool) or thread (ThreadSanitizer). docs/testing.md.
set(FURROW_SANITIZE OFF CACHE STRING "Sanitizer build: OFF, address (ASan+UBSan, also ON) or thread (TSan)")
set_property(CACHE FURROW_SANITIZE PROPERTY STRINGS OFF address thread)
option(FURROW_FUZZ "Build libFuzzer targets (needs clang; instruments every library for ASan+UBSan)" OFF)
option(FURROW_BUILD_PYTHON "Build the furrow Python module and the python.node plugin" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_program(FURROW_CCACHE ccache)
if(FURROW_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${FURROW_CCACHE})
endif()

include(GNUInstallDirs)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(FurrowWarnings)

# Build tree mirrors the install tree so the `furrow` binary finds its plugins the same way in
# both: <prefix>/bin/furrow and <prefix>/lib/furrow/plugins/*.so.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(FURROW_PLUGIN_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/furrow/plugins)
set(FURROW_PLUGIN_OUTPUT_DIR ${CMAKE_BINARY_DIR}/${FURROW_PLUGIN_INSTALL_DIR})
set(FURROW_SHARED_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../shared/data)

string(TOLOWER "${FURROW_SANITIZE}" _furrow_sanitize)
if(_furrow_sanitize MATCHES "^(address|on|yes|true|1)$" OR FURROW_FUZZ)
  # vptr is off: oneTBB's flow-graph headers downcast in destruct_and_deallocate in a way UBSan's
  # vptr check rejects (a false positive inside the library, not in Furrow's code).
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=vptr -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined -fno-sanitize=vptr)
elseif(_furrow_sanitize STREQUAL "thread")
  # oneTBB's scheduler (Debian's libtbb.so) is not instrumented, so TSan cannot see its task
  # hand-offs: docs/testing.md ("Status") says what that means for setup.sh's test_tsan.
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC warns about every std::atomic_thread_fence in oneTBB's headers (TSan ignores fences);
    # Furrow's own code uses none.
    add_compile_options(-Wno-tsan)
  endif()
elseif(NOT _furrow_sanitize MATCHES "^(off|no|false|0|)$")
  message(FATAL_ERROR "FURROW_SANITIZE=${FURROW_SANITIZE}: expected OFF, address (or ON) or thread")
endif()
if(FURROW_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "FURROW_FUZZ needs clang++ (CXX=clang++), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  # Coverage feedback from every library a fuzzer links, not only from its own file; the fuzzers
  # link libFuzzer's main (furrow_add_fuzzer in cmake/FurrowTesting.cmake).
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Threads REQUIRED)
find_package(TBB REQUIRED)
find_package(yaml-cpp REQUIRED)
# Header-only: CLI11 parses every verb's command line, nlohmann-json every JSON file we write or read.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d video features2d)

include(FurrowPlugin)

# Python (docs/python.md): Debian's python3 (python3-dev, python3-numpy) and pybind11-dev.
# Debian's interpreter, not one found first on PATH (pyenv, a venv): the module is for the
# python3 that has python3-numpy, and the .deb installs it where that python3 looks.
set(FURROW_HAVE_PYTHON OFF)
if(FURROW_BUILD_PYTHON)
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The python3 the furrow module is built for")
  endif()
  find_package(Python 3 COMPONENTS Interpreter Development)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG QUIET)
  if(Python_FOUND AND pybind11_FOUND)
    set(FURROW_HAVE_PYTHON ON)
  else()
    message(WARNING "Python module and python.node skipped: install pybind11-dev and python3-dev")
  endif()
endif()

add_subdirectory(framework)
if(FURROW_BUILD_PLUGINS)
  add_subdirectory(plugins)
endif()
if(FURROW_HAVE_PYTHON)
  add_subdirectory(python)  # after the plugins: it links their math libraries
endif()
# After the plugins: the CLI links the verb libraries (sim, calibrate, ab) that exist.
add_subdirectory(framework/tools)
if(FURROW_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(FurrowTesting)
  add_subdirectory(tests)
endif()
if(FURROW_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
install(DIRECTORY graphs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/furrow/graphs)
add_subdirectory(packaging)
