# SPDX-License-Identifier: Apache-2.0
# Simulator nodes (sim.power_tiller, sim.camera, sim.stereo_station) and the `furrow sim` verb.
if(TARGET furrow_sim_nodes)
  furrow_add_test(test_sim_nodes
    SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_sim_nodes.cpp
    LIBS furrow_sim_nodes furrow_sim_scene)
endif()
if(TARGET furrow_sim_cli)
  furrow_add_test(test_sim_cli
    SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_sim_cli.cpp
    LIBS furrow_sim_cli furrow_dataset)
endif()
if(TARGET furrow_sim_cli)
  furrow_add_test(test_sim_error_budget
    SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_error_budget.cpp
    LIBS furrow_sim_cli furrow_dataset Furrow::calibrate opencv_imgcodecs opencv_imgproc
         opencv_calib3d)
endif()
