// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iostream>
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

// A static shadow over moving ground, as the vehicle's own shadow in the downward camera: a
// multiplicative 0.35 (ambient light only) beyond a soft diagonal edge that stays put in the image.
cv::Mat with_static_shadow(const cv::Mat& img) {
  cv::Mat f;
  img.convertTo(f, CV_32F);
  for (int y = 0; y < f.rows; ++y) {
    for (int x = 0; x < f.cols; ++x) {
      const double d = (x - 0.5 * y - 120.0) / 3.0;  // soft edge, a few px wide
      const double lit = 1.0 / (1.0 + std::exp(d));  // 1 left of the edge, 0 right of it
      f.at<float>(y, x) *= static_cast<float>(0.35 + 0.65 * lit);
    }
  }
  cv::Mat out;
  f.convertTo(out, CV_8U);
  return out;
}

double distance_to_shadow_edge(const cv::Point2f& p) {
  return std::abs(p.x - 0.5 * p.y - 120.0) / std::sqrt(1.25);
}

struct ShadowRun {
  std::vector<double> median_error;  // per frame, px
  std::vector<std::size_t> tracks;
  double min_edge_distance = 1e9;    // closest track end to the shadow edge, px
};

// Ground accelerating to 40 px/frame along the image (15 fps at 320x240 on the tractor) under the
// static shadow; flow errors against the known shift.
ShadowRun run_under_shadow(const KltParams& params) {
  const cv::Mat tex = test::load_texture("gravel.png");
  const cv::Rect crop(96, 260, 320, 240);
  const double step[] = {0, 8, 20, 32, 40, 40, 40, 40};
  KltTracker tracker(params);
  ShadowRun run;
  double shift = 0.0;
  for (int k = 0; k < 8; ++k) {
    shift += step[k];
    const FlowField f = tracker.process(with_static_shadow(test::shifted_crop(tex, 0.0, shift, crop)));
    if (k == 0) continue;
    std::vector<double> err;
    for (const Track& t : f.tracks) {
      err.push_back(std::hypot(t.cur_pt.x - t.prev_pt.x, t.cur_pt.y - t.prev_pt.y - step[k]));
      run.min_edge_distance = std::min(run.min_edge_distance, distance_to_shadow_edge(t.cur_pt));
    }
    run.median_error.push_back(err.empty() ? 1e9 : median(err));
    run.tracks.push_back(f.tracks.size());
  }
  return run;
}

TEST(Klt, LargeMotionUnderTheVehiclesShadow) {
  FURROW_REQUIRE_SHARED_DATA("textures/gravel.png");
  const ShadowRun run = run_under_shadow(KltParams{});
  for (std::size_t k = 0; k < run.median_error.size(); ++k) {
    EXPECT_GT(run.tracks[k], 40u) << "frame " << k + 1;
    EXPECT_LT(run.median_error[k], 0.2) << "frame " << k + 1;
  }
  // The edge mask keeps every LK window off the shadow's rim; without it tracks end on it.
  std::cout << "closest track to the shadow rim: " << run.min_edge_distance << " px\n";
  EXPECT_GT(run.min_edge_distance, 15.0);  // beyond the 21 px window's half plus the soft rim
  KltParams no_mask;
  no_mask.edge_mask = false;
  const double unmasked = run_under_shadow(no_mask).min_edge_distance;
  std::cout << "without the mask: " << unmasked << " px\n";
  EXPECT_LT(unmasked, 15.0);
  // (Gravel keeps enough coarse structure to track 40 px without the motion prior; the rendered
  // clod soil does not: test_vo_nodes_integration's 15 fps run covers that.)
}

// The texture photos moving at 12 px per frame without any shadow: nothing is illumination, so the
// stationarity mask must stay (nearly) empty. The earlier gradient rule is printed for reference.
TEST(Klt, EdgeMaskLeavesRealTexturesAlone) {
  FURROW_REQUIRE_SHARED_DATA("textures/brick.png");
  for (const char* name : {"gravel.png", "grass.png", "brick.png"}) {
    const cv::Mat tex = test::load_texture(name);
    ASSERT_FALSE(tex.empty());
    const cv::Rect crop(96, 40, 320, 240);
    for (const auto mode : {KltParams::EdgeMaskMode::kStationary, KltParams::EdgeMaskMode::kGradient}) {
      KltParams p;
      p.edge_mask_mode = mode;
      KltTracker tracker(p);
      double masked = 0.0;
      for (int k = 0; k < 10; ++k) {
        const FlowField f = tracker.process(test::shifted_crop(tex, 2.0 * k, 12.0 * k, crop));
        masked += tracker.masked_fraction();
        if (k > 0 && mode == KltParams::EdgeMaskMode::kStationary) {
          EXPECT_GT(f.tracks.size(), 100u) << name << " frame " << k;
        }
      }
      masked /= 10.0;
      std::cout << name << (mode == KltParams::EdgeMaskMode::kStationary ? " stationary" : " gradient")
                << " mask: " << 100.0 * masked << " % of the frame\n";
      if (mode == KltParams::EdgeMaskMode::kStationary) {
        EXPECT_LT(masked, 0.01) << name;
      }
    }
  }
}

// The real lab-floor recording (high-contrast checkerboard, motion blur, rolling shutter, 320x240
// at about 60 fps): frames 400-600 in flight. The gradient rule masked most of every frame; the
// stationarity mask leaves the floor alone and every frame keeps its tracks.
TEST(Klt, EdgeMaskLeavesARealFloorAlone) {
  FURROW_REQUIRE_SHARED_DATA("real/opticflow_direct_dev/images/test734.png");
  const auto dir = ::furrow::test::shared_data_dir() / "real/opticflow_direct_dev/images";
  double masked_stationary = 0.0, masked_gradient = 0.0;
  std::size_t fewest = 100000;
  KltTracker stationary;
  KltParams gp;
  gp.edge_mask_mode = KltParams::EdgeMaskMode::kGradient;
  KltTracker gradient(gp);
  const int first = 734, count = 200;  // file testN.png = frame N - 334 of the recording
  for (int n = first; n < first + count; ++n) {
    const cv::Mat img =
        cv::imread((dir / ("test" + std::to_string(n) + ".png")).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(img.empty()) << n;
    const FlowField f = stationary.process(img);
    gradient.process(img);
    if (n == first) continue;
    fewest = std::min(fewest, f.tracks.size());
    masked_stationary += stationary.masked_fraction();
    masked_gradient += gradient.masked_fraction();
  }
  masked_stationary /= count - 1;
  masked_gradient /= count - 1;
  std::cout << "lab floor, mean share masked: stationary " << 100.0 * masked_stationary
            << " %, gradient rule " << 100.0 * masked_gradient << " %; fewest tracks " << fewest
            << "\n";
  EXPECT_LT(masked_stationary, 0.05);
  EXPECT_GT(masked_gradient, 0.3);  // what the earlier default did to this floor
  EXPECT_GE(fewest, 20u);
}

// An auto-exposure step: one frame 11.7 % brighter than the one before (gain), on gravel moving
// 3 px per frame. The raw LK residual (mean |I1 - I0|, 12 grey levels allowed) rejects the
// frame's tracks; with the window's gain and bias removed they pass, with the same accuracy.
TEST(Klt, SurvivesAnExposureStep) {
  FURROW_REQUIRE_SHARED_DATA("textures/gravel.png");
  const cv::Mat tex = test::load_texture("gravel.png");
  const cv::Rect crop(96, 130, 320, 240);
  for (const auto mode : {KltParams::ResidualMode::kGainBias, KltParams::ResidualMode::kAbsolute}) {
    KltParams p;
    p.residual_mode = mode;
    KltTracker tracker(p);
    std::size_t step_tracks = 0;
    double step_error = 0.0;
    for (int k = 0; k < 6; ++k) {
      cv::Mat img = test::shifted_crop(tex, 0.5 * k, 3.0 * k, crop);
      if (k >= 3) img.convertTo(img, CV_8U, 1.117);  // brighter from frame 3 on
      const FlowField f = tracker.process(img);
      if (k != 3) continue;
      step_tracks = f.tracks.size();
      std::vector<double> err;
      for (const Track& t : f.tracks) {
        err.push_back(std::hypot(t.cur_pt.x - t.prev_pt.x - 0.5, t.cur_pt.y - t.prev_pt.y - 3.0));
      }
      if (!err.empty()) step_error = median(err);
    }
    if (mode == KltParams::ResidualMode::kGainBias) {
      std::cout << "exposure step: " << step_tracks << " tracks, median error " << step_error
                << " px\n";
      EXPECT_GT(step_tracks, 150u);
      EXPECT_LT(step_error, 0.1);
    } else {
      std::cout << "exposure step, absolute residual: " << step_tracks << " tracks\n";
      EXPECT_LT(step_tracks, 20u);  // the failure this mode had
    }
  }
}

}  // namespace
}  // namespace furrow::vo
