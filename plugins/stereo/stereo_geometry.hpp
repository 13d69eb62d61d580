// SPDX-License-Identifier: Apache-2.0
#pragma once
// Range and bearing of the tag from its disparity (thesis 5.1, 5.4, 5.5; eq. 5.12-5.13).
//
// Rig frame (thesis fig. 5.2/5.4): origin midway between the lens centres, x along the baseline
// to the right camera (image right), z along the optical axes, y down; the rig turns about the
// vertical by the pan angle theta. A point at depth z with left / right columns u_l, u_r:
//   depth (eq. 5.12 with Middlebury's doffs = cx_right - cx_left):  z = f B / (d + doffs),
//       d = u_l - u_r
//   lateral (eq. 5.3 and 5.5 averaged): x = z ((u_l - cx_l) + (u_r - cx_r)) / (2 f)
//   world (eq. 5.13): [X Y]^T = R(theta) [x z]^T, so the planar range is sqrt(x^2 + z^2) and
//       the world bearing is theta + atan2(z, x) (0 = world +x axis, counter-clockwise positive).
// The fitted range curve (thesis 5.5) replaces only the depth law z(d); the lateral position
// still uses f and cx.
//
// Uncertainty: first-order propagation of the disparity sigma (sigma_d) and the pixel-column
// sigma (sigma_u) of the tag centre: for the pinhole law sigma_z = z^2 / (f B) * sigma_d; the pan
// angle sigma adds to the bearing. No framework types.
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "furrow/angle.hpp"  // furrow::wrap_angle

namespace furrow::stereo {

// Rectified stereo calibration (pinhole, both cameras with focal length f).
struct StereoCalibration {
  double focal_px = 700.0;
  double cx_px = 319.5;    // principal point column of the left camera
  double cy_px = 239.5;
  double baseline_m = 0.40;
  double doffs_px = 0.0;   // cx_right - cx_left (0 after OpenCV rectification with zero disparity)
  int width = 0, height = 0;
};

// Loads an OpenCV FileStorage YAML stereo calibration: P1 and P2 (3x4 rectified projections)
// give f = P1(0,0), cx = P1(0,2), cy = P1(1,2), doffs = P2(0,2) - P1(0,2) and the baseline
// -P2(0,3) / P2(0,0); a `baseline` key (m) overrides it. Without P1/P2, `camera_matrix` and
// `baseline` are used (doffs 0). image_width / image_height are read when present. The unit of T
// and P2(0,3) is taken as metres. On failure nullopt and `error` names the file and the key.
std::optional<StereoCalibration> load_stereo_calibration(const std::string& path,
                                                         std::string* error = nullptr);

// Depth against disparity fitted from measurements (thesis 5.5, fig. 5.5), YAML:
//   model: inverse        # z = a / (d - d0) + c      coefficients: [a, d0, c]
//   model: poly2          # z = c0 + c1 d + c2 d^2    coefficients: [c0, c1, c2]
//   coefficients: [...]
//   disparity_min: 5      # px; outside [min, max] the curve was not fitted: no range
//   disparity_max: 100
//   sigma_disparity: 0.3  # px (optional, overrides the node parameter)
struct RangeCurve {
  enum class Model { kInverse, kPoly2 };
  Model model = Model::kInverse;
  std::vector<double> coefficients;
  double disparity_min = 0.0;
  double disparity_max = 1e9;
  std::optional<double> sigma_disparity;
  // Depth and its derivative by disparity; nullopt outside the fitted interval or non-positive.
  std::optional<double> depth(double disparity, double* d_depth_d_disparity = nullptr) const;
};
std::optional<RangeCurve> load_range_curve(const std::string& path, std::string* error = nullptr);

struct RangeBearingInput {
  double disparity = 0.0;  // px, u_l - u_r
  double u_left = 0.0;     // px, tag column in the left image
  double u_right = 0.0;    // px, tag column in the right image
  double pan_rad = 0.0;    // pan angle of the rig
  double sigma_disparity = 0.3;  // px
  double sigma_u = 0.5;          // px, tag centre column
  double sigma_pan = 0.0;        // rad
};

struct RangeBearingResult {
  bool valid = false;
  double depth = 0.0;          // z, m
  double lateral = 0.0;        // x, m (rig frame)
  double range = 0.0;          // m, planar
  double bearing = 0.0;        // rad, world frame
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();  // (range, bearing)
  double world_x = 0.0, world_y = 0.0;  // eq. 5.13, station at the origin
  std::string reason;
};

// Pinhole depth law (eq. 5.12); `curve` replaces it when given. Invalid (never NaN) for
// non-finite input, d + doffs <= 0, depth outside (min_depth, max_depth].
RangeBearingResult range_bearing(const StereoCalibration& calib, const RangeBearingInput& in,
                                 const RangeCurve* curve = nullptr, double min_depth = 0.1,
                                 double max_depth = 1e3);

}  // namespace furrow::stereo
