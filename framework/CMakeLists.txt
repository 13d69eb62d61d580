# SPDX-License-Identifier: Apache-2.0
# libfurrow: the runtime (packets, contracts, graph parser/validator, plugin loader, executor,
# test harness). Shared, so plugins and the `furrow` binary use one copy of it.
add_library(furrow_core SHARED
  src/crash.cpp
  src/executor.cpp
  src/graph.cpp
  src/input_assembler.cpp
  src/node.cpp
  src/output_file.cpp
  src/params.cpp
  src/registry.cpp
  src/testing.cpp)
add_library(Furrow::furrow ALIAS furrow_core)
set_target_properties(furrow_core PROPERTIES
  OUTPUT_NAME furrow
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}
  EXPORT_NAME furrow)
target_compile_features(furrow_core PUBLIC cxx_std_17)
target_include_directories(furrow_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(furrow_core
  PUBLIC opencv_core Eigen3::Eigen Threads::Threads
  PRIVATE TBB::tbb yaml-cpp nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS} furrow_warnings)
target_compile_definitions(furrow_core PRIVATE FURROW_PLUGIN_RELDIR="${FURROW_PLUGIN_INSTALL_DIR}")

# furrow_headers: framework/include for the header-only helpers (furrow/angle.hpp) used by the
# plain-C++ libraries that must not link libfurrow (furrow_eval, the plugins' *_core libraries).
# Build tree only: it is not exported, so targets in FurrowTargets must not link it.
add_library(furrow_headers INTERFACE)
add_library(Furrow::headers ALIAS furrow_headers)
target_compile_features(furrow_headers INTERFACE cxx_std_17)
target_include_directories(furrow_headers INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)

# furrow_cli_parse: <furrow/cli_parse.hpp>, the CLI11 front every verb's parser goes through (same
# --help, same usage errors). Build tree only, like furrow_headers.
add_library(furrow_cli_parse INTERFACE)
target_include_directories(furrow_cli_parse INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cli>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)  # furrow/edit_distance.hpp
target_link_libraries(furrow_cli_parse INTERFACE CLI11::CLI11)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/eval/CMakeLists.txt)
  add_subdirectory(eval)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/ab/CMakeLists.txt)
  add_subdirectory(ab)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/calibrate/CMakeLists.txt)
  add_subdirectory(calibrate)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/view/CMakeLists.txt)
  add_subdirectory(view)
endif()

# ---- install and export: find_package(Furrow) for out-of-tree plugins -----------------------
include(CMakePackageConfigHelpers)
install(TARGETS furrow_core EXPORT FurrowTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/furrow DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(FURROW_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/Furrow)
install(EXPORT FurrowTargets NAMESPACE Furrow:: DESTINATION ${FURROW_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/FurrowConfig.cmake.in
  ${PROJECT_BINARY_DIR}/FurrowConfig.cmake
  INSTALL_DESTINATION ${FURROW_CMAKE_DIR}
  PATH_VARS FURROW_PLUGIN_INSTALL_DIR)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/FurrowConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/FurrowConfig.cmake ${PROJECT_BINARY_DIR}/FurrowConfigVersion.cmake
  ${PROJECT_SOURCE_DIR}/cmake/FurrowPlugin.cmake DESTINATION ${FURROW_CMAKE_DIR})
