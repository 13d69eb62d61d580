// SPDX-License-Identifier: Apache-2.0
// Range and bearing geometry (eq. 5.12-5.13), its covariance, calibration and range-curve files.
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "stereo/scanline_matcher.hpp"
#include "stereo/stereo_geometry.hpp"
#include "test_data.hpp"

namespace furrow::stereo {
namespace {

StereoCalibration station_calib() {
  StereoCalibration c;
  c.focal_px = 700;
  c.cx_px = 319.5;
  c.baseline_m = 0.4;
  return c;
}

// Pixel columns of a rig-frame point (x, z) in both cameras (cameras at x = -+B/2).
RangeBearingInput project(const StereoCalibration& c, double x, double z, double pan) {
  RangeBearingInput in;
  in.u_left = c.cx_px + c.focal_px * (x + c.baseline_m / 2) / z;
  in.u_right = c.cx_px + c.doffs_px + c.focal_px * (x - c.baseline_m / 2) / z;
  in.disparity = in.u_left - in.u_right;
  in.pan_rad = pan;
  return in;
}

TEST(StereoGeometry, RecoversPointAndWorldPositionByEq513) {
  for (double doffs : {0.0, 5.0}) {
    StereoCalibration c = station_calib();
    c.doffs_px = doffs;
    for (double pan : {-1.2, -0.785, 0.0, 0.3}) {
      for (double x : {-2.0, 0.0, 1.5}) {
        for (double z : {2.0, 7.5, 15.0}) {
          const RangeBearingResult r = range_bearing(c, project(c, x, z, pan));
          ASSERT_TRUE(r.valid);
          EXPECT_NEAR(r.depth, z, 1e-9);
          EXPECT_NEAR(r.lateral, x, 1e-9);
          EXPECT_NEAR(r.range, std::hypot(x, z), 1e-9);
          // eq. 5.13
          const double wx = std::cos(pan) * x - std::sin(pan) * z;
          const double wy = std::sin(pan) * x + std::cos(pan) * z;
          EXPECT_NEAR(r.world_x, wx, 1e-9);
          EXPECT_NEAR(r.world_y, wy, 1e-9);
          EXPECT_NEAR(wrap_angle(r.bearing - std::atan2(wy, wx)), 0.0, 1e-12);
        }
      }
    }
  }
}

TEST(StereoGeometry, DepthSigmaIsZSquaredOverFBTimesSigmaD) {
  const StereoCalibration c = station_calib();
  RangeBearingInput in = project(c, 0.0, 10.0, 0.0);
  in.sigma_disparity = 0.3;
  in.sigma_u = 0.0;
  const RangeBearingResult r = range_bearing(c, in);
  ASSERT_TRUE(r.valid);
  EXPECT_NEAR(std::sqrt(r.covariance(0, 0)), 100.0 / (700 * 0.4) * 0.3, 1e-9);
}

TEST(StereoGeometry, CovarianceMatchesNumericJacobian) {
  const StereoCalibration c = station_calib();
  RangeBearingInput in = project(c, 3.0, 8.0, -0.5);
  in.sigma_disparity = 0.4;
  in.sigma_u = 0.7;
  in.sigma_pan = 0.0;
  const RangeBearingResult r = range_bearing(c, in);
  // Perturb disparity (moving u_right) and the mean column (moving both).
  const double h = 1e-5;
  auto eval = [&](double dd, double du) {
    RangeBearingInput q = in;
    q.u_left += du + dd / 2;
    q.u_right += du - dd / 2;
    q.disparity = q.u_left - q.u_right;
    const RangeBearingResult s = range_bearing(c, q);
    return Eigen::Vector2d(s.range, s.bearing);
  };
  Eigen::Matrix2d j;
  j.col(0) = (eval(h, 0) - eval(-h, 0)) / (2 * h);
  j.col(1) = (eval(0, h) - eval(0, -h)) / (2 * h);
  const Eigen::Matrix2d n = Eigen::Vector2d(0.16, 0.49).asDiagonal();
  const Eigen::Matrix2d expected = j * n * j.transpose();
  EXPECT_LT((expected - r.covariance).norm(), 1e-6 * expected.norm());
}

TEST(StereoGeometry, NonPositiveOrNonFiniteDisparityIsInvalid) {
  const StereoCalibration c = station_calib();
  for (double d : {0.0, -3.0, std::nan(""), double(INFINITY), -double(INFINITY)}) {
    RangeBearingInput in = project(c, 0.0, 5.0, 0.0);
    in.disparity = d;
    const RangeBearingResult r = range_bearing(c, in);
    EXPECT_FALSE(r.valid) << d;
    EXPECT_EQ(r.covariance, Eigen::Matrix2d::Zero());
    EXPECT_TRUE(std::isfinite(r.range));
  }
  RangeBearingInput in = project(c, 0.0, 5.0, 0.0);
  in.pan_rad = std::nan("");
  EXPECT_FALSE(range_bearing(c, in).valid);
}

std::filesystem::path temp_file(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / ("furrow_stereo_" + name);
  std::ofstream(p) << text;
  return p;
}

TEST(RangeCurve, InverseAndPoly2) {
  std::string err;
  const auto inv = load_range_curve(
      temp_file("inv.yaml", "model: inverse\ncoefficients: [280, 0.5, 0.1]\ndisparity_min: 5\n"
                            "disparity_max: 150\nsigma_disparity: 0.4\n").string(), &err);
  ASSERT_TRUE(inv) << err;
  double dz = 0;
  EXPECT_NEAR(*inv->depth(20.5, &dz), 280.0 / 20.0 + 0.1, 1e-12);
  EXPECT_NEAR(dz, -280.0 / 400.0, 1e-12);
  EXPECT_FALSE(inv->depth(4.0));    // below the fitted interval
  EXPECT_FALSE(inv->depth(200.0));  // above
  EXPECT_DOUBLE_EQ(*inv->sigma_disparity, 0.4);
  const auto poly = load_range_curve(
      temp_file("poly.yaml", "model: poly2\ncoefficients: [20, -0.5, 0.003]\ndisparity_min: 5\n"
                             "disparity_max: 60\n").string(), &err);
  ASSERT_TRUE(poly) << err;
  EXPECT_NEAR(*poly->depth(10.0), 20 - 5 + 0.3, 1e-12);
  // The curve replaces the depth law; lateral and bearing still use f, cx.
  const StereoCalibration c = station_calib();
  RangeBearingInput in = project(c, 0.0, 10.0, 0.0);
  const RangeBearingResult r = range_bearing(c, in, &*poly);
  ASSERT_TRUE(r.valid);
  EXPECT_NEAR(r.depth, *poly->depth(in.disparity), 1e-12);
}

TEST(RangeCurve, BadFilesNameTheFileAndKey) {
  std::string err;
  EXPECT_FALSE(load_range_curve("/nonexistent/curve.yaml", &err));
  EXPECT_NE(err.find("/nonexistent/curve.yaml"), std::string::npos);
  const auto p1 = temp_file("bad1.yaml", "model: cubic\ncoefficients: [1, 2, 3]\n");
  EXPECT_FALSE(load_range_curve(p1.string(), &err));
  EXPECT_NE(err.find("model"), std::string::npos);
  const auto p2 = temp_file("bad2.yaml", "model: inverse\ncoefficients: [1, 2]\n");
  EXPECT_FALSE(load_range_curve(p2.string(), &err));
  EXPECT_NE(err.find("coefficients"), std::string::npos);
  const auto p3 = temp_file("bad3.yaml", "model: [unclosed\n");
  EXPECT_FALSE(load_range_curve(p3.string(), &err));
  EXPECT_NE(err.find(p3.string()), std::string::npos);
}

TEST(StereoCalibrationFile, ReadsP1P2AndBaseline) {
  const auto p = std::filesystem::temp_directory_path() / "furrow_stereo_calib.yaml";
  {
    cv::FileStorage fs(p.string(), cv::FileStorage::WRITE);
    fs << "image_width" << 640 << "image_height" << 480;
    cv::Mat p1 = (cv::Mat_<double>(3, 4) << 700, 0, 320, 0, 0, 700, 240, 0, 0, 0, 1, 0);
    cv::Mat p2 = (cv::Mat_<double>(3, 4) << 700, 0, 322, -700 * 0.4, 0, 700, 240, 0, 0, 0, 1, 0);
    fs << "P1" << p1 << "P2" << p2;
  }
  std::string err;
  const auto c = load_stereo_calibration(p.string(), &err);
  ASSERT_TRUE(c) << err;
  EXPECT_DOUBLE_EQ(c->focal_px, 700);
  EXPECT_DOUBLE_EQ(c->cx_px, 320);
  EXPECT_DOUBLE_EQ(c->doffs_px, 2);
  EXPECT_NEAR(c->baseline_m, 0.4, 1e-12);
  EXPECT_EQ(c->width, 640);
  const auto missing = temp_file("calib_bad.yaml", "%YAML:1.0\nimage_width: 640\n");
  EXPECT_FALSE(load_stereo_calibration(missing.string(), &err));
  EXPECT_NE(err.find("P1"), std::string::npos);
}

TEST(ScanlineMatcher, ParabolaVertexAndShiftedPattern) {
  EXPECT_DOUBLE_EQ(parabola_vertex(0.5, 1.0, 0.5), 0.0);
  EXPECT_NEAR(parabola_vertex(0.0, 1.0, 0.5), 1.0 / 6.0, 1e-12);
  EXPECT_DOUBLE_EQ(parabola_vertex(1.0, 1.0, 1.0), 0.0);  // flat: no vertex
  // A smooth random texture shifted by a sub-pixel disparity.
  cv::Mat base(120, 400, CV_32F);
  cv::randu(base, 0, 255);
  cv::GaussianBlur(base, base, cv::Size(0, 0), 2.0);
  for (double d : {12.0, 12.25, 30.5, 47.8}) {
    cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, -d, 0, 1, 0);
    cv::Mat right;
    cv::warpAffine(base, right, shift, base.size(), cv::INTER_CUBIC);
    ScanlineMatchParams p;
    p.max_disparity = 64;
    for (TemplateSide side : {TemplateSide::kLeft, TemplateSide::kRight}) {
      const cv::Point2d c = side == TemplateSide::kLeft ? cv::Point2d(200, 60) : cv::Point2d(150, 60);
      const ScanlineMatch m = match_along_scanline(base, right, c, side, p);
      ASSERT_TRUE(m.valid) << m.reason;
      EXPECT_NEAR(m.disparity, d, 0.15) << d;
      EXPECT_NEAR(m.row_offset, 0.0, 0.35);  // the row fit is a coarse scan-line check
      EXPECT_GT(m.score, 0.95);
    }
  }
}

TEST(ScanlineMatcher, ScanLineCheckRejectsVerticalOffset) {
  cv::Mat base(120, 400, CV_32F);
  cv::randu(base, 0, 255);
  cv::GaussianBlur(base, base, cv::Size(0, 0), 2.0);
  cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, -20, 0, 1, 3);  // 3 rows down
  cv::Mat right;
  cv::warpAffine(base, right, shift, base.size());
  ScanlineMatchParams p;
  p.row_tolerance = 1;
  p.row_margin = 3;
  const ScanlineMatch m = match_along_scanline(base, right, {200, 60}, TemplateSide::kLeft, p);
  EXPECT_FALSE(m.valid);
  EXPECT_NE(m.reason.find("scan-line"), std::string::npos);
  p.row_tolerance = 3;
  EXPECT_TRUE(match_along_scanline(base, right, {200, 60}, TemplateSide::kLeft, p).valid);
}

}  // namespace
}  // namespace furrow::stereo
