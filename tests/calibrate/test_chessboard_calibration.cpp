// SPDX-License-Identifier: Apache-2.0
// Mono and stereo calibration on the OpenCV stereo sample set (13 pairs, 9x6 inner corners,
// 25 mm squares, 640x480), and stereo.rectify aligning the board corners to the same row.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "furrow/calibrate/calibration.hpp"
#include "furrow/testing.hpp"
#include "test_data.hpp"
#include "undistort/rectify_maps.hpp"
#include "undistort/stereo_rectify_node.hpp"

namespace {

using namespace furrow::calibrate;
constexpr const char* kSet = "calibration/chessboard_stereo";

std::string set_dir() { return (furrow::test::shared_data_dir() / kSet).string(); }

BoardSpec board() { return BoardSpec{cv::Size(9, 6), 0.025}; }

class ChessboardCalibration : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!std::filesystem::exists(furrow::test::shared_data_dir() / kSet)) return;
    std::string error;
    stereo_ = calibrate_stereo(expand_glob(set_dir() + "/left*.jpg"),
                               expand_glob(set_dir() + "/right*.jpg"), board(), &error);
    error_ = error;
  }
  static std::optional<StereoCalibration> stereo_;
  static std::string error_;
};
std::optional<StereoCalibration> ChessboardCalibration::stereo_;
std::string ChessboardCalibration::error_;

TEST_F(ChessboardCalibration, MonoEachCameraAllImagesBelowHalfPixel) {
  FURROW_REQUIRE_SHARED_DATA(kSet);
  std::optional<MonoCalibration> cams[2];
  const char* sides[2] = {"left", "right"};
  for (int s = 0; s < 2; ++s) {
    const auto paths = expand_glob(set_dir() + "/" + sides[s] + "*.jpg");
    ASSERT_EQ(paths.size(), 13u);
    std::string error;
    cams[s] = calibrate_mono(paths, board(), &error);
    ASSERT_TRUE(cams[s]) << error;
    EXPECT_EQ(cams[s]->per_view.size(), 13u) << sides[s];
    EXPECT_TRUE(cams[s]->rejected.empty());
    EXPECT_LT(cams[s]->rms_px, 0.5) << sides[s];
    EXPECT_EQ(cams[s]->image_size, cv::Size(640, 480));
    for (const auto& v : cams[s]->per_view) EXPECT_LT(v.rms_px, 1.0) << v.path;
    RecordProperty(std::string("rms_") + sides[s], std::to_string(cams[s]->rms_px));
    std::printf("%s: rms %.4f px fx %.2f fy %.2f cx %.2f cy %.2f\n", sides[s], cams[s]->rms_px,
                cams[s]->camera_matrix.at<double>(0, 0), cams[s]->camera_matrix.at<double>(1, 1),
                cams[s]->camera_matrix.at<double>(0, 2), cams[s]->camera_matrix.at<double>(1, 2));
  }
  const double fl = cams[0]->camera_matrix.at<double>(0, 0),
               fr = cams[1]->camera_matrix.at<double>(0, 0);
  EXPECT_NEAR(fl / fr, 1.0, 0.02);
  const double fyl = cams[0]->camera_matrix.at<double>(1, 1),
               fyr = cams[1]->camera_matrix.at<double>(1, 1);
  EXPECT_NEAR(fyl / fyr, 1.0, 0.02);
}

TEST_F(ChessboardCalibration, StereoAllPairsBelowHalfPixelPlausibleBaseline) {
  FURROW_REQUIRE_SHARED_DATA(kSet);
  ASSERT_TRUE(stereo_) << error_;
  EXPECT_EQ(stereo_->per_pair.size(), 13u);
  EXPECT_TRUE(stereo_->rejected.empty());
  EXPECT_LT(stereo_->rms_px, 0.5);
  EXPECT_LT(stereo_->left.rms_px, 0.5);
  EXPECT_LT(stereo_->right.rms_px, 0.5);
  const double fl = stereo_->left.camera_matrix.at<double>(0, 0);
  const double fr = stereo_->right.camera_matrix.at<double>(0, 0);
  EXPECT_NEAR(fl / fr, 1.0, 0.02);
  // Right camera to the right of the left one: T.x < 0 (right_T_left), baseline of a desk rig.
  const double b = stereo_->baseline_m();
  EXPECT_GT(b, 0.02);
  EXPECT_LT(b, 0.5);
  EXPECT_LT(stereo_->T.at<double>(0), 0.0);
  EXPECT_GT(std::abs(stereo_->T.at<double>(0)), 0.9 * b) << "baseline should be mostly along x";
  std::printf("stereo: rms %.4f px, T [%.4f %.4f %.4f] m, baseline %.4f m, rectified f %.2f\n",
              stereo_->rms_px, stereo_->T.at<double>(0), stereo_->T.at<double>(1),
              stereo_->T.at<double>(2), b, stereo_->P1.at<double>(0, 0));
}

// Corners mapped through the rectification (undistortPoints with R1/P1, R2/P2) of every pair.
TEST_F(ChessboardCalibration, RectifiedCornersShareRows) {
  FURROW_REQUIRE_SHARED_DATA(kSet);
  ASSERT_TRUE(stereo_) << error_;
  const auto left = expand_glob(set_dir() + "/left*.jpg");
  const auto right = expand_glob(set_dir() + "/right*.jpg");
  std::vector<double> all;
  double worst_pair_mean = 0;
  for (std::size_t i = 0; i < left.size(); ++i) {
    const BoardView l = detect_board(cv::imread(left[i], cv::IMREAD_GRAYSCALE), board(), left[i]);
    const BoardView r = detect_board(cv::imread(right[i], cv::IMREAD_GRAYSCALE), board(), right[i]);
    ASSERT_TRUE(l.found && r.found) << left[i];
    std::vector<cv::Point2f> lr, rr;
    cv::undistortPoints(l.corners, lr, stereo_->left.camera_matrix, stereo_->left.distortion,
                        stereo_->R1, stereo_->P1);
    cv::undistortPoints(r.corners, rr, stereo_->right.camera_matrix, stereo_->right.distortion,
                        stereo_->R2, stereo_->P2);
    double sum = 0, worst = 0;
    for (std::size_t k = 0; k < lr.size(); ++k) {
      const double dy = std::abs(lr[k].y - rr[k].y);
      all.push_back(dy);
      sum += dy;
      worst = std::max(worst, dy);
    }
    const double mean = sum / static_cast<double>(lr.size());
    worst_pair_mean = std::max(worst_pair_mean, mean);
    std::printf("  pair %s: row difference mean %.3f px, max %.3f px\n",
                std::filesystem::path(left[i]).filename().c_str(), mean, worst);
    EXPECT_LT(mean, 0.5) << left[i];
  }
  std::sort(all.begin(), all.end());
  double total = 0;
  for (double d : all) total += d;
  const double p95 = all[static_cast<std::size_t>(0.95 * static_cast<double>(all.size() - 1))];
  std::printf(
      "rectified row difference over %zu corners: mean %.4f px, 95th pct %.4f px, max %.4f px\n",
      all.size(), total / static_cast<double>(all.size()), p95, all.back());
  // Each corner carries its own detection noise (RMS reprojection ~0.2 px per axis), so the
  // bound is on the bulk (95 % of corners within 0.5 px) and every pair's mean; single corners
  // may exceed it slightly.
  EXPECT_LT(p95, 0.5);
  EXPECT_LT(total / static_cast<double>(all.size()), 0.25);
  EXPECT_LT(worst_pair_mean, 0.5);
  EXPECT_LT(all.back(), 1.0);
}

// The same through the stereo.rectify node on real images: corners found again in the
// rectified images lie on the same rows.
TEST_F(ChessboardCalibration, StereoRectifyNodeAlignsRows) {
  FURROW_REQUIRE_SHARED_DATA(kSet);
  ASSERT_TRUE(stereo_) << error_;
  const std::string yaml =
      (furrow::test::binary_dir() / "tests" / "calib_stereo_test.yaml").string();
  std::string error;
  ASSERT_TRUE(save_stereo_yaml(*stereo_, yaml, &error)) << error;
  using furrow::undistort::StereoRectifyNode;
  furrow::testing::NodeHarness<StereoRectifyNode> h("calibration: " + yaml);
  ASSERT_TRUE(h.open()) << "open failed";
  const auto left = expand_glob(set_dir() + "/left*.jpg");
  const auto right = expand_glob(set_dir() + "/right*.jpg");
  for (std::size_t i = 0; i < left.size(); ++i) {
    furrow::msg::ImagePair p;
    p.left = {"left", static_cast<std::int64_t>(i), cv::imread(left[i], cv::IMREAD_GRAYSCALE)};
    p.right = {"right", static_cast<std::int64_t>(i), cv::imread(right[i], cv::IMREAD_GRAYSCALE)};
    h.push(StereoRectifyNode::kIn, static_cast<furrow::Timestamp>(i), std::move(p));
  }
  ASSERT_TRUE(h.run());
  const auto out = h.values(StereoRectifyNode::kOut);
  ASSERT_EQ(out.size(), left.size());
  double sum = 0;
  int n = 0, pairs = 0;
  for (const auto& p : out) {
    EXPECT_EQ(p.left.image.size(), cv::Size(640, 480));
    const BoardView l = detect_board(p.left.image, board(), "rect left");
    const BoardView r = detect_board(p.right.image, board(), "rect right");
    if (!l.found || !r.found) continue;  // alpha 0 crops: a board near the edge may leave view
    ++pairs;
    for (std::size_t k = 0; k < l.corners.size(); ++k) {
      sum += std::abs(l.corners[k].y - r.corners[k].y);
      ++n;
    }
  }
  ASSERT_GE(pairs, 10);
  std::printf("rectified images: %d pairs re-detected, mean row difference %.4f px\n", pairs,
              sum / n);
  EXPECT_LT(sum / n, 0.5);
}

TEST(Chessboard, RejectedImagesAreListed) {
  FURROW_REQUIRE_SHARED_DATA(kSet);
  // A blank image and a missing file among real views: both listed, calibration still succeeds.
  const std::string blank = (furrow::test::binary_dir() / "tests" / "calib_blank.png").string();
  cv::imwrite(blank, cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)));
  auto paths = expand_glob(set_dir() + "/left0*.jpg");
  paths.push_back(blank);
  std::string error;
  const auto c = calibrate_mono(paths, board(), &error);
  ASSERT_TRUE(c) << error;
  ASSERT_EQ(c->rejected.size(), 1u);
  EXPECT_NE(c->rejected[0].find("calib_blank.png: board not found"), std::string::npos)
      << c->rejected[0];
  EXPECT_EQ(c->per_view.size(), paths.size() - 1);
}

TEST(Chessboard, TooFewViewsIsAnError) {
  std::string error;
  EXPECT_FALSE(calibrate_mono({}, board(), &error));
  EXPECT_NE(error.find("at least 3"), std::string::npos) << error;
  EXPECT_FALSE(calibrate_stereo({"a.png"}, {}, board(), &error));
  EXPECT_NE(error.find("1 left images but 0 right"), std::string::npos) << error;
}

}  // namespace
