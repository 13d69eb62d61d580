// SPDX-License-Identifier: Apache-2.0
// sim.power_tiller, sim.camera and sim.stereo_station driven through the node harness.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "furrow/testing.hpp"
#include "sim/manoeuvre.hpp"
#include "sim/nodes/camera_node.hpp"
#include "sim/nodes/power_tiller_node.hpp"
#include "sim/nodes/scene.hpp"
#include "sim/nodes/stereo_station_node.hpp"

namespace fs = std::filesystem;
namespace msg = furrow::msg;
using furrow::Status;
using furrow::testing::NodeHarness;
using namespace furrow::sim;

namespace {

fs::path write_manoeuvre(const std::string& name, const std::string& text) {
  const fs::path p =
      fs::temp_directory_path() / ("furrow_simnodes_" + std::to_string(::getpid()) + "_" + name);
  std::ofstream(p) << text;
  return p;
}

constexpr const char* kStraight =
    "segments:\n"
    "  - {duration: 10, gear: 3, throttle: 0.8, main_clutch: 1, left_clutch: 1, right_clutch: 1, "
    "brake: 0}\n";

}  // namespace

TEST(SimPowerTiller, StraightRunMatchesTheModel) {
  const fs::path m = write_manoeuvre("straight.yaml", kStraight);
  NodeHarness<PowerTillerNode> h("manoeuvre: '" + m.string() + "'\nrate_hz: 30\ny: 2.0");
  ASSERT_TRUE(h.open());
  const Status st = h.produce();
  ASSERT_TRUE(st) << st.message();
  const auto gt = h.values(PowerTillerNode::kGroundtruth);
  const auto gt_packets = h.outputs(PowerTillerNode::kGroundtruth);
  ASSERT_EQ(gt.size(), 301u);  // 0 .. 10 s inclusive at 30 Hz
  EXPECT_EQ(gt_packets.back().stamp(), 10'000'000'000LL);
  EXPECT_EQ(gt_packets[1].stamp(), 33'333'333LL);
  // The same model sampled directly (sample_states) at the last stamp.
  const PowerTillerParams params;
  const auto ref =
      sample_states(params, state_at_axle_pose(params, {0, 2, 0}),
                    load_manoeuvre_file(m.string()).manoeuvre->segments, {10'000'000'000LL});
  const PlanarPose end = axle_pose(params, ref[0]);
  EXPECT_NEAR(gt.back().x, end.x, 1e-6);
  // Steady 1.293 m/s in third gear after a 0.66 s take-off (docs/simulator.md): ~12.5 m.
  EXPECT_GT(gt.back().x, 11.5);
  EXPECT_LT(gt.back().x, 13.5);
  EXPECT_NEAR(gt.back().y, 2.0, 1e-9);
  EXPECT_NEAR(gt.back().theta, 0.0, 1e-12);
  const auto states = h.values(PowerTillerNode::kState);
  EXPECT_NEAR(states.back().v_forward, 1.293, 0.02);
  const auto act = h.values(PowerTillerNode::kActuators);
  EXPECT_EQ(act.back().gear, 3);
  EXPECT_EQ(act.back().main_clutch, 1.0);
  fs::remove(m);
}

TEST(SimPowerTiller, FollowsCommandsFromTheGraph) {
  NodeHarness<PowerTillerNode> h("duration_s: 3\nrate_hz: 10");
  ASSERT_TRUE(h.open());
  msg::ActuatorCommand go;
  go.gear = 2;
  go.throttle = 0.8;
  go.main_clutch = 1;
  go.brake = 0;
  h.push(PowerTillerNode::kCommand, 0, go);
  ASSERT_TRUE(h.run());
  ASSERT_TRUE(h.produce());
  const auto gt = h.values(PowerTillerNode::kGroundtruth);
  ASSERT_EQ(gt.size(), 31u);
  EXPECT_GT(gt.back().x, 1.0);  // it drove
  EXPECT_EQ(h.values(PowerTillerNode::kActuators).back().gear, 2);
}

TEST(SimPowerTiller, EndInputStopsTheRunAfterTheDelay) {
  // A controller's `done` (feedback edge) ends the run end_delay_s after its stamp; duration_s
  // only bounds it.
  NodeHarness<PowerTillerNode> h("duration_s: 60\nrate_hz: 10\nend_delay_s: 0.5");
  ASSERT_TRUE(h.open());
  h.push(PowerTillerNode::kEnd, furrow::from_seconds(0.0), msg::Scalar{0.0});  // not an end
  h.push(PowerTillerNode::kEnd, furrow::from_seconds(1.0), msg::Scalar{1.0});
  ASSERT_TRUE(h.run());
  ASSERT_TRUE(h.produce());
  const auto gt = h.outputs(PowerTillerNode::kGroundtruth);
  ASSERT_EQ(gt.size(), 16u);  // 0 .. 1.5 s at 10 Hz
  EXPECT_EQ(gt.back().stamp(), furrow::from_seconds(1.5));
}

TEST(SimPowerTiller, BadManoeuvreFileNamesTheFile) {
  const fs::path m = write_manoeuvre("bad.yaml", "segments:\n  - {duration: -1, gear: 3}\n");
  NodeHarness<PowerTillerNode> h("manoeuvre: '" + m.string() + "'");
  const Status st = h.open();
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find(m.string()), std::string::npos) << st.message();
  fs::remove(m);
  NodeHarness<PowerTillerNode> h2("rate_hz: 30");
  EXPECT_FALSE(h2.open());  // neither a manoeuvre nor a duration
}

namespace {
std::vector<cv::Mat> render_frames(const std::string& params, int n) {
  NodeHarness<CameraNode> h(params);
  EXPECT_TRUE(h.open());
  for (int i = 0; i < n; ++i) {
    msg::VehicleState s;
    s.x = 1.0 + 0.04 * i;
    s.y = 2.0;
    s.v_forward = 1.2;
    h.push(CameraNode::kState, furrow::from_seconds(i / 30.0), s);
  }
  EXPECT_TRUE(h.run());
  std::vector<cv::Mat> out;
  for (const auto& f : h.values(CameraNode::kImage)) out.push_back(f.image);
  return out;
}
}  // namespace

TEST(SimCamera, FramesAreDeterministicForASeed) {
  const auto a = render_frames("width: 160\nheight: 120\nseed: 5", 3);
  const auto b = render_frames("width: 160\nheight: 120\nseed: 5", 3);
  const auto c = render_frames("width: 160\nheight: 120\nseed: 6", 3);
  ASSERT_EQ(a.size(), 3u);
  ASSERT_EQ(b.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(a[i].type(), CV_8UC1);
    EXPECT_EQ(a[i].cols, 160);
    EXPECT_EQ(cv::norm(a[i], b[i], cv::NORM_INF), 0.0) << "frame " << i;
  }
  EXPECT_GT(cv::norm(a[0], c[0], cv::NORM_L1), 0.0);  // another seed, another field
  EXPECT_GT(cv::norm(a[0], a[1], cv::NORM_L1), 0.0);  // the vehicle moved
}

TEST(SimCamera, DecimatesToRateAndRejectsBadInput) {
  NodeHarness<CameraNode> h("width: 64\nheight: 48\nrate_hz: 10");
  ASSERT_TRUE(h.open());
  for (int i = 0; i < 9; ++i)
    h.push(CameraNode::kPose, furrow::from_seconds(i / 30.0), msg::Pose2D{});
  ASSERT_TRUE(h.run());
  EXPECT_EQ(h.values(CameraNode::kImage).size(), 3u);  // 0, 0.1, 0.2 s
  msg::Pose2D bad;
  bad.x = std::nan("");
  h.push(CameraNode::kPose, furrow::from_seconds(1.0), bad);
  EXPECT_FALSE(h.run());

  NodeHarness<CameraNode> h2("texture: /nonexistent/grass.png");
  const Status st = h2.open();
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("/nonexistent/grass.png"), std::string::npos) << st.message();
}

TEST(SimStereoStation, TracksTheBallWithLag) {
  NodeHarness<StereoStationNode> h(
      "width: 320\nheight: 240\nfocal_px: 350\nrate_hz: 5\nlag_s: 0.2");
  ASSERT_TRUE(h.open());
  // Driving along x at 1 m/s, 6 m from the station.
  for (int i = 0; i <= 12; ++i) {
    msg::Pose2D p;
    p.x = 3.0 + i / 30.0;
    p.y = 6.0;
    h.push(StereoStationNode::kGroundtruth, furrow::from_seconds(i / 30.0), p);
  }
  ASSERT_TRUE(h.run());
  const auto pairs = h.values(StereoStationNode::kStereo);
  const auto servo = h.values(StereoStationNode::kServoOut);
  ASSERT_EQ(pairs.size(), 3u);  // 0, 0.2, 0.4 s
  ASSERT_EQ(servo.size(), 3u);
  EXPECT_EQ(pairs[0].left.image.type(), CV_8UC3);
  EXPECT_EQ(pairs[0].left.image.cols, 320);
  // At 0.4 s the rig points where the tractor was at 0.2 s.
  EXPECT_NEAR(servo[2].applied_pan_angle, pan_towards(3.0 + 0.2, 6.0), 1e-9);
  EXPECT_NEAR(servo[2].pan_angle, pan_towards(3.0 + 0.4, 6.0), 1e-9);
  // The ball stays near the image centre column (a lag of 0.2 m at 6.7 m is ~10 px).
  StationParams sp;
  sp.width = 320;
  sp.height = 240;
  sp.focal_px = 350;
  StereoStation station(sp);
  const auto ball = station.ball_world(world_T_body_from_planar(3.4, 6.0, 0.0));
  const auto px = station.project_left(ball, servo[2].applied_pan_angle);
  ASSERT_TRUE(px);
  EXPECT_NEAR(px->x(), 160, 40);
}
