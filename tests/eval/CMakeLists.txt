# SPDX-License-Identifier: Apache-2.0
furrow_add_test(test_eval
  SOURCES
    test_trajectory.cpp
    test_metrics.cpp
    test_eval_cli.cpp
  LIBS furrow_eval nlohmann_json::nlohmann_json)
