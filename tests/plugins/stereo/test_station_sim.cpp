// SPDX-License-Identifier: Apache-2.0
// The stereo station end to end on rendered views (furrow_sim_render): the red ball at ranges
// 2..15 m and bearings across the field, the station at the field corner (world origin), through
// stereo.tag_detect -> stereo.match -> stereo.range_bearing with the single-node harness.
// Checks: the range error lies within 3 sigma of the reported covariance at least 99 % of the
// time (an honest covariance), median range error at 15 m below 0.25 m, bearing error below
// 0.5 deg.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "station_sim.hpp"

namespace furrow::stereo::test {
namespace {

struct Sample {
  double range_true, bearing_true;
  bool valid;
  double range, bearing, sigma_r, sigma_b;
};

Sample run_one(StationPipeline& pipe, std::int64_t index, double r, double b, double heading,
               double pan_offset) {
  const double x = r * std::cos(b), y = r * std::sin(b);
  const double pan = b - M_PI / 2 + pan_offset;  // pan 0 looks along world +y (bearing pi/2)
  const sim::StationFrame f = frame_with_ball_at(x, y, heading, pan, index);
  const Eigen::Vector3d ball = station().ball_world(f.world_T_body);
  const auto out = pipe.run(index * 200'000'000, render_pair(f), pan);
  if (!out.range.valid) {
    std::printf("[ stereo ] r %.2f: no range (detected %d conf %.2f, matched %d score %.2f d %.2f, "
                "predicted d %.2f)\n", std::hypot(ball.x(), ball.y()), out.detected.found,
                out.detected.confidence, out.matched.found, out.matched.match_score,
                out.matched.disparity, station().predicted_disparity(ball, pan));
  }
  Sample s{std::hypot(ball.x(), ball.y()), std::atan2(ball.y(), ball.x()), out.range.valid,
           out.range.range, out.range.bearing, std::sqrt(out.range.covariance(0, 0)),
           std::sqrt(out.range.covariance(1, 1))};
  return s;
}

TEST(StationSim, RangeBearingAccuracyAndHonestCovariance) {
  StationPipeline pipe;
  ASSERT_TRUE(pipe.ok());
  std::mt19937 rng(2011);
  std::uniform_real_distribution<double> ur(2.0, 15.0), ub(5 * M_PI / 180, 85 * M_PI / 180),
      uh(-M_PI, M_PI), up(-0.2, 0.2);
  std::vector<Sample> all, far;
  std::int64_t index = 0;
  for (int i = 0; i < 80; ++i) {
    const double r = ur(rng), b = ub(rng), h = uh(rng), po = up(rng);
    all.push_back(run_one(pipe, index++, r, b, h, po));
  }
  for (int i = 0; i < 20; ++i) {
    const double b = ub(rng), h = uh(rng), po = up(rng);
    far.push_back(run_one(pipe, index++, 15.0, b, h, po));
    all.push_back(far.back());
  }
  int valid = 0, within = 0;
  double worst_bearing = 0;
  std::vector<double> nsig;
  for (const Sample& s : all) {
    if (!s.valid) continue;
    ++valid;
    const double e = std::abs(s.range - s.range_true);
    nsig.push_back(e / s.sigma_r);
    if (e <= 3 * s.sigma_r) ++within;
    worst_bearing = std::max(worst_bearing, std::abs(wrap_angle(s.bearing - s.bearing_true)));
    if (e > 3 * s.sigma_r || std::abs(wrap_angle(s.bearing - s.bearing_true)) > 0.3 * M_PI / 180) {
      std::printf("[ stereo ] r %.2f b %.1f: est %.3f (sigma %.3f) b %.2f deg\n", s.range_true,
                  s.bearing_true * 180 / M_PI, s.range, s.sigma_r, s.bearing * 180 / M_PI);
    }
  }
  std::vector<double> far_err;
  for (const Sample& s : far)
    if (s.valid) far_err.push_back(std::abs(s.range - s.range_true));
  ASSERT_FALSE(far_err.empty());
  std::sort(far_err.begin(), far_err.end());
  std::sort(nsig.begin(), nsig.end());
  const double median_far = far_err[far_err.size() / 2];
  std::printf("[ stereo ] sim: %d / %zu valid, %.1f %% within 3 sigma (median |e|/sigma %.2f), "
              "max |e|/sigma %.2f, median range error at 15 m %.3f m (%zu valid), worst bearing error %.3f deg\n",
              valid, all.size(), 100.0 * within / std::max(1, valid), nsig[nsig.size() / 2], nsig.back(), median_far,
              far_err.size(), worst_bearing * 180 / M_PI);
  EXPECT_GE(valid, 95);  // of 100 renders; the ball is always in view
  EXPECT_GE(within, 0.99 * valid);
  EXPECT_LT(median_far, 0.25);
  EXPECT_LT(worst_bearing, 0.5 * M_PI / 180);
  EXPECT_GE(far_err.size(), 18u);
}

}  // namespace
}  // namespace furrow::stereo::test
