// SPDX-License-Identifier: Apache-2.0
// stereo.servo_tracker in a closed loop with a simulated pan servo: the renderer takes the pan
// angle the simulated servo has reached, stereo.tag_detect finds the ball, the tracker commands
// the servo. The ball drives along a path across the field: it must stay in view; then it is
// hidden (occlusion) for several frames while it keeps moving, and the search sweep must find it
// again.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "sanitizer.hpp"
#include "station_sim.hpp"
#include "stereo/servo.hpp"
#include "stereo/servo_tracker_node.hpp"

namespace furrow::stereo::test {
namespace {

TEST(TrackerSim, FollowsMovingBallAndReacquiresAfterOcclusion) {
  FURROW_SKIP_UNDER_ASAN(
      "its time goes into rendering the simulated station views, several minutes under ASan; the "
      "tracker and renderer are covered by the smaller SimStereoStation and TrackerSim tests");
  const double kDt = 0.2;  // 5 Hz, thesis 5.6
  const Eigen::Vector2d a(1.5, 8.0), b(8.0, 1.5), c(9.0, 9.0);
  const double v = 1.2;  // m/s, faster than a power tiller
  const int leg1 = static_cast<int>((b - a).norm() / v / kDt);
  const int kOcclusion = 15;  // 3 s hidden; the sweep starts after lost_frames = 5
  const double home = std::atan2(a.y(), a.x()) - M_PI / 2 + 0.15;  // ball off-centre at start

  furrow::testing::NodeHarness<TagDetectNode> detect;
  furrow::testing::NodeHarness<ServoTrackerNode> tracker("home_pan: " + std::to_string(home));
  ASSERT_TRUE(detect.open());
  ASSERT_TRUE(tracker.open());
  ServoModel plant(ServoModelParams{}, home);  // the simulated pan servo

  auto ball_at = [&](int k) -> Eigen::Vector2d {
    if (k <= leg1) return a + (b - a) * (k / static_cast<double>(leg1));
    const double s = std::min(1.0, (k - leg1) * kDt * 0.5 / (c - b).norm());
    return b + (c - b) * s;  // slower second leg
  };
  int seen_leg1 = 0, worst_offset_leg1 = 0, reacquired_at = -1;
  double max_model_error = 0;
  const int kMax = leg1 + kOcclusion + 45;
  int k = 0;
  for (; k < kMax; ++k) {
    const Timestamp stamp = k * 200'000'000LL;
    const double pan = plant.angle();
    const Eigen::Vector2d p = ball_at(k);
    const bool hidden = k > leg1 && k <= leg1 + kOcclusion;
    msg::TagObservation tag;
    double true_u = 0;
    const sim::StationFrame f = frame_with_ball_at(p.x(), p.y(), 0.3, pan, k);
    const auto pr = station().project_right(station().ball_world(f.world_T_body), pan);
    if (pr) true_u = pr->x();
    if (!hidden) {
      detect.push(TagDetectNode::kStereo, Packet::make(stamp, render_pair(f)));
      ASSERT_TRUE(detect.run());
      tag = detect.values(TagDetectNode::kTag).back();
    }
    tracker.push(ServoTrackerNode::kTag, Packet::make(stamp, tag));
    ASSERT_TRUE(tracker.run());
    const msg::ServoCommand cmd = tracker.values(ServoTrackerNode::kServo).back();
    max_model_error = std::max(max_model_error, std::abs(cmd.applied_pan_angle - pan));
    if (k <= leg1) {
      if (tag.found) {
        ++seen_leg1;
        EXPECT_NEAR(tag.right_px.x, true_u, 3.0) << k;
      }
      if (k >= 3) worst_offset_leg1 = std::max(worst_offset_leg1, static_cast<int>(std::abs(true_u - 319.5)));
    } else if (!hidden && tag.found && reacquired_at < 0) {
      reacquired_at = k;
    }
    if (reacquired_at >= 0 && k >= reacquired_at + 10) break;
    plant.step(cmd.pan_angle, kDt);
  }
  std::printf("[ stereo ] tracker: leg 1 %d frames, tag seen in %d, worst |u - cx| %d px; "
              "reacquired %d frames after the occlusion ended (%lld sweep frames)\n",
              leg1 + 1, seen_leg1, worst_offset_leg1, reacquired_at - (leg1 + kOcclusion),
              static_cast<long long>(tracker.counters().count("sweep_frames") ? tracker.counters().at("sweep_frames") : 0));
  EXPECT_EQ(seen_leg1, leg1 + 1);        // never lost while driving
  EXPECT_LT(worst_offset_leg1, 200);     // well inside the 640 px image
  EXPECT_LT(max_model_error, 1e-3);  // the node models the plant (up to the quarter-us pulse step)
  ASSERT_GE(reacquired_at, 0) << "the sweep did not find the ball again";
  EXPECT_GT(tracker.counters().at("sweep_frames"), 0);
  // Ten frames after reacquisition the tracker has centred the ball again.
  const double pan = plant.angle();
  const auto pr = station().project_right(
      station().ball_world(frame_with_ball_at(ball_at(k).x(), ball_at(k).y(), 0.3, pan, k).world_T_body), pan);
  ASSERT_TRUE(pr);
  EXPECT_LT(std::abs(pr->x() - 319.5), 60.0);
}

}  // namespace
}  // namespace furrow::stereo::test
