// SPDX-License-Identifier: Apache-2.0
#include "stereo/stereo_geometry.hpp"

#include <cmath>
#include <filesystem>

#include <opencv2/core.hpp>
#include <yaml-cpp/yaml.h>

namespace furrow::stereo {

namespace {
bool fail(std::string* error, const std::string& msg) {
  if (error) *error = msg;
  return false;
}
}  // namespace

std::optional<StereoCalibration> load_stereo_calibration(const std::string& path,
                                                         std::string* error) {
  if (!std::filesystem::exists(path)) {
    fail(error, "stereo calibration '" + path + "' not found");
    return std::nullopt;
  }
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) {
      fail(error, "stereo calibration '" + path + "' cannot be read as OpenCV FileStorage");
      return std::nullopt;
    }
    StereoCalibration c;
    cv::Mat p1, p2, k;
    fs["P1"] >> p1;
    fs["P2"] >> p2;
    fs["camera_matrix"] >> k;
    double baseline = 0.0;
    if (!fs["baseline"].empty()) fs["baseline"] >> baseline;
    if (!fs["image_width"].empty()) fs["image_width"] >> c.width;
    if (!fs["image_height"].empty()) fs["image_height"] >> c.height;
    if (!p1.empty() && !p2.empty()) {
      if (p1.rows != 3 || p1.cols != 4 || p2.rows != 3 || p2.cols != 4) {
        fail(error, "stereo calibration '" + path + "': P1 and P2 must be 3x4");
        return std::nullopt;
      }
      p1.convertTo(p1, CV_64F);
      p2.convertTo(p2, CV_64F);
      c.focal_px = p1.at<double>(0, 0);
      c.cx_px = p1.at<double>(0, 2);
      c.cy_px = p1.at<double>(1, 2);
      c.doffs_px = p2.at<double>(0, 2) - c.cx_px;
      if (baseline <= 0.0 && p2.at<double>(0, 0) != 0.0) {
        baseline = std::abs(p2.at<double>(0, 3) / p2.at<double>(0, 0));
      }
    } else if (!k.empty() && k.rows == 3 && k.cols == 3) {
      k.convertTo(k, CV_64F);
      c.focal_px = k.at<double>(0, 0);
      c.cx_px = k.at<double>(0, 2);
      c.cy_px = k.at<double>(1, 2);
    } else {
      fail(error, "stereo calibration '" + path + "': needs P1 and P2, or camera_matrix and baseline");
      return std::nullopt;
    }
    if (!(baseline > 0.0) || !std::isfinite(baseline)) {
      fail(error, "stereo calibration '" + path + "': baseline missing or not positive (key 'baseline' or P2)");
      return std::nullopt;
    }
    c.baseline_m = baseline;
    if (!(c.focal_px > 0.0) || !std::isfinite(c.focal_px) || !std::isfinite(c.cx_px) ||
        !std::isfinite(c.doffs_px)) {
      fail(error, "stereo calibration '" + path + "': focal length / principal point not valid");
      return std::nullopt;
    }
    return c;
  } catch (const cv::Exception& e) {
    fail(error, "stereo calibration '" + path + "': " + e.what());
    return std::nullopt;
  }
}

std::optional<double> RangeCurve::depth(double d, double* dz_dd) const {
  if (!std::isfinite(d) || d < disparity_min || d > disparity_max || coefficients.size() != 3) {
    return std::nullopt;
  }
  const auto& c = coefficients;
  double z = 0, dz = 0;
  if (model == Model::kInverse) {
    const double den = d - c[1];
    if (!(den > 0.0)) return std::nullopt;
    z = c[0] / den + c[2];
    dz = -c[0] / (den * den);
  } else {
    z = c[0] + c[1] * d + c[2] * d * d;
    dz = c[1] + 2.0 * c[2] * d;
  }
  if (!std::isfinite(z) || !(z > 0.0) || !std::isfinite(dz)) return std::nullopt;
  if (dz_dd) *dz_dd = dz;
  return z;
}

std::optional<RangeCurve> load_range_curve(const std::string& path, std::string* error) {
  try {
    if (!std::filesystem::exists(path)) {
      fail(error, "range curve '" + path + "' not found");
      return std::nullopt;
    }
    const YAML::Node y = YAML::LoadFile(path);
    RangeCurve r;
    const std::string model = y["model"] ? y["model"].as<std::string>() : "";
    if (model == "inverse") {
      r.model = RangeCurve::Model::kInverse;
    } else if (model == "poly2") {
      r.model = RangeCurve::Model::kPoly2;
    } else {
      fail(error, "range curve '" + path + "': 'model' must be inverse or poly2, got '" + model + "'");
      return std::nullopt;
    }
    if (!y["coefficients"] || !y["coefficients"].IsSequence() || y["coefficients"].size() != 3) {
      fail(error, "range curve '" + path + "': 'coefficients' must be a list of 3 numbers");
      return std::nullopt;
    }
    r.coefficients = y["coefficients"].as<std::vector<double>>();
    for (double c : r.coefficients) {
      if (!std::isfinite(c)) {
        fail(error, "range curve '" + path + "': coefficients must be finite");
        return std::nullopt;
      }
    }
    if (y["disparity_min"]) r.disparity_min = y["disparity_min"].as<double>();
    if (y["disparity_max"]) r.disparity_max = y["disparity_max"].as<double>();
    if (y["sigma_disparity"]) r.sigma_disparity = y["sigma_disparity"].as<double>();
    if (!(r.disparity_max > r.disparity_min)) {
      fail(error, "range curve '" + path + "': disparity_max must exceed disparity_min");
      return std::nullopt;
    }
    return r;
  } catch (const YAML::Exception& e) {
    fail(error, "range curve '" + path + "': " + e.what());
    return std::nullopt;
  }
}

RangeBearingResult range_bearing(const StereoCalibration& c, const RangeBearingInput& in,
                                 const RangeCurve* curve, double min_depth, double max_depth) {
  RangeBearingResult r;
  if (!std::isfinite(in.disparity) || !std::isfinite(in.u_left) || !std::isfinite(in.u_right) ||
      !std::isfinite(in.pan_rad)) {
    r.reason = "non-finite input";
    return r;
  }
  if (!(c.focal_px > 0.0) || !(c.baseline_m > 0.0)) {
    r.reason = "bad calibration";
    return r;
  }
  double z = 0.0, dz_dd = 0.0;
  if (curve) {
    const auto cz = curve->depth(in.disparity, &dz_dd);
    if (!cz) {
      r.reason = "disparity outside the fitted range curve";
      return r;
    }
    z = *cz;
  } else {
    const double den = in.disparity + c.doffs_px;
    if (!(in.disparity > 0.0) || !(den > 0.0)) {
      r.reason = "disparity <= 0";
      return r;
    }
    z = c.focal_px * c.baseline_m / den;
    dz_dd = -z * z / (c.focal_px * c.baseline_m);  // eq. 5.12 differentiated
  }
  if (!(z > min_depth) || z > max_depth || !std::isfinite(z)) {
    r.reason = "depth outside the accepted interval";
    return r;
  }
  const double f = c.focal_px;
  const double cx_r = c.cx_px + c.doffs_px;
  const double a = ((in.u_left - c.cx_px) + (in.u_right - cx_r)) / (2.0 * f);  // x / z
  const double x = z * a;
  const double s = std::sqrt(1.0 + a * a);
  r.depth = z;
  r.lateral = x;
  r.range = z * s;
  const double rig_angle = std::atan2(z, x);  // pi/2 on the optical axis
  r.bearing = wrap_angle(in.pan_rad + rig_angle);
  // Jacobian of (range, bearing) by (disparity, mean column u): range = z(d) sqrt(1 + a^2) with
  // a = (u - cx) / f; bearing = pan + atan2(1, a).
  Eigen::Matrix2d j;
  j(0, 0) = dz_dd * s;
  j(0, 1) = z * a / (s * f);
  j(1, 0) = 0.0;
  j(1, 1) = -1.0 / (f * (1.0 + a * a));
  const double sd = std::max(0.0, in.sigma_disparity), su = std::max(0.0, in.sigma_u);
  Eigen::Matrix2d n = Eigen::Matrix2d::Zero();
  n(0, 0) = sd * sd;
  n(1, 1) = su * su;
  r.covariance = j * n * j.transpose();
  r.covariance(1, 1) += in.sigma_pan * in.sigma_pan;
  // eq. 5.13: [X Y]^T = R(theta) [x z]^T
  const double ct = std::cos(in.pan_rad), st = std::sin(in.pan_rad);
  r.world_x = ct * x - st * z;
  r.world_y = st * x + ct * z;
  r.valid = r.covariance.allFinite() && std::isfinite(r.range) && std::isfinite(r.bearing);
  if (!r.valid) r.reason = "non-finite result";
  return r;
}

}  // namespace furrow::stereo
