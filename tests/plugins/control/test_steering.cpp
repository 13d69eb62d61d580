// SPDX-License-Identifier: Apache-2.0
// The clutch-and-brake steering law (plugins/control/follower.hpp) on synthetic poses: near
// straight, lateral offset, hysteresis and minimum on/off times (no chatter), overshoot, brake on
// large errors, the headland pivot sequence, the end-of-pattern stop and degraded poses.
#include <gtest/gtest.h>

#include <cmath>

#include "control/follower.hpp"

namespace furrow::control {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kDt = 1.0 / 30.0;

Path straight_pass(double length = 10.0) { return PathBuilder(0, 0, 0).line(length, true).build(); }

bool driving_straight(const Command& c) {
  return c.main_clutch == 1.0 && c.left_clutch == 1.0 && c.right_clutch == 1.0 && c.brake == 0.0 &&
         c.gear == 3 && c.throttle == 0.8;
}

TEST(Steering, NearStraightKeepsBothClutchesEngaged) {
  PathFollower f(straight_pass(), FollowerParams{});
  int switches = 0;
  for (int k = 0; k < 60; ++k) {
    // 5 mm left of the pass, heading 0.1 deg off: alpha ~ -0.4 deg, inside the 1.5 deg band.
    const FollowerStep s = f.update(k * kDt, 0.5 + 0.04 * k, 0.005, 0.1 * kDeg, false);
    EXPECT_TRUE(driving_straight(s.command)) << "step " << k;
    EXPECT_EQ(s.mode, FollowerMode::kTrack);
    EXPECT_TRUE(s.on_pass);
    EXPECT_NEAR(s.cross_track_m, 0.005, 1e-12);
    switches += s.turning != 0;
  }
  EXPECT_EQ(switches, 0);
}

TEST(Steering, TurnsTowardsThePassByReleasingThatSidesClutch) {
  // Thesis 3.1: right of the pass -> turn left -> left clutch out (the right wheel drives).
  PathFollower right_of(straight_pass(), FollowerParams{});
  const Command l = right_of.update(0, 1.0, -0.2, 0, false).command;
  EXPECT_EQ(l.left_clutch, 0.0);
  EXPECT_EQ(l.right_clutch, 1.0);
  EXPECT_EQ(l.brake, 0.0);  // alpha = 11 deg: a gentle turn, no brake
  EXPECT_EQ(l.main_clutch, 1.0);
  PathFollower left_of(straight_pass(), FollowerParams{});
  const FollowerStep r = left_of.update(0, 1.0, 0.2, 0, false);
  EXPECT_EQ(r.command.right_clutch, 0.0);
  EXPECT_EQ(r.command.left_clutch, 1.0);
  EXPECT_EQ(r.turning, -1);
  EXPECT_NEAR(r.heading_error_rad, -std::atan(0.2 / 1.0), 1e-9);  // pure pursuit, lookahead 1 m
}

// rate_window up to the node's maximum (5 s) is honoured at the camera rate and up to
// kMaxPoseRateHz: the speed is the distance over the whole window, not over the last 64 poses (the
// former fixed ring: ~2 s at 30 Hz, which gave 0.25 m/s here).
TEST(Steering, RateWindowSpansTheWholeWindow) {
  for (const double rate : {30.0, 100.0, PathFollower::kMaxPoseRateHz}) {
    FollowerParams p;
    p.rate_window_s = 5.0;
    PathFollower f(straight_pass(100.0), p);
    // 1 m/s for 4 s, then 0.25 m/s; at 8 s the window [3, 8] s holds 1 m + 1 m.
    const int n = static_cast<int>(std::lround(8.0 * rate));
    for (int k = 0; k <= n; ++k) {
      const double t = k / rate;
      const double x = 0.5 + (t < 4.0 ? t : 4.0 + 0.25 * (t - 4.0));
      f.update(t, x, 0.0, 0.0, false);
    }
    EXPECT_NEAR(f.speed(), 2.0 / 5.0, 0.005) << rate << " poses/s";
    EXPECT_EQ(f.yaw_rate(), 0.0);
  }
  // The default window (0.2 s) is unchanged: only the last 0.25 m/s poses.
  PathFollower f(straight_pass(100.0), FollowerParams{});
  for (int k = 0; k <= 240; ++k) {
    const double t = k * kDt;
    f.update(t, 0.5 + (t < 4.0 ? t : 4.0 + 0.25 * (t - 4.0)), 0.0, 0.0, false);
  }
  EXPECT_NEAR(f.speed(), 0.25, 1e-9);
}

TEST(Steering, HysteresisAndMinimumTimesPreventChatter) {
  FollowerParams p;  // on 1.5 deg, off 0.3 deg, min on 0.1 s, min off 0.1 s
  PathFollower f(straight_pass(), p);
  // On the pass line alpha = -heading.
  EXPECT_EQ(f.update(0.000, 1.00, 0, -2.0 * kDeg, false).turning, 1);   // starts
  EXPECT_EQ(f.update(0.033, 1.04, 0, -1.0 * kDeg, false).turning, 1);   // inside the band: holds
  EXPECT_EQ(f.update(0.066, 1.08, 0, -0.1 * kDeg, false).turning, 1);   // below off, < min on
  EXPECT_EQ(f.update(0.120, 1.12, 0, -0.1 * kDeg, false).turning, 0);   // below off, >= min on
  EXPECT_EQ(f.update(0.150, 1.16, 0, +2.0 * kDeg, false).turning, 0);   // < min off since release
  EXPECT_EQ(f.update(0.230, 1.20, 0, +2.0 * kDeg, false).turning, -1);  // now the other way

  // A heading error dithering +-1 deg at the pose rate (estimator noise) never switches.
  PathFollower g(straight_pass(20), p);
  int changes = 0, last = 0;
  for (int k = 0; k < 300; ++k) {
    const double noise = (k % 2 == 0 ? 1.0 : -1.0) * kDeg;
    const FollowerStep s = g.update(k * kDt, 0.04 * k, 0, noise, false);
    changes += s.turning != last;
    last = s.turning;
  }
  EXPECT_EQ(changes, 0);
  // A noise of +-2 deg (beyond turn_on) switches at most every min_on + min_off.
  PathFollower h(straight_pass(20), p);
  changes = 0;
  last = 0;
  for (int k = 0; k < 300; ++k) {
    const double noise = (k % 2 == 0 ? 2.0 : -2.0) * kDeg;
    const FollowerStep s = h.update(k * kDt, 0.04 * k, 0, noise, false);
    changes += s.turning != last;
    last = s.turning;
  }
  EXPECT_LE(changes, 300 * kDt / (p.min_on_s + p.min_off_s) * 2 + 1);
}

TEST(Steering, OvershootReversesTheTurn) {
  PathFollower f(straight_pass(), FollowerParams{});
  // Correcting a right offset: turning left.
  EXPECT_EQ(f.update(0.0, 1.0, -0.2, 0.0, false).turning, 1);
  // Overshot: now 10 cm left of the pass and still heading 5 deg left -> alpha ~ -10.7 deg.
  const FollowerStep s = f.update(0.5, 3.0, 0.1, 5.0 * kDeg, false);
  EXPECT_EQ(s.turning, 0);  // the left turn ends first
  EXPECT_EQ(f.update(0.55, 3.1, 0.1, 5.0 * kDeg, false).turning, 0);  // min off
  const FollowerStep r = f.update(0.65, 3.2, 0.1, 5.0 * kDeg, false);
  EXPECT_EQ(r.turning, -1);
  EXPECT_EQ(r.command.right_clutch, 0.0);
}

TEST(Steering, LargeHeadingErrorBrakesTheReleasedWheel) {
  PathFollower f(straight_pass(), FollowerParams{});
  const Command c = f.update(0, 1, 0, -40 * kDeg, false).command;  // alpha +40 deg > 25
  EXPECT_EQ(c.left_clutch, 0.0);
  EXPECT_EQ(c.brake, 1.0);
  EXPECT_EQ(f.update(0.05, 1.05, 0, -20 * kDeg, false).command.brake, 1.0);  // brake hysteresis
  const Command d = f.update(0.1, 1.1, 0, -10 * kDeg, false).command;        // below 12.5 deg
  EXPECT_EQ(d.brake, 0.0);
  EXPECT_EQ(d.left_clutch, 0.0);  // still turning
}

TEST(Steering, EndOfPatternStopsAndNeverDrivesAgain) {
  PathFollower f(straight_pass(10), FollowerParams{});
  int finished = 0;
  double x = 0, stop_x = -1;
  for (int k = 0; k < 400 && stop_x < 0; ++k) {
    x = 1.3 * k * kDt;
    const FollowerStep s = f.update(k * kDt, x, 0, 0, false);
    if (s.finished_now) {
      ++finished;
      stop_x = x;
      EXPECT_TRUE(s.command == Command::safe());
      EXPECT_EQ(s.mode, FollowerMode::kDone);
      EXPECT_EQ(s.segment, 1);
    }
  }
  ASSERT_EQ(finished, 1);
  // Stops its braking distance (v a + v^2 / 2 a_brake = 0.28 m) before the end.
  EXPECT_NEAR(stop_x, 10.0 - (1.3 * 0.05 + 1.3 * 1.3 / 8.0), 0.05);
  EXPECT_TRUE(f.done());
  // Whatever comes next (back at the start, far off, degraded): safe, never finished again.
  for (int k = 0; k < 30; ++k) {
    const FollowerStep s = f.update(20 + k * kDt, k % 2 ? 0.0 : 5.0, 3.0, 1.0, k % 3 == 0);
    EXPECT_TRUE(s.command == Command::safe());
    EXPECT_FALSE(s.finished_now);
    EXPECT_EQ(s.mode, FollowerMode::kDone);
  }
}

TEST(Steering, DegradedPoseGivesSafeAndFreezesProgress) {
  PathFollower f(straight_pass(10), FollowerParams{});
  EXPECT_TRUE(driving_straight(f.update(0.0, 1.0, 0, 0, false).command));
  // Degraded, even far past the end of the path: safe, still on segment 0, not done.
  for (int k = 1; k <= 10; ++k) {
    const FollowerStep s = f.update(k * kDt, 50.0, 0, 0, true);
    EXPECT_TRUE(s.command == Command::safe());
    EXPECT_EQ(s.mode, FollowerMode::kDegraded);
    EXPECT_EQ(s.segment, 0);
  }
  EXPECT_FALSE(f.done());
  // Non-finite is treated as degraded.
  EXPECT_TRUE(f.update(0.5, std::nan(""), 0, 0, false).command == Command::safe());
  // A good pose again: drives on from where it is.
  const FollowerStep s = f.update(0.6, 1.1, 0, 0, false);
  EXPECT_TRUE(driving_straight(s.command));
  EXPECT_EQ(s.segment, 0);
}

TEST(Steering, HeadlandPivotStopsTurnsAboutTheBrakedWheelAndStopsAgain) {
  TillingSpec spec;
  spec.start_x = 0;
  spec.start_y = 0;
  spec.passes = 2;
  FollowerParams p;
  PathFollower f(plan_tilling(spec), p);
  double t = 0, x = 0;
  FollowerStep s;
  // Drive up the first pass until the stop before the first arc.
  while (t < 20) {
    s = f.update(t, x, 0, 0, false);
    if (s.segment == 1) break;
    t += kDt;
    x += 1.3 * kDt;
  }
  ASSERT_EQ(s.segment, 1);
  EXPECT_EQ(s.mode, FollowerMode::kStop);
  EXPECT_EQ(s.command.main_clutch, 0.0);
  EXPECT_EQ(s.command.brake, 1.0);
  EXPECT_GT(x, 8.0 - 0.5);  // the stopping distance ahead of the arc
  // Standing still: after pivot_stop the pivot starts, left (inner) clutch out and braked.
  while (s.mode == FollowerMode::kStop) {
    t += kDt;
    s = f.update(t, x, 0, 0, false);
  }
  EXPECT_EQ(s.mode, FollowerMode::kPivot);
  EXPECT_EQ(s.command.left_clutch, 0.0);
  EXPECT_EQ(s.command.right_clutch, 1.0);
  EXPECT_EQ(s.command.brake, 1.0);
  EXPECT_EQ(s.command.main_clutch, 1.0);
  EXPECT_GE(t, p.pivot_stop_s);
  // Pivot at 2 rad/s about the left wheel, until the follower stops driving (anticipation).
  const double wx = x, wy = 0.3;  // the braked left wheel
  double th = 0;
  while (s.mode == FollowerMode::kPivot && th < M_PI) {
    t += kDt;
    th += 2.0 * kDt;
    s = f.update(t, wx + 0.3 * std::sin(th), wy - 0.3 * std::cos(th), th, false);
  }
  EXPECT_EQ(s.mode, FollowerMode::kStop);
  EXPECT_NEAR(th, M_PI / 2 - 2.0 * p.pivot_anticipation_s, 3 * 2.0 * kDt);
  // At rest again: on to the straight between the pivots.
  const double hx = wx + 0.3 * std::sin(th), hy = wy - 0.3 * std::cos(th);
  for (int k = 0; k < 60 && s.segment == 1; ++k) {
    t += kDt;
    s = f.update(t, hx, hy, th, false);
  }
  EXPECT_EQ(s.segment, 2);
  EXPECT_EQ(s.mode, FollowerMode::kTrack);
  EXPECT_FALSE(s.on_pass);
  EXPECT_EQ(s.command.main_clutch, 1.0);
}

}  // namespace
}  // namespace furrow::control
