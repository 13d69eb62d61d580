# SPDX-License-Identifier: Apache-2.0
# Stereo station (plugins/stereo): core math on real Middlebury pairs and unit cases, the nodes on
# bad input and the servo protocol (test_stereo), and the whole station on rendered views of the
# red ball (test_stereo_sim: renders ~150 stereo pairs, about a minute on one core).
furrow_add_test(test_stereo
  SOURCES
    test_matcher_middlebury.cpp
    test_geometry.cpp
    test_bad_input.cpp
    test_servo.cpp
    test_thesis_params.cpp
  LIBS furrow_stereo_nodes furrow_stereo_core opencv_imgcodecs)

if(TARGET furrow_sim_render)
  furrow_add_test(test_stereo_sim
    SOURCES
      test_station_sim.cpp
      test_tracker_sim.cpp
    LIBS furrow_stereo_nodes furrow_stereo_core furrow_sim_render)
endif()
