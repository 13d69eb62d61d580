# SPDX-License-Identifier: Apache-2.0
# Visual odometry algorithms (thesis chapter 4) as plain C++: no framework types, so node wrappers,
# tools and benchmarks reuse them and tests call them directly.
# The phase correlator's DFTs are cv::dft by default (OpenCV, Apache-2.0), so the default build and
# the .deb stay Apache-2.0 compatible. FFTW 3 (Debian libfftw3-dev, single precision) is about 2.5x
# faster at 320x240 (real_fft2d.hpp) but GPL-2+: -DFURROW_WITH_FFTW=ON (setup.sh: FURROW_WITH_FFTW=1)
# links it, and the resulting binaries may then only be distributed under the GPL.
option(FURROW_WITH_FFTW "phase correlation DFTs by FFTW 3 (GPL-2+: makes the binaries GPL)" OFF)
set(FURROW_FFT "opencv" CACHE STRING "phase correlation DFT back end: opencv, kissfft (BSD-3) or fftw (GPL-2+)")
set_property(CACHE FURROW_FFT PROPERTY STRINGS opencv kissfft fftw)
if(FURROW_WITH_FFTW)
  set(FURROW_FFT fftw)
endif()
if(NOT FURROW_FFT MATCHES "^(opencv|kissfft|fftw)$")
  message(FATAL_ERROR "FURROW_FFT=${FURROW_FFT}: choose opencv, kissfft or fftw")
endif()
message(STATUS "Furrow: phase correlation DFTs by ${FURROW_FFT}")
add_library(furrow_vo_core STATIC
  real_fft2d.cpp
  phase_correlation.cpp
  klt_tracker.cpp
  icr.cpp
  rigid_motion.cpp
  ground_projection.cpp
  camera_fusion.cpp
  odometry.cpp
  opencv_baseline.cpp
  plane_motion.cpp)
set_target_properties(furrow_vo_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(furrow_vo_core PUBLIC ${PROJECT_SOURCE_DIR}/plugins)
target_link_libraries(furrow_vo_core PUBLIC ${OpenCV_LIBS} Eigen3::Eigen furrow_headers PRIVATE furrow_warnings)
if(FURROW_FFT STREQUAL "fftw")
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(FFTW3F REQUIRED IMPORTED_TARGET fftw3f)
  target_link_libraries(furrow_vo_core PRIVATE PkgConfig::FFTW3F)
  target_compile_definitions(furrow_vo_core PRIVATE FURROW_HAVE_FFTW=1)
elseif(FURROW_FFT STREQUAL "kissfft")
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(KISSFFT REQUIRED IMPORTED_TARGET kissfft-float)
  target_link_libraries(furrow_vo_core PRIVATE PkgConfig::KISSFFT)
  target_compile_definitions(furrow_vo_core PRIVATE FURROW_HAVE_KISSFFT=1)
endif()

# Node wrappers (plugin `vo`): one node per *_node.cpp; tests link furrow_vo_nodes.
furrow_add_plugin(vo SOURCES
  common_node.cpp
  phase_correlation_node.cpp
  klt_node.cpp
  ground_projection_node.cpp
  icr_node.cpp
  rigid_motion_node.cpp
  arc_motion_node.cpp
  camera_fusion_node.cpp
  odometry_node.cpp
  opencv_baseline_node.cpp
  homography_node.cpp
  plugin.cpp
  LIBS furrow_vo_core)
