// SPDX-License-Identifier: Apache-2.0
// The follower closing the loop on the power-tiller model itself (plugins/sim, thesis 3.3), no
// sensors: the true axle pose plus seeded white noise (2 cm, 0.5 deg) stands in for the EKF. Fast
// (a few hundred ms), so the law's behaviour on the real dynamics is checked on every build; the
// full sensor loop is test_control_closed_loop.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "control/follower.hpp"
#include "sim/power_tiller_model.hpp"

namespace furrow::control {
namespace {

struct LoopResult {
  double rms = 0, max = 0, t_end = 0, final_speed = 1e9;
  bool done = false;
  Eigen::Vector2d final_position = Eigen::Vector2d::Zero();
};

LoopResult run_loop(const TillingSpec& spec, double noise_m, double noise_rad) {
  const Path path = plan_tilling(spec);
  PathFollower f(path, FollowerParams{});
  const sim::PowerTillerParams pp;
  sim::PowerTillerModel model(pp);
  sim::State s0;
  s0.x = spec.start_x + pp.cg_ahead_of_axle * std::cos(spec.start_theta);
  s0.y = spec.start_y + pp.cg_ahead_of_axle * std::sin(spec.start_theta);
  s0.theta = spec.start_theta;
  model.reset(s0);
  std::mt19937_64 rng(42);
  std::normal_distribution<double> n01(0.0, 1.0);
  LoopResult r;
  double sum2 = 0;
  int n = 0;
  const double dt = 1.0 / 30.0;
  for (int k = 0; k < 30 * 200; ++k) {
    const sim::State& s = model.state();
    const double x = s.x - pp.cg_ahead_of_axle * std::cos(s.theta);
    const double y = s.y - pp.cg_ahead_of_axle * std::sin(s.theta);
    const FollowerStep step = f.update(k * dt, x + noise_m * n01(rng), y + noise_m * n01(rng),
                                       s.theta + noise_rad * n01(rng), false);
    if (step.on_pass) {
      const double e = cross_track(path.segments[step.segment], x, y);  // on the TRUE pose
      sum2 += e * e;
      r.max = std::max(r.max, std::abs(e));
      ++n;
    }
    if (f.done() && std::hypot(s.u, s.v) < 1e-3) {
      r.done = true;
      r.t_end = k * dt;
      r.final_speed = std::hypot(s.u, s.v);
      r.final_position = {x, y};
      break;
    }
    model.step(step.command, dt);
  }
  r.rms = n ? std::sqrt(sum2 / n) : 1e9;
  return r;
}

TEST(ModelLoop, ThesisFieldPatternWithNoisyPose) {
  TillingSpec spec;  // 6 passes of 8 m, 1.5 m apart, from (1, 1): the 10 m x 10 m field of 7.1
  const LoopResult r = run_loop(spec, 0.02, 0.5 * M_PI / 180.0);
  std::cout << "[ figures  ] model loop, 6 x 8 m: cross-track RMS " << r.rms << " m, max " << r.max
            << " m, done at " << r.t_end << " s\n";
  ASSERT_TRUE(r.done);
  EXPECT_LT(r.rms, 0.05);
  EXPECT_LT(r.max, 0.20);
  const Segment& last = plan_tilling(spec).segments.back();
  EXPECT_LT((r.final_position - last.end()).norm(), 0.5);  // stopped at the end of the last pass
  EXPECT_LT(r.t_end, 80.0);
}

TEST(ModelLoop, RightTurnsAndNarrowerSpacing) {
  TillingSpec spec;
  spec.passes = 3;
  spec.first_turn = -1;
  spec.start_y = 9.0;
  spec.pass_spacing = 1.0;
  const LoopResult r = run_loop(spec, 0.0, 0.0);
  std::cout << "[ figures  ] model loop, right turns, 1 m spacing: cross-track RMS " << r.rms
            << " m, max " << r.max << " m\n";
  ASSERT_TRUE(r.done);
  EXPECT_LT(r.rms, 0.05);
  EXPECT_LT(r.max, 0.15);
}

}  // namespace
}  // namespace furrow::control
