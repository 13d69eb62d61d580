// SPDX-License-Identifier: Apache-2.0
#pragma once
// Camera intrinsics from the files calibration tools write, into Furrow's OpenCV calibration
// (docs/dataset.md "Calibration files"):
// - OpenCV FileStorage YAML (OpenCV's calibration sample, `furrow calibrate`): camera_matrix,
//   distortion_coefficients, image_width, image_height (also cameraMatrix / distCoeffs / K / D);
// - ROS camera_info YAML (camera_calibration, camera_info_manager): image_width, image_height,
//   camera_matrix {rows, cols, data}, distortion_model plumb_bob, distortion_coefficients;
// - Kalibr camchain YAML (cam0: intrinsics [fu, fv, pu, pv], distortion_model radtan,
//   distortion_coeffs [k1, k2, r1, r2], resolution [w, h]), and EuRoC's sensor.yaml, which has the
//   same keys at the top level.
// Furrow's undistort models k1 k2 p1 p2 k3 (OpenCV's plumb bob); a fisheye/equidistant or other
// model is refused with a message saying so.
#include <filesystem>
#include <string>

#include "io/dataset.hpp"

namespace furrow::importer {

struct ImportedCalibration {
  io::CameraCalibration calib;
  std::string format;  // "opencv", "ros", "kalibr", "euroc"
  // EuRoC sensor.yaml / Kalibr T_cam_imu: body_T_camera when the file has one (row-major 4x4).
  bool has_body_T_camera = false;
  double body_T_camera[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
};

// Reads `file` in whichever of the formats above it is. `camera` picks the Kalibr camera
// ("cam0"). Throws ImportError naming the file (and the line, for YAML syntax errors).
ImportedCalibration read_calibration(const std::filesystem::path& file,
                                     const std::string& camera = "cam0");

}  // namespace furrow::importer
