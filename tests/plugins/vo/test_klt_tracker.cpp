#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "vo/klt_tracker.hpp"
#include "vo_test_images.hpp"

namespace furrow::vo {
namespace {

// Middlebury .flo: float tag 202021.25, int32 width, int32 height, width*height (u, v) float32
// pairs row-major; |value| > 1e9 means unknown. Returns CV_32FC2, empty on any format error.
cv::Mat read_flo(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  float tag = 0.0f;
  std::int32_t w = 0, h = 0;
  in.read(reinterpret_cast<char*>(&tag), 4);
  in.read(reinterpret_cast<char*>(&w), 4);
  in.read(reinterpret_cast<char*>(&h), 4);
  if (!in || tag != 202021.25f || w <= 0 || h <= 0 || w > 100000 || h > 100000) return {};
  cv::Mat flow(h, w, CV_32FC2);
  in.read(reinterpret_cast<char*>(flow.data), static_cast<std::streamsize>(w) * h * 8);
  if (!in) return {};
  return flow;
}

bool known(const cv::Vec2f& f) {
  return std::isfinite(f[0]) && std::isfinite(f[1]) && std::fabs(f[0]) < 1e9f &&
         std::fabs(f[1]) < 1e9f;
}

// Ground-truth flow at a sub-pixel point, bilinear; false if any neighbour is unknown.
bool gt_at(const cv::Mat& flow, cv::Point2f p, cv::Vec2f& out) {
  const int x0 = static_cast<int>(std::floor(p.x)), y0 = static_cast<int>(std::floor(p.y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= flow.cols || y0 + 1 >= flow.rows) return false;
  const float ax = p.x - x0, ay = p.y - y0;
  const cv::Vec2f f00 = flow.at<cv::Vec2f>(y0, x0), f01 = flow.at<cv::Vec2f>(y0, x0 + 1);
  const cv::Vec2f f10 = flow.at<cv::Vec2f>(y0 + 1, x0), f11 = flow.at<cv::Vec2f>(y0 + 1, x0 + 1);
  if (!known(f00) || !known(f01) || !known(f10) || !known(f11)) return false;
  out = (1 - ay) * ((1 - ax) * f00 + ax * f01) + ay * ((1 - ax) * f10 + ax * f11);
  return true;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

class KltMiddlebury : public ::testing::TestWithParam<const char*> {};

TEST_P(KltMiddlebury, MedianEndpointErrorBelowHalfPixel) {
  FURROW_REQUIRE_SHARED_DATA("flow/middlebury/RubberWhale/flow10.flo");
  const auto dir = ::furrow::test::shared_data_dir() / "flow/middlebury" / GetParam();
  const cv::Mat f0 = cv::imread((dir / "frame10.png").string(), cv::IMREAD_COLOR);
  const cv::Mat f1 = cv::imread((dir / "frame11.png").string(), cv::IMREAD_COLOR);
  const cv::Mat gt = read_flo((dir / "flow10.flo").string());
  ASSERT_FALSE(f0.empty());
  ASSERT_FALSE(f1.empty());
  ASSERT_FALSE(gt.empty());
  ASSERT_EQ(gt.size(), f0.size());
  cv::Mat g0, g1;
  cv::cvtColor(f0, g0, cv::COLOR_BGR2GRAY);
  cv::cvtColor(f1, g1, cv::COLOR_BGR2GRAY);

  KltParams params;
  params.max_features = 400;
  KltTracker tracker(params);
  const FlowField first = tracker.process(g0);
  EXPECT_TRUE(first.reset);
  EXPECT_TRUE(first.tracks.empty());
  EXPECT_GT(first.detected, 100);
  const FlowField field = tracker.process(g1);
  ASSERT_GT(field.tracks.size(), 50u);

  std::vector<double> epe;
  for (const Track& t : field.tracks) {
    cv::Vec2f g;
    if (!gt_at(gt, t.prev_pt, g)) continue;
    const cv::Point2f d = t.cur_pt - t.prev_pt;
    epe.push_back(std::hypot(d.x - g[0], d.y - g[1]));
    EXPECT_EQ(t.age, 1);
    EXPECT_LE(t.fb_error, params.max_fb_error);
  }
  ASSERT_GT(epe.size(), 50u);
  const double med = median(epe);
  RecordProperty("median_epe_px", std::to_string(med));
  RecordProperty("tracks", static_cast<int>(epe.size()));
  std::cout << GetParam() << ": " << epe.size() << " tracks, median EPE " << med << " px\n";
  EXPECT_LT(med, 0.5);
}

INSTANTIATE_TEST_SUITE_P(RealPairs, KltMiddlebury,
                         ::testing::Values("RubberWhale", "Hydrangea", "Dimetrodon"));

TEST(Klt, CarriesFeaturesAndKeepsIds) {
  FURROW_REQUIRE_SHARED_DATA("textures/gravel.png");
  const cv::Mat tex = test::load_texture("gravel.png");
  const cv::Rect crop(90, 130, 320, 240);
  KltTracker tracker;
  tracker.process(test::shifted_crop(tex, 0.0, 0.0, crop));
  std::vector<std::int64_t> ids_before;
  int total_detected = 0;
  for (int k = 1; k <= 8; ++k) {
    const FlowField f = tracker.process(test::shifted_crop(tex, 1.2 * k, 0.8 * k, crop));
    ASSERT_GT(f.tracks.size(), 50u) << k;
    total_detected += f.detected;
    std::vector<double> err;
    for (const Track& t : f.tracks) {
      err.push_back(std::hypot(t.cur_pt.x - t.prev_pt.x - 1.2, t.cur_pt.y - t.prev_pt.y - 0.8));
    }
    EXPECT_LT(median(err), 0.1) << k;
    if (k == 8) {
      // Most tracks have survived since the first frame: no re-detection every frame.
      int old = 0;
      for (const Track& t : f.tracks) old += t.age >= 6;
      EXPECT_GT(old, static_cast<int>(f.tracks.size()) / 2);
    }
  }
  EXPECT_LT(total_detected, 200);  // only top-ups at the entering border
}

}  // namespace
}  // namespace furrow::vo
