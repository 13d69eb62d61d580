# SPDX-License-Identifier: Apache-2.0
furrow_add_test(test_undistort
  SOURCES test_undistort.cpp
  LIBS furrow_undistort_nodes opencv_calib3d)
