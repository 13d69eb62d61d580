# SPDX-License-Identifier: Apache-2.0
furrow_add_test(test_sim_model
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_power_tiller_model.cpp
          ${CMAKE_CURRENT_LIST_DIR}/test_manoeuvre.cpp
  LIBS furrow_sim_model)
