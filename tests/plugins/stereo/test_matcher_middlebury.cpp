// SPDX-License-Identifier: Apache-2.0
// The scan-line matcher (the same core function stereo.match uses) on real rectified pairs with
// ground-truth disparity: Middlebury 2014 Motorcycle (Scharstein et al., GCPR 2014) and the
// 2001/2003 sets Tsukuba, Venus, Teddy, Cones (Scharstein & Szeliski, IJCV 2002 / CVPR 2003).
// The test picks a few hundred well-textured points with known, locally smooth ground truth, puts
// the template around each point of the LEFT image (ground truth belongs to the left image) and
// searches the right image along the scan line.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "stereo/scanline_matcher.hpp"
#include "stereo/stereo_geometry.hpp"
#include "test_data.hpp"

namespace furrow::stereo {
namespace {

// PFM 'Pf' (one channel), scale < 0 = little-endian, rows stored bottom-to-top, inf = unknown.
cv::Mat read_pfm(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string magic;
  int w = 0, h = 0;
  double scale = 0;
  in >> magic >> w >> h >> scale;
  in.get();  // the single whitespace after the header
  if (magic != "Pf" || w <= 0 || h <= 0 || scale >= 0) return {};
  cv::Mat m(h, w, CV_32F);
  for (int y = h - 1; y >= 0; --y) in.read(reinterpret_cast<char*>(m.ptr<float>(y)), sizeof(float) * w);
  if (!in) return {};
  return m;
}

struct Point {
  cv::Point p;
  double gt;
};

// Well-textured points with smooth known ground truth over the whole template window.
std::vector<Point> pick_points(const cv::Mat& grey, const cv::Mat& gt, int tmpl, double max_gt,
                               std::size_t count) {
  cv::Mat eig;
  cv::cornerMinEigenVal(grey, eig, 5, 3);
  const int half = tmpl / 2 + 1;
  struct Cand {
    cv::Point p;
    double gt, score;
  };
  std::vector<Cand> cands;
  const int step = 4;
  for (int y = half + 3; y < grey.rows - half - 3; y += step) {
    for (int x = half + static_cast<int>(max_gt) + 2; x < grey.cols - half - 2; x += step) {
      const cv::Rect win(x - half, y - half, 2 * half + 1, 2 * half + 1);
      const cv::Mat g = gt(win);
      double lo, hi;
      cv::minMaxLoc(g, &lo, &hi);
      if (!(lo > 0) || !std::isfinite(hi) || hi - lo > 1.5) continue;  // unknown or a depth edge
      cands.push_back({cv::Point(x, y), gt.at<float>(y, x), eig.at<float>(y, x)});
    }
  }
  std::sort(cands.begin(), cands.end(), [](const Cand& a, const Cand& b) { return a.score > b.score; });
  std::vector<Point> out;
  for (const Cand& c : cands) {
    if (out.size() >= count) break;
    out.push_back({c.p, c.gt});
  }
  return out;
}

struct Result {
  std::size_t points = 0, valid = 0;
  double median_abs = 1e9, within_1px = 0;
  std::vector<std::pair<Point, double>> matches;  // point, estimated disparity
};

Result evaluate(const cv::Mat& left, const cv::Mat& right, const cv::Mat& gt, double max_gt) {
  cv::Mat gl, gr;
  cv::cvtColor(left, gl, cv::COLOR_BGR2GRAY);
  cv::cvtColor(right, gr, cv::COLOR_BGR2GRAY);
  ScanlineMatchParams p;  // thesis defaults: 20 x 20 template, +-1 row scan-line check
  p.min_disparity = 0;
  p.max_disparity = max_gt + 8;
  p.min_score = 0.5;
  const std::vector<Point> pts = pick_points(gl, gt, p.template_width, p.max_disparity, 300);
  Result r;
  r.points = pts.size();
  std::vector<double> err;
  for (const Point& q : pts) {
    // Window centre at integer q: the template's centre is x0 + 9.5 for 20 px, so centre it on
    // q + 0.5 and compare against the ground truth there (bilinear across the two pixels).
    const cv::Point2d c(q.p.x + 0.5, q.p.y + 0.5);
    const ScanlineMatch m = match_along_scanline(gl, gr, c, TemplateSide::kLeft, p);
    if (!m.valid) continue;
    const double g = 0.25 * (gt.at<float>(q.p.y, q.p.x) + gt.at<float>(q.p.y, q.p.x + 1) +
                             gt.at<float>(q.p.y + 1, q.p.x) + gt.at<float>(q.p.y + 1, q.p.x + 1));
    err.push_back(std::abs(m.disparity - g));
    r.matches.push_back({{q.p, g}, m.disparity});
  }
  r.valid = err.size();
  if (!err.empty()) {
    std::vector<double> e = err;
    std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
    r.median_abs = e[e.size() / 2];
    r.within_1px = static_cast<double>(std::count_if(err.begin(), err.end(), [](double v) { return v < 1.0; })) /
                   static_cast<double>(err.size());
  }
  return r;
}

TEST(MiddleburyMatch, MotorcycleDisparityAndDepth) {
  FURROW_REQUIRE_SHARED_DATA("stereo/motorcycle/disp_left.pfm");
  const auto dir = test::shared_data_dir() / "stereo/motorcycle";
  const cv::Mat left = cv::imread((dir / "left.png").string(), cv::IMREAD_COLOR);
  const cv::Mat right = cv::imread((dir / "right.png").string(), cv::IMREAD_COLOR);
  const cv::Mat gt = read_pfm((dir / "disp_left.pfm").string());
  ASSERT_FALSE(left.empty());
  ASSERT_FALSE(gt.empty());
  ASSERT_EQ(gt.size(), left.size());
  double max_gt = 0;
  for (int y = 0; y < gt.rows; ++y)
    for (int x = 0; x < gt.cols; ++x)
      if (std::isfinite(gt.at<float>(y, x))) max_gt = std::max(max_gt, double(gt.at<float>(y, x)));
  const Result r = evaluate(left, right, gt, max_gt);
  ASSERT_GE(r.points, 200u);
  EXPECT_GE(r.valid, 0.9 * r.points);
  EXPECT_LT(r.median_abs, 0.5);
  // Depth by eq. 5.12 with doffs: Z = f B / (d + doffs).
  StereoCalibration calib;
  calib.focal_px = 994.978;
  calib.cx_px = 311.193;
  calib.cy_px = 254.877;
  calib.doffs_px = 31.086;
  calib.baseline_m = 0.193001;
  std::vector<double> rel;
  for (const auto& [q, d] : r.matches) {
    RangeBearingInput in;
    in.disparity = d;
    in.u_left = q.p.x;
    in.u_right = q.p.x - d;
    const RangeBearingResult est = range_bearing(calib, in);
    in.disparity = q.gt;
    in.u_right = q.p.x - q.gt;
    const RangeBearingResult truth = range_bearing(calib, in);
    ASSERT_TRUE(truth.valid);
    if (!est.valid) {
      rel.push_back(1.0);
      continue;
    }
    rel.push_back(std::abs(est.depth - truth.depth) / truth.depth);
  }
  std::nth_element(rel.begin(), rel.begin() + rel.size() / 2, rel.end());
  const double median_rel = rel[rel.size() / 2];
  EXPECT_LT(median_rel, 0.02);
  std::printf("[ stereo ] motorcycle: %zu points, %zu matched, median |d err| %.3f px, %.1f %% < 1 px, "
              "median depth error %.3f %%\n",
              r.points, r.valid, r.median_abs, 100 * r.within_1px, 100 * median_rel);
}

struct Set {
  const char* name;
  const char* left;
  const char* right;
  const char* disp;
  double scale;
};

class MiddleburyClassic : public ::testing::TestWithParam<Set> {};

TEST_P(MiddleburyClassic, DisparityAtTexturedPoints) {
  const Set s = GetParam();
  const std::string rel = std::string("stereo/middlebury/") + s.name;
  FURROW_REQUIRE_SHARED_DATA(rel + "/" + s.disp);
  const auto dir = test::shared_data_dir() / rel;
  const cv::Mat left = cv::imread((dir / s.left).string(), cv::IMREAD_COLOR);
  const cv::Mat right = cv::imread((dir / s.right).string(), cv::IMREAD_COLOR);
  const cv::Mat raw = cv::imread((dir / s.disp).string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(left.empty());
  ASSERT_FALSE(raw.empty());
  cv::Mat gt;
  raw.convertTo(gt, CV_32F, 1.0 / s.scale);  // 0 stays 0 = unknown
  double lo, max_gt;
  cv::minMaxLoc(gt, &lo, &max_gt);
  const Result r = evaluate(left, right, gt, max_gt);
  ASSERT_GE(r.points, 150u) << s.name;
  EXPECT_GE(r.valid, 0.85 * r.points) << s.name;
  EXPECT_LT(r.median_abs, 0.5) << s.name;
  std::printf("[ stereo ] %s: %zu points, %zu matched, median |d err| %.3f px, %.1f %% < 1 px\n", s.name,
              r.points, r.valid, r.median_abs, 100 * r.within_1px);
}

INSTANTIATE_TEST_SUITE_P(Sets, MiddleburyClassic,
                         ::testing::Values(Set{"tsukuba", "im3.png", "im4.png", "disp3.pgm", 16},
                                           Set{"venus", "im2.png", "im6.png", "disp2.pgm", 8},
                                           Set{"teddy", "im2.png", "im6.png", "disp2.png", 4},
                                           Set{"cones", "im2.png", "im6.png", "disp2.png", 4}),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace furrow::stereo
