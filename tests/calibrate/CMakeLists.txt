# SPDX-License-Identifier: Apache-2.0
# `furrow calibrate` library: chessboard calibration on the real OpenCV stereo sample set
# (skipped without ../shared/data), the range-curve fit, the CLI, and undistort / stereo.rectify
# reading what it writes.
furrow_add_test(test_calibrate
  SOURCES
    test_chessboard_calibration.cpp
    test_range_curve.cpp
    test_calibrate_cli.cpp
  LIBS furrow_calibrate_cli furrow_undistort_nodes opencv_calib3d opencv_imgcodecs)
