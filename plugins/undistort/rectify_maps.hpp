// SPDX-License-Identifier: Apache-2.0
#pragma once
// Calibration files and remap tables for undistortion and stereo rectification. No framework
// types: the nodes, the calibration tests and bench_undistort share this.
//
// Calibration files are OpenCV FileStorage YAML (docs/calibration.md):
//   camera: image_width, image_height, camera_matrix, distortion_coefficients (4, 5, 8, 12 or 14
//           entries, as OpenCV writes them; the same file sim::load_camera_yaml reads)
//   stereo: image_width, image_height, camera_matrix_left/_right, distortion_coefficients_left/
//           _right, R, T, R1, R2, P1, P2, Q, baseline (what `furrow calibrate stereo` writes)
//
// Resizing to a working resolution is folded into the maps: the output camera matrix is the
// calibrated one scaled to the output size with the pixel-centre convention of cv::resize
// (u' = (u + 0.5) s - 0.5), and one remap goes straight from the raw image to the output size.
#include <opencv2/core.hpp>
#include <optional>
#include <string>

namespace furrow::undistort {

struct CameraCalibration {
  cv::Size image_size;
  cv::Mat camera_matrix;  // 3x3 CV_64F
  cv::Mat distortion;     // 1xN CV_64F
};

struct StereoCalibrationFile {
  cv::Size image_size;
  CameraCalibration left, right;
  cv::Mat R, T, R1, R2, P1, P2, Q;  // CV_64F
  double baseline_m = 0.0;
};

// `side` "" reads camera_matrix / distortion_coefficients; "left" or "right" read a stereo
// file's camera (camera_matrix_left, ...). Errors name the file and the key.
std::optional<CameraCalibration> load_camera_calibration(const std::string& path,
                                                         const std::string& side,
                                                         std::string* error);
std::optional<StereoCalibrationFile> load_stereo_calibration(const std::string& path,
                                                             std::string* error);

// Camera matrix of an image resized from `from` to `to` (pixel-centre convention).
cv::Mat scale_camera_matrix(const cv::Mat& k, cv::Size from, cv::Size to);
// The same for a 3x4 rectified projection matrix (P1, P2).
cv::Mat scale_projection_matrix(const cv::Mat& p, cv::Size from, cv::Size to);

enum class MapType { kFixedPoint, kFloat };  // CV_16SC2 + CV_16UC1, or CV_32FC1 x 2

struct RemapTable {
  cv::Mat map1, map2;
  cv::Size output_size;
  cv::Mat camera_matrix;  // 3x3: intrinsics of the output image (no distortion left)
};

// Undistortion to `output_size` (empty = calibration size). alpha < 0 keeps the calibrated
// camera matrix (scaled); 0..1 uses cv::getOptimalNewCameraMatrix (0: only valid pixels, 1: all
// source pixels).
RemapTable make_undistort_maps(const CameraCalibration& c, cv::Size output_size, double alpha,
                               MapType type = MapType::kFixedPoint);

struct StereoMaps {
  RemapTable left, right;
  cv::Mat P1, P2, Q;  // for the output size
  double baseline_m = 0.0;
};
StereoMaps make_stereo_maps(const StereoCalibrationFile& c, cv::Size output_size,
                            MapType type = MapType::kFixedPoint);

// Writes an ideal pinhole camera file (zero distortion) for an undistorted image stream, in the
// same format as the input, so downstream nodes read it like any calibration.
bool save_pinhole_yaml(const cv::Mat& camera_matrix, cv::Size size, const std::string& path,
                       std::string* error);
// Writes the rectified stereo geometry at the output size: image_width, image_height,
// camera_matrix (left rectified intrinsics), distortion_coefficients (zeros), P1, P2, Q, baseline.
bool save_rectified_stereo_yaml(const StereoMaps& m, cv::Size size, const std::string& path,
                                std::string* error);

}  // namespace furrow::undistort
