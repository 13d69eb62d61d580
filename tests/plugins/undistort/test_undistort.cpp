// SPDX-License-Identifier: Apache-2.0
// undistort: a synthetic dot grid pushed through a known distortion (cv::projectPoints) and
// drawn comes back on the ideal pinhole positions (and straight rows) within 0.1 px, at the
// calibrated size and resized in the same remap; plus the error paths.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "furrow/testing.hpp"
#include "test_data.hpp"
#include "undistort/rectify_maps.hpp"
#include "undistort/stereo_rectify_node.hpp"
#include "undistort/undistort_node.hpp"

namespace {

using furrow::msg::ImageFrame;
using furrow::testing::NodeHarness;
using furrow::undistort::UndistortNode;
namespace ud = furrow::undistort;

const cv::Size kSize(640, 480);
cv::Mat camera_matrix() {
  return (cv::Mat_<double>(3, 3) << 520.0, 0, 322.3, 0, 515.0, 238.1, 0, 0, 1);
}
// Barrel distortion of a cheap web-camera lens (about 25 px at the corners).
cv::Mat distortion() { return (cv::Mat_<double>(1, 5) << -0.28, 0.09, 0.0012, -0.0008, -0.012); }

std::string write_calibration(const std::string& name) {
  const std::string path = (furrow::test::binary_dir() / "tests" / name).string();
  cv::FileStorage fs(path, cv::FileStorage::WRITE);
  fs << "image_width" << kSize.width << "image_height" << kSize.height;
  fs << "camera_matrix" << camera_matrix() << "distortion_coefficients" << distortion();
  return path;
}

// Grid of points on a plane in front of the camera, in normalized (ideal) coordinates.
std::vector<std::vector<cv::Point3d>> grid_rows() {
  std::vector<std::vector<cv::Point3d>> rows;
  for (int r = -4; r <= 4; ++r) {
    std::vector<cv::Point3d> row;
    for (int c = -6; c <= 6; ++c) row.emplace_back(c * 0.085, r * 0.07, 1.0);
    rows.push_back(row);
  }
  return rows;
}

// Gaussian dots at sub-pixel positions (analytic, no rasterisation bias).
cv::Mat draw_dots(const std::vector<cv::Point2d>& pts, double sigma) {
  cv::Mat img(kSize, CV_32F, cv::Scalar(0));
  const int r = static_cast<int>(std::ceil(4 * sigma));
  for (const auto& p : pts) {
    for (int y = static_cast<int>(p.y) - r; y <= static_cast<int>(p.y) + r; ++y) {
      for (int x = static_cast<int>(p.x) - r; x <= static_cast<int>(p.x) + r; ++x) {
        if (x < 0 || y < 0 || x >= img.cols || y >= img.rows) continue;
        const double d2 = (x - p.x) * (x - p.x) + (y - p.y) * (y - p.y);
        img.at<float>(y, x) += static_cast<float>(250.0 * std::exp(-d2 / (2 * sigma * sigma)));
      }
    }
  }
  cv::Mat u8;
  img.convertTo(u8, CV_8U);
  return u8;
}

cv::Point2d centroid(const cv::Mat& img, cv::Point2d guess, int radius) {
  double sw = 0, sx = 0, sy = 0;
  for (int y = static_cast<int>(std::lround(guess.y)) - radius; y <= std::lround(guess.y) + radius;
       ++y) {
    for (int x = static_cast<int>(std::lround(guess.x)) - radius;
         x <= std::lround(guess.x) + radius; ++x) {
      if (x < 0 || y < 0 || x >= img.cols || y >= img.rows) continue;
      const double w = img.at<std::uint8_t>(y, x);
      sw += w;
      sx += w * x;
      sy += w * y;
    }
  }
  return sw > 0 ? cv::Point2d(sx / sw, sy / sw) : cv::Point2d(-1, -1);
}

struct GridResult {
  double max_point_err = 0, max_line_residual = 0, max_distorted_line_residual = 0;
};

// Largest distance of points from their total-least-squares line.
double line_residual(const std::vector<cv::Point2d>& pts) {
  cv::Vec4d l;
  std::vector<cv::Point2f> f(pts.begin(), pts.end());
  cv::fitLine(f, l, cv::DIST_L2, 0, 1e-6, 1e-6);
  double worst = 0;
  for (const auto& p : pts) {
    worst = std::max(worst, std::abs((p.x - l[2]) * l[1] - (p.y - l[3]) * l[0]));
  }
  return worst;
}

GridResult run_grid(int out_w, int out_h, double sigma) {
  GridResult g;
  std::vector<cv::Point2d> distorted;
  std::vector<std::vector<cv::Point2d>> distorted_rows;
  for (const auto& row : grid_rows()) {
    std::vector<cv::Point2d> px;
    cv::projectPoints(row, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), camera_matrix(), distortion(),
                      px);
    distorted.insert(distorted.end(), px.begin(), px.end());
    distorted_rows.push_back(px);
  }
  for (const auto& r : distorted_rows) {
    g.max_distorted_line_residual = std::max(g.max_distorted_line_residual, line_residual(r));
  }
  const std::string calib = write_calibration("undistort_grid.yaml");
  std::string params = "calibration: " + calib;
  if (out_w > 0)
    params += "\nwidth: " + std::to_string(out_w) + "\nheight: " + std::to_string(out_h);
  NodeHarness<UndistortNode> h(params);
  EXPECT_TRUE(h.open());
  h.push(UndistortNode::kIn, 1000, ImageFrame{"cam", 7, draw_dots(distorted, sigma)});
  EXPECT_TRUE(h.run());
  const auto out = h.outputs(UndistortNode::kOut);
  EXPECT_EQ(out.size(), 1u);
  if (out.empty()) return g;
  EXPECT_EQ(out[0].stamp(), 1000);
  const ImageFrame& f = out[0].get<ImageFrame>();
  EXPECT_EQ(f.index, 7);
  EXPECT_EQ(f.camera, "cam");
  const cv::Size osz = out_w > 0 ? cv::Size(out_w, out_h) : kSize;
  EXPECT_EQ(f.image.size(), osz);
  // Ideal pinhole positions with the output camera (calibrated K scaled to the output size).
  const cv::Mat k = ud::scale_camera_matrix(camera_matrix(), kSize, osz);
  EXPECT_LT(cv::norm(k - h.get().table().camera_matrix), 1e-12);
  const double scale = static_cast<double>(osz.width) / kSize.width;
  for (const auto& row : grid_rows()) {
    std::vector<cv::Point2d> ideal, found;
    cv::projectPoints(row, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, cv::Mat(), ideal);
    for (const auto& p : ideal) {
      const cv::Point2d c = centroid(f.image, p, static_cast<int>(std::ceil(4 * sigma * scale)));
      found.push_back(c);
      g.max_point_err = std::max(g.max_point_err, cv::norm(c - p));
    }
    g.max_line_residual = std::max(g.max_line_residual, line_residual(found));
  }
  return g;
}

TEST(Undistort, DistortedGridComesBackStraightFullSize) {
  const GridResult g = run_grid(0, 0, 1.6);
  std::printf(
      "640x480: distorted rows bow %.2f px; after undistort max point error %.4f px, max "
      "row residual %.4f px\n",
      g.max_distorted_line_residual, g.max_point_err, g.max_line_residual);
  EXPECT_GT(g.max_distorted_line_residual, 5.0) << "the test distortion must be visible";
  EXPECT_LT(g.max_point_err, 0.1);
  EXPECT_LT(g.max_line_residual, 0.1);
}

TEST(Undistort, ResizeInTheSameRemapKeepsGeometry) {
  const GridResult g = run_grid(320, 240, 3.0);
  std::printf("-> 320x240: max point error %.4f px, max row residual %.4f px\n", g.max_point_err,
              g.max_line_residual);
  EXPECT_LT(g.max_point_err, 0.1);
  EXPECT_LT(g.max_line_residual, 0.1);
}

TEST(Undistort, WritesScaledCalibrationForDownstream) {
  const std::string calib = write_calibration("undistort_in.yaml");
  const std::string out =
      (furrow::test::binary_dir() / "tests" / "undistort_out" / "cam_160.yaml").string();
  std::filesystem::remove_all(std::filesystem::path(out).parent_path());
  NodeHarness<UndistortNode> h("calibration: " + calib +
                               "\nwidth: 160\nheight: 120\nwrite_calibration: " + out);
  ASSERT_TRUE(h.open());
  std::string error;
  const auto back = ud::load_camera_calibration(out, "", &error);
  ASSERT_TRUE(back) << error;
  EXPECT_EQ(back->image_size, cv::Size(160, 120));
  EXPECT_NEAR(back->camera_matrix.at<double>(0, 0), 520.0 / 4, 1e-9);
  EXPECT_NEAR(back->camera_matrix.at<double>(0, 2), (322.3 + 0.5) / 4 - 0.5, 1e-9);
  EXPECT_EQ(cv::countNonZero(back->distortion), 0);
}

TEST(Undistort, AlphaZeroHasNoBlackBorder) {
  const std::string calib = write_calibration("undistort_alpha.yaml");
  NodeHarness<UndistortNode> h("calibration: " + calib + "\nalpha: 0");
  ASSERT_TRUE(h.open());
  h.push(UndistortNode::kIn, 1,
         ImageFrame{"cam", 0, cv::Mat(kSize, CV_8UC3, cv::Scalar(50, 90, 200))});
  ASSERT_TRUE(h.run());
  const cv::Mat img = h.values(UndistortNode::kOut)[0].image;
  EXPECT_EQ(img.type(), CV_8UC3);
  cv::Mat grey;
  cv::extractChannel(img, grey, 0);
  EXPECT_GT(cv::countNonZero(grey), 0.99 * grey.total());
}

TEST(Undistort, ErrorsNameTheProblem) {
  {
    NodeHarness<UndistortNode> h("calibration: /nonexistent/cam.yaml");
    const furrow::Status st = h.open();
    ASSERT_FALSE(st);
    EXPECT_NE(st.message().find("/nonexistent/cam.yaml"), std::string::npos) << st.message();
  }
  const std::string bad = (furrow::test::binary_dir() / "tests" / "undistort_bad.yaml").string();
  {
    cv::FileStorage fs(bad, cv::FileStorage::WRITE);
    fs << "image_width" << 640 << "image_height" << 480 << "camera_matrix" << camera_matrix();
  }
  {
    NodeHarness<UndistortNode> h("calibration: " + bad);
    const furrow::Status st = h.open();
    ASSERT_FALSE(st);
    EXPECT_NE(st.message().find("distortion_coefficients"), std::string::npos) << st.message();
  }
  const std::string calib = write_calibration("undistort_err.yaml");
  {
    NodeHarness<UndistortNode> h("calibration: " + calib + "\nwidth: 320");
    const furrow::Status st = h.open();
    ASSERT_FALSE(st);
    EXPECT_NE(st.message().find("both"), std::string::npos) << st.message();
  }
  {
    NodeHarness<UndistortNode> h("calibration: " + calib);
    ASSERT_TRUE(h.open());
    h.push(UndistortNode::kIn, 1,
           ImageFrame{"down", 42, cv::Mat(240, 320, CV_8UC1, cv::Scalar(1))});
    const furrow::Status st = h.run();
    ASSERT_FALSE(st);
    EXPECT_NE(st.message().find("frame 42"), std::string::npos) << st.message();
    EXPECT_NE(st.message().find("320x240"), std::string::npos) << st.message();
  }
  {
    NodeHarness<UndistortNode> h("calibration: " + calib);
    ASSERT_TRUE(h.open());
    h.push(UndistortNode::kIn, 1, ImageFrame{"down", 3, cv::Mat()});
    const furrow::Status st = h.run();
    ASSERT_FALSE(st);
    EXPECT_NE(st.message().find("empty"), std::string::npos) << st.message();
  }
}

// A synthetic rectified-by-construction stereo file: identity rotation, pure x baseline, no
// distortion. Rectification must leave the images unchanged, and scale P1, P2, Q on resize.
TEST(StereoRectify, IdentityRigAndScaledProjection) {
  const std::string path =
      (furrow::test::binary_dir() / "tests" / "rectify_identity.yaml").string();
  const cv::Mat k = (cv::Mat_<double>(3, 3) << 700, 0, 319.5, 0, 700, 239.5, 0, 0, 1);
  const cv::Mat d = cv::Mat::zeros(1, 5, CV_64F);
  const cv::Mat r = cv::Mat::eye(3, 3, CV_64F), t = (cv::Mat_<double>(3, 1) << -0.4, 0, 0);
  cv::Mat r1, r2, p1, p2, q;
  cv::stereoRectify(k, d, k, d, kSize, r, t, r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY, 0);
  {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    fs << "image_width" << 640 << "image_height" << 480;
    fs << "camera_matrix_left" << k << "distortion_coefficients_left" << d;
    fs << "camera_matrix_right" << k << "distortion_coefficients_right" << d;
    fs << "R" << r << "T" << t << "R1" << r1 << "R2" << r2 << "P1" << p1 << "P2" << p2 << "Q" << q;
    fs << "baseline" << 0.4;
  }
  using ud::StereoRectifyNode;
  NodeHarness<StereoRectifyNode> h("calibration: " + path + "\nwidth: 320\nheight: 240");
  ASSERT_TRUE(h.open());
  const ud::StereoMaps& m = h.get().maps();
  EXPECT_NEAR(m.P1.at<double>(0, 0), 350.0, 1e-9);
  EXPECT_NEAR(m.P2.at<double>(0, 3), 0.5 * p2.at<double>(0, 3), 1e-9);
  // Q at the new size gives the same depth for the same scene point: d' = d / 2.
  const cv::Mat x_full = q * (cv::Mat_<double>(4, 1) << 400, 300, 28.0, 1);
  const cv::Mat x_half =
      m.Q * (cv::Mat_<double>(4, 1) << (400 + 0.5) / 2 - 0.5, (300 + 0.5) / 2 - 0.5, 14.0, 1);
  EXPECT_NEAR(x_full.at<double>(2) / x_full.at<double>(3),
              x_half.at<double>(2) / x_half.at<double>(3), 1e-9);
  EXPECT_NEAR(x_full.at<double>(0) / x_full.at<double>(3),
              x_half.at<double>(0) / x_half.at<double>(3), 1e-9);

  cv::Mat img(kSize, CV_8UC1);
  cv::randu(img, 0, 255);
  furrow::msg::ImagePair pair{{"l", 4, img}, {"r", 4, img}};
  h.push(StereoRectifyNode::kIn, 9, pair);
  ASSERT_TRUE(h.run());
  const auto out = h.values(StereoRectifyNode::kOut);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].left.image.size(), cv::Size(320, 240));
  EXPECT_EQ(out[0].right.index, 4);

  furrow::msg::ImagePair wrong{{"l", 5, img}, {"r", 5, cv::Mat(100, 100, CV_8UC1)}};
  h.push(StereoRectifyNode::kIn, 10, wrong);
  const furrow::Status st = h.run();
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("right image of pair 5"), std::string::npos) << st.message();
}

TEST(StereoRectify, MonoFileIsRejectedWithKeyName) {
  NodeHarness<ud::StereoRectifyNode> h("calibration: " + write_calibration("rectify_mono.yaml"));
  const furrow::Status st = h.open();
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("camera_matrix_left"), std::string::npos) << st.message();
}

}  // namespace
