// SPDX-License-Identifier: Apache-2.0
// `furrow calibrate` end to end: mono and stereo on the OpenCV sample set, the files read back by
// undistort and stereo.rectify, range-curve, and the usage / data error exits.
#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "calibrate_cli.hpp"
#include "furrow/testing.hpp"
#include "test_data.hpp"
#include "undistort/stereo_rectify_node.hpp"
#include "undistort/undistort_node.hpp"

namespace {

using furrow::calibrate::run_calibrate_cli;
constexpr const char* kSet = "calibration/chessboard_stereo";

struct CliResult {
  int code;
  std::string out, err;
};
CliResult run(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  const int code = run_calibrate_cli(args, out, err);
  return {code, out.str(), err.str()};
}
std::string tmp(const std::string& name) {
  return (furrow::test::binary_dir() / "tests" / name).string();
}

TEST(CalibrateCli, MonoThenUndistortReadsIt) {
  FURROW_REQUIRE_SHARED_DATA(kSet);
  const std::string dir = (furrow::test::shared_data_dir() / kSet).string();
  const std::string out = tmp("cli_left.yaml");
  const CliResult r = run({"mono", "--images", dir + "/left*.jpg", "--pattern", "9x6", "--square",
                           "0.025", "--out", out});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("used 13 of 13 images"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("left01.jpg"), std::string::npos) << "per-image listing";
  EXPECT_NE(r.out.find("RMS reprojection error"), std::string::npos);

  using furrow::undistort::UndistortNode;
  furrow::testing::NodeHarness<UndistortNode> h("calibration: " + out +
                                                "\nwidth: 320\nheight: 240");
  ASSERT_TRUE(h.open());
  h.push(UndistortNode::kIn, 5,
         furrow::msg::ImageFrame{"left", 1, cv::imread(dir + "/left01.jpg", cv::IMREAD_GRAYSCALE)});
  ASSERT_TRUE(h.run());
  const auto frames = h.values(UndistortNode::kOut);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].image.size(), cv::Size(320, 240));
}

TEST(CalibrateCli, StereoThenRectifyReadsIt) {
  FURROW_REQUIRE_SHARED_DATA(kSet);
  const std::string dir = (furrow::test::shared_data_dir() / kSet).string();
  const std::string out = tmp("cli_stereo.yaml");
  const CliResult r = run({"stereo", "--left", dir + "/left*.jpg", "--right", dir + "/right*.jpg",
                           "--pattern=9x6", "--square=0.025", "--out", out});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("used 13 of 13 pairs"), std::string::npos) << r.out;
  std::printf("%s", r.out.c_str());
  cv::FileStorage fs(out, cv::FileStorage::READ);
  for (const char* key : {"R", "T", "E", "F", "R1", "R2", "P1", "P2", "Q", "baseline",
                          "camera_matrix_left", "distortion_coefficients_right"}) {
    EXPECT_FALSE(fs[key].empty()) << key;
  }
  using furrow::undistort::StereoRectifyNode;
  const std::string rect = tmp("cli_stereo_rect_320.yaml");
  furrow::testing::NodeHarness<StereoRectifyNode> h(
      "calibration: " + out + "\nwidth: 320\nheight: 240\nwrite_calibration: " + rect);
  ASSERT_TRUE(h.open());
  cv::FileStorage rf(rect, cv::FileStorage::READ);
  ASSERT_TRUE(rf.isOpened());
  EXPECT_EQ(static_cast<int>(rf["image_width"]), 320);
  cv::Mat p1;
  rf["P1"] >> p1;
  cv::Mat p1_full;
  fs["P1"] >> p1_full;
  EXPECT_NEAR(p1.at<double>(0, 0), 0.5 * p1_full.at<double>(0, 0), 1e-9);

  // A mono undistort of one camera of the stereo file.
  using furrow::undistort::UndistortNode;
  furrow::testing::NodeHarness<UndistortNode> m("calibration: " + out + "\ncamera: right");
  EXPECT_TRUE(m.open());
  furrow::testing::NodeHarness<UndistortNode> a("calibration: " + out);
  const furrow::Status st = a.open();
  EXPECT_FALSE(st);
  EXPECT_NE(st.message().find("camera: left or right"), std::string::npos) << st.message();
}

TEST(CalibrateCli, RangeCurve) {
  const std::string csv = tmp("cli_pairs.csv");
  {
    std::ofstream f(csv);
    for (double z = 2; z <= 15; z += 1) f << 280.0 / z + 1.5 << "," << z << "\n";
  }
  const std::string out = tmp("cli_curve.yaml");
  CliResult r = run({"range-curve", "--csv", csv, "--out", out});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("R^2 1"), std::string::npos) << r.out;
  r = run({"range-curve", "--csv", csv, "--out", out, "--model", "poly2"});
  EXPECT_EQ(r.code, 0) << r.err;
  r = run({"range-curve", "--csv", csv, "--out", out, "--model", "cubic"});
  EXPECT_EQ(r.code, 2);
  r = run({"range-curve", "--csv", tmp("nope.csv"), "--out", out});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("nope.csv"), std::string::npos) << r.err;
}

TEST(CalibrateCli, UsageAndDataErrors) {
  CliResult r = run({"--help"});
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("furrow calibrate mono"), std::string::npos);
  EXPECT_EQ(run({}).code, 2);
  EXPECT_EQ(run({"fisheye"}).code, 2);
  EXPECT_EQ(run({"mono", "--images", "x/*.png", "--out", "o.yaml", "--pattern", "9by6"}).code, 2);
  EXPECT_EQ(run({"mono", "--images", "x/*.png", "--out", "o.yaml", "--square", "-1"}).code, 2);
  EXPECT_EQ(run({"mono", "--images", "x/*.png"}).code, 2);  // no --out
  EXPECT_EQ(run({"mono", "--bogus", "1"}).code, 2);
  r = run({"mono", "--images", tmp("no_such_dir") + "/*.png", "--out", tmp("o.yaml")});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("matches no files"), std::string::npos) << r.err;
  // Images without a board: listed, then a data error.
  const std::string blank = tmp("cli_blank_0.png");
  cv::imwrite(blank, cv::Mat(120, 160, CV_8UC1, cv::Scalar(90)));
  r = run({"mono", "--images", tmp("cli_blank_*.png"), "--out", tmp("o.yaml")});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("only 0 of 1 images show the board"), std::string::npos) << r.err;
}

}  // namespace
