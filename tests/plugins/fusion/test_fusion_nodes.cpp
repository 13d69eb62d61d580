// SPDX-License-Identifier: Apache-2.0
// fusion.ekf and fusion.gate driven through the single-node harness (no TBB, no dlopen).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "furrow/graph.hpp"
#include "furrow/messages.hpp"
#include "furrow/testing.hpp"
#include "fusion/ekf_node.hpp"
#include "fusion/fix_position_node.hpp"
#include "fusion/gate_node.hpp"
#include "fusion_sim.hpp"

namespace furrow::fusion {
namespace {

using furrow::testing::NodeHarness;

constexpr Timestamp kMs = 1'000'000;
constexpr Timestamp kOdomPeriod = 33 * kMs;  // ~30 Hz
constexpr int kFramesPerFix = 6;             // 5 Hz fixes
constexpr Timestamp kFixPeriod = kFramesPerFix * kOdomPeriod;
// Fixes fall between odometry frames (the filter splits the increment there), 1 ms after the
// frame whose true pose they measure, so the data stay consistent with the model.
constexpr Timestamp kFixOffset = 1 * kMs;

struct DriveInput {
  Timestamp stamp = 0;
  bool is_fix = false;
  msg::MotionIncrement increment;
  msg::RangeBearing fix;
};

// A drive that starts 3 m from the station (origin), in timestamp order; fixes every 200 ms
// until `fixes_until`. Every `outlier_every`-th fix (0: none) has 3 m added to its range.
std::vector<DriveInput> make_drive(Timestamp duration, Timestamp fixes_until, int outlier_every = 0,
                                   std::vector<int>* outlier_indices = nullptr) {
  test::ModelSimulator sim;
  sim.truth = Eigen::Vector3d(3.0, 1.0, 0.3);
  std::vector<DriveInput> inputs;
  int fix_index = 0;
  int frame = 0;
  for (Timestamp t = kOdomPeriod; t <= duration; t += kOdomPeriod, ++frame) {
    const Timestamp fix_stamp = t - kOdomPeriod + kFixOffset;
    if (frame > 0 && frame % kFramesPerFix == 0 && fix_stamp <= fixes_until) {
      const RangeBearingMeasurement m = sim.measure();
      DriveInput in;
      in.stamp = fix_stamp;
      in.is_fix = true;
      in.fix.valid = true;
      in.fix.range = m.range;
      in.fix.bearing = m.bearing;
      in.fix.covariance = m.covariance;
      if (outlier_every > 0 && fix_index % outlier_every == outlier_every - 1) {
        in.fix.range += 3.0;
        if (outlier_indices) outlier_indices->push_back(fix_index);
      }
      inputs.push_back(in);
      ++fix_index;
    }
    const double seconds = to_seconds(t);
    const OdometryIncrement u = sim.step(0.04, 0.01 * std::sin(0.5 * seconds));
    DriveInput in;
    in.stamp = t;
    in.increment.d_distance = u.d_distance;
    in.increment.d_theta = u.d_theta;
    in.increment.covariance = u.covariance;
    in.increment.dt = to_seconds(kOdomPeriod);
    in.increment.confidence = 1.0;
    inputs.push_back(in);
  }
  return inputs;
}

const char* kStartParams = "initial_pose: [3.0, 1.0, 0.3]\ninitial_sigma: [0.05, 0.05, 0.02]\n";

void push(NodeHarness<EkfNode>& h, const DriveInput& in) {
  if (in.is_fix) {
    h.push(EkfNode::kFix, in.stamp, in.fix);
  } else {
    h.push(EkfNode::kIncrement, in.stamp, in.increment);
  }
}

std::int64_t counter(const furrow::testing::HarnessBase& h, const std::string& name) {
  const auto& c = h.counters();
  const auto it = c.find(name);
  return it == c.end() ? 0 : it->second;
}

msg::Pose2D last_pose(const NodeHarness<EkfNode>& h) {
  const std::vector<msg::Pose2D> poses = h.values(EkfNode::kPose);
  return poses.empty() ? msg::Pose2D{} : poses.back();
}

TEST(EkfNode, InOrderInputsGiveTheLibraryResult) {
  const std::vector<DriveInput> inputs = make_drive(20 * kNanosPerSecond, 20 * kNanosPerSecond);
  NodeHarness<EkfNode> h(kStartParams);
  ASSERT_TRUE(h.open());
  for (const DriveInput& in : inputs) push(h, in);
  ASSERT_TRUE(h.run());

  LaggedEkf reference(h.get().filter().options(), std::make_shared<ChiSquareGate>(0.95));
  std::vector<Eigen::Vector3d> expected;
  for (const DriveInput& in : inputs) {
    if (in.is_fix) {
      reference.add_measurement(in.stamp,
                                to_measurement(in.fix, StationPose{}, /*from_message=*/false));
    } else {
      expected.push_back(reference.add_increment(in.stamp, to_increment(in.increment)).state.mean);
    }
  }
  const std::vector<msg::Pose2D> poses = h.values(EkfNode::kPose);
  ASSERT_EQ(poses.size(), expected.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    ASSERT_EQ(poses[i].x, expected[i](0)) << i;
    ASSERT_EQ(poses[i].y, expected[i](1)) << i;
    ASSERT_EQ(poses[i].theta, expected[i](2)) << i;
  }
  EXPECT_EQ(h.outputs(EkfNode::kPose).back().stamp(), inputs.back().stamp);
  const auto fixes =
      std::count_if(inputs.begin(), inputs.end(), [](const DriveInput& in) { return in.is_fix; });
  EXPECT_EQ(counter(h, "accepted_fixes") + counter(h, "gate_rejected"), fixes);
  EXPECT_GT(counter(h, "accepted_fixes"), fixes * 85 / 100);
  // Data drawn from the filter's own model: the mean NIS is near its expectation, 2 (dof).
  double nis_sum = 0.0;
  for (const msg::Scalar& v : h.values(EkfNode::kNis)) nis_sum += v.value;
  const double nis_mean = nis_sum / static_cast<double>(fixes);
  std::printf("mean NIS over %d fixes: %.3f\n", static_cast<int>(fixes), nis_mean);
  EXPECT_GT(nis_mean, 1.0);
  EXPECT_LT(nis_mean, 3.5);
  EXPECT_EQ(static_cast<std::int64_t>(h.values(EkfNode::kNis).size()), fixes);
  EXPECT_FALSE(last_pose(h).degraded);
  EXPECT_FALSE(h.values(EkfNode::kDiagnostics).empty());
}

TEST(EkfNode, FixDelayedOneSecondGivesTheSameFinalPose) {
  const std::vector<DriveInput> inputs = make_drive(20 * kNanosPerSecond, 20 * kNanosPerSecond);
  NodeHarness<EkfNode> in_order(kStartParams);
  ASSERT_TRUE(in_order.open());
  for (const DriveInput& in : inputs) push(in_order, in);
  ASSERT_TRUE(in_order.run());

  // The fix at ~10 s reaches the node after every increment up to 11 s.
  std::size_t late = 0;
  while (!(inputs[late].is_fix && inputs[late].stamp > 10 * kNanosPerSecond)) ++late;
  const Timestamp arrival = inputs[late].stamp + kNanosPerSecond;
  NodeHarness<EkfNode> delayed(kStartParams);
  ASSERT_TRUE(delayed.open());
  std::size_t i = 0;
  for (; inputs[i].stamp <= arrival; ++i) {
    if (i != late) push(delayed, inputs[i]);
  }
  ASSERT_TRUE(delayed.run());
  const msg::Pose2D before = last_pose(delayed);
  push(delayed, inputs[late]);
  ASSERT_TRUE(delayed.run());
  for (; i < inputs.size(); ++i) push(delayed, inputs[i]);
  ASSERT_TRUE(delayed.run());

  EXPECT_EQ(counter(delayed, "delayed_fixes"), 1);
  EXPECT_EQ(counter(delayed, "too_old"), 0);
  EXPECT_EQ(counter(delayed, "accepted_fixes"), counter(in_order, "accepted_fixes"));
  const msg::Pose2D a = last_pose(in_order);
  const msg::Pose2D b = last_pose(delayed);
  EXPECT_NEAR(a.x, b.x, 1e-9);
  EXPECT_NEAR(a.y, b.y, 1e-9);
  EXPECT_NEAR(a.theta, b.theta, 1e-9);
  EXPECT_LT((a.covariance - b.covariance).cwiseAbs().maxCoeff(), 1e-9);
  // The late fix did move the estimate (otherwise this test proves nothing).
  const EkfState& s = delayed.get().filter().state();
  EXPECT_TRUE(s.mean.allFinite());
  EXPECT_NE(before.x, a.x);
}

TEST(EkfNode, FixOlderThanTheHistoryIsRejectedAndCounted) {
  const std::vector<DriveInput> inputs = make_drive(10 * kNanosPerSecond, 10 * kNanosPerSecond);
  NodeHarness<EkfNode> h(std::string(kStartParams) + "history_window: 2.0\n");
  ASSERT_TRUE(h.open());
  std::size_t fix = 0;
  while (!(inputs[fix].is_fix && inputs[fix].stamp > 4 * kNanosPerSecond)) ++fix;
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    if (i != fix && inputs[i].stamp <= inputs[fix].stamp + 3 * kNanosPerSecond) push(h, inputs[i]);
  }
  ASSERT_TRUE(h.run());
  const EkfState before = h.get().filter().state();
  push(h, inputs[fix]);
  ASSERT_TRUE(h.run());
  EXPECT_EQ(counter(h, "too_old"), 1);
  EXPECT_EQ(h.get().filter().state().mean, before.mean);
  EXPECT_EQ(h.get().filter().state().covariance, before.covariance);
}

TEST(EkfNode, ChiSquareGateRejectsOutliersAndCounts) {
  std::vector<int> outliers;
  const std::vector<DriveInput> inputs =
      make_drive(30 * kNanosPerSecond, 30 * kNanosPerSecond, 10, &outliers);
  ASSERT_GE(outliers.size(), 10u);
  NodeHarness<EkfNode> h(std::string(kStartParams) + "gate: chi_square\ngate_probability: 0.95\n");
  ASSERT_TRUE(h.open());
  for (const DriveInput& in : inputs) push(h, in);
  ASSERT_TRUE(h.run());

  const std::vector<msg::Scalar> nis = h.values(EkfNode::kNis);
  for (int k : outliers) EXPECT_GT(nis.at(k).value, 5.991) << "outlier " << k << " passed";
  EXPECT_GE(counter(h, "gate_rejected"), static_cast<std::int64_t>(outliers.size()));
  // A few good fixes fall outside the 95 % gate too, but not many.
  EXPECT_LE(counter(h, "gate_rejected"), static_cast<std::int64_t>(outliers.size()) + 15);

  // The same drive with the gate switched off by parameter: every fix is used.
  NodeHarness<EkfNode> open(std::string(kStartParams) + "gate: none\n");
  ASSERT_TRUE(open.open());
  for (const DriveInput& in : inputs) push(open, in);
  ASSERT_TRUE(open.run());
  EXPECT_EQ(counter(open, "gate_rejected"), 0);
  EXPECT_EQ(counter(open, "accepted_fixes"), static_cast<std::int64_t>(nis.size()));
  EXPECT_EQ(open.get().filter().ekf().gate().name(), "none");
}

TEST(EkfNode, NaNCovarianceFixIsRejectedCountedAndLeavesTheState) {
  const std::vector<DriveInput> inputs = make_drive(3 * kNanosPerSecond, 3 * kNanosPerSecond);
  NodeHarness<EkfNode> h(kStartParams);
  ASSERT_TRUE(h.open());
  for (const DriveInput& in : inputs) push(h, in);
  ASSERT_TRUE(h.run());
  const EkfState before = h.get().filter().state();
  const std::size_t nis_before = h.outputs(EkfNode::kNis).size();

  msg::RangeBearing bad;
  bad.valid = true;
  bad.range = 3.5;
  bad.bearing = 0.4;
  bad.covariance << std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0, 1e-4;
  const Timestamp t = inputs.back().stamp + kMs;
  h.push(EkfNode::kFix, t, bad);
  msg::RangeBearing nan_range = bad;
  nan_range.covariance = Eigen::Vector2d(0.01, 1e-4).asDiagonal();
  nan_range.range = std::numeric_limits<double>::quiet_NaN();
  h.push(EkfNode::kFix, t + kMs, nan_range);
  msg::RangeBearing negative = nan_range;
  negative.range = -1.0;
  h.push(EkfNode::kFix, t + 2 * kMs, negative);
  ASSERT_TRUE(h.run());

  EXPECT_EQ(counter(h, "bad_measurement"), 3);
  EXPECT_EQ(h.get().filter().state().mean, before.mean);
  EXPECT_EQ(h.get().filter().state().covariance, before.covariance);
  EXPECT_EQ(h.outputs(EkfNode::kNis).size(), nis_before);  // no NaN NIS published
  for (const msg::Diagnostics& d : h.values(EkfNode::kDiagnostics)) {
    for (const auto& [key, value] : d.values) EXPECT_TRUE(std::isfinite(value)) << key;
  }
  // The next increment still gives a finite pose.
  msg::MotionIncrement inc;
  inc.d_distance = 0.04;
  h.push(EkfNode::kIncrement, t + 10 * kMs, inc);
  ASSERT_TRUE(h.run());
  const msg::Pose2D p = last_pose(h);
  EXPECT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta));
  EXPECT_TRUE(p.covariance.allFinite());
}

TEST(EkfNode, InvalidFixIsIgnoredAndCounted) {
  NodeHarness<EkfNode> h(kStartParams);
  ASSERT_TRUE(h.open());
  msg::RangeBearing not_seen;  // valid = false: the station lost the tag
  h.push(EkfNode::kFix, 10 * kMs, not_seen);
  ASSERT_TRUE(h.run());
  EXPECT_EQ(counter(h, "no_fix"), 1);
  EXPECT_TRUE(h.outputs(EkfNode::kNis).empty());
}

TEST(EkfNode, DegradedFlagAppearsWhenFixesStop) {
  // Fixes for 8 s, then 12 s of odometry alone; max_time_without_fix 5 s.
  const std::vector<DriveInput> inputs = make_drive(20 * kNanosPerSecond, 8 * kNanosPerSecond);
  NodeHarness<EkfNode> h(std::string(kStartParams) + "max_time_without_fix: 5.0\n");
  ASSERT_TRUE(h.open());
  for (const DriveInput& in : inputs) push(h, in);
  ASSERT_TRUE(h.run());
  const std::vector<Packet> poses = h.outputs(EkfNode::kPose);
  bool degraded_while_fixed = false;
  Timestamp first_degraded = -1;
  for (const Packet& p : poses) {
    const bool degraded = p.get<msg::Pose2D>().degraded;
    if (p.stamp() > kNanosPerSecond && p.stamp() < 8 * kNanosPerSecond && degraded) {
      degraded_while_fixed = true;
    }
    if (degraded && first_degraded < 0 && p.stamp() > 8 * kNanosPerSecond)
      first_degraded = p.stamp();
  }
  EXPECT_FALSE(degraded_while_fixed);
  ASSERT_GT(first_degraded, 0);
  // Degraded from the first pose more than 5 s after the last fix.
  Timestamp last_fix = 0;
  for (const DriveInput& in : inputs) {
    if (in.is_fix) last_fix = in.stamp;
  }
  EXPECT_GT(first_degraded, last_fix + 5 * kNanosPerSecond);
  EXPECT_LE(first_degraded, last_fix + 5 * kNanosPerSecond + kOdomPeriod);
  EXPECT_TRUE(last_pose(h).degraded);
  const msg::Diagnostics d = h.values(EkfNode::kDiagnostics).back();
  EXPECT_EQ(d.level, msg::Diagnostics::Level::kWarn);
  EXPECT_EQ(static_cast<std::uint32_t>(d.values.at("degraded_reasons")) & kDegradedNoFix,
            static_cast<std::uint32_t>(kDegradedNoFix));
  EXPECT_GT(d.values.at("seconds_since_fix"), 5.0);
  EXPECT_GT(counter(h, "degraded_poses"), 0);
}

TEST(EkfNode, FirstFixInitializationOutputsNoPoseBeforeIt) {
  const std::vector<DriveInput> inputs = make_drive(3 * kNanosPerSecond, 3 * kNanosPerSecond);
  NodeHarness<EkfNode> h(
      "init: first_fix\ninitial_pose: [0, 0, 0.3]\ninitial_heading_sigma: 0.1\n");
  ASSERT_TRUE(h.open());
  for (const DriveInput& in : inputs) push(h, in);
  ASSERT_TRUE(h.run());
  EXPECT_EQ(counter(h, "initialized_from_fix"), 1);
  EXPECT_GT(counter(h, "not_initialized"), 0);
  const std::vector<Packet> poses = h.outputs(EkfNode::kPose);
  ASSERT_FALSE(poses.empty());
  EXPECT_GT(poses.front().stamp(), kFixPeriod);
  const msg::Pose2D p = poses.back().get<msg::Pose2D>();
  EXPECT_TRUE(std::isfinite(p.x) && std::isfinite(p.y));
}

TEST(EkfNode, BadParametersAreReported) {
  EXPECT_THROW(NodeHarness<EkfNode>("gate: sometimes\n"), GraphError);
  EXPECT_THROW(NodeHarness<EkfNode>("initial_pose: [1, 2]\n"), GraphError);
  EXPECT_THROW(NodeHarness<EkfNode>("k_ss: -1\n"), GraphError);
}

TEST(GateNode, ForwardsGoodFixesAndRejectsOutliers) {
  NodeHarness<GateNode> h("gate: chi_square\n");
  ASSERT_TRUE(h.open());
  msg::Pose2D pose;
  pose.x = 3.0;
  pose.y = 4.0;
  pose.covariance = Eigen::Vector3d(0.01, 0.01, 0.001).asDiagonal();
  msg::RangeBearing good;
  good.valid = true;
  good.range = 5.02;
  good.bearing = std::atan2(4.0, 3.0) + 0.005;
  good.covariance = Eigen::Vector2d(0.05 * 0.05, 0.01 * 0.01).asDiagonal();
  msg::RangeBearing outlier = good;
  outlier.range = 8.0;
  msg::RangeBearing bad = good;
  bad.covariance(0, 0) = std::numeric_limits<double>::quiet_NaN();

  h.push(GateNode::kFixIn, 5 * kMs, good);  // before any prediction: passed through
  ASSERT_TRUE(h.run());
  h.push(GateNode::kPrediction, 10 * kMs, pose);
  h.push(GateNode::kFixIn, 20 * kMs, good);
  h.push(GateNode::kFixIn, 30 * kMs, outlier);
  h.push(GateNode::kFixIn, 40 * kMs, bad);
  ASSERT_TRUE(h.run());

  EXPECT_EQ(counter(h, "no_prediction"), 1);
  EXPECT_EQ(counter(h, "accepted"), 1);
  EXPECT_EQ(counter(h, "gate_rejected"), 1);
  EXPECT_EQ(counter(h, "bad_measurement"), 1);
  const std::vector<Packet> passed = h.outputs(GateNode::kFixOut);
  ASSERT_EQ(passed.size(), 2u);
  EXPECT_EQ(passed[1].stamp(), 20 * kMs);
  EXPECT_EQ(h.outputs(GateNode::kRejected).size(), 2u);
  const std::vector<msg::Scalar> nis = h.values(GateNode::kNis);
  ASSERT_EQ(nis.size(), 2u);
  EXPECT_LT(nis[0].value, 5.991);
  EXPECT_GT(nis[1].value, 5.991);
}

TEST(GateNode, JudgeFixMatchesTheFilterNis) {
  // The node's NIS is the filter's eq. 6.10 for the same prior.
  EkfOptions o;
  o.initial_pose = Eigen::Vector3d(4.0, -2.0, 0.5);
  o.initial_covariance = Eigen::Vector3d(0.04, 0.02, 0.01).asDiagonal();
  Ekf ekf(o, std::make_shared<NoGate>());
  RangeBearingMeasurement z;
  z.range = 4.6;
  z.bearing = -0.41;
  z.covariance = Eigen::Vector2d(0.01, 1e-4).asDiagonal();
  const GateDecision d = judge_fix(z, ekf.state().mean, ekf.state().covariance, NoGate(), 1e-3);
  const UpdateResult r = ekf.update(z);
  ASSERT_TRUE(d.judged);
  EXPECT_NEAR(d.nis, r.nis, 1e-12);
}

TEST(FixPositionNode, InvertsTheFixAndDropsBadOnes) {
  NodeHarness<FixPositionNode> h("station_x: 1.0\nstation_y: -2.0\n");
  ASSERT_TRUE(h.open());
  msg::RangeBearing fix;
  fix.valid = true;
  fix.range = 5.0;
  fix.bearing = std::atan2(4.0, 3.0);
  fix.covariance = Eigen::Vector2d(0.01, 1e-4).asDiagonal();
  h.push(FixPositionNode::kFix, 10 * kMs, fix);
  msg::RangeBearing nan_fix = fix;
  nan_fix.bearing = std::numeric_limits<double>::quiet_NaN();
  h.push(FixPositionNode::kFix, 20 * kMs, nan_fix);
  h.push(FixPositionNode::kFix, 30 * kMs, msg::RangeBearing{});
  ASSERT_TRUE(h.run());
  const std::vector<msg::Pose2D> poses = h.values(FixPositionNode::kPose);
  ASSERT_EQ(poses.size(), 1u);
  EXPECT_NEAR(poses[0].x, 4.0, 1e-12);
  EXPECT_NEAR(poses[0].y, 2.0, 1e-12);
  // Range variance along the line of sight, bearing variance r^2 sigma_b^2 across it.
  const Eigen::Vector2d los(0.6, 0.8), across(-0.8, 0.6);
  const Eigen::Matrix2d p = poses[0].covariance.topLeftCorner<2, 2>();
  EXPECT_NEAR(los.dot(p * los), 0.01, 1e-12);
  EXPECT_NEAR(across.dot(p * across), 25.0 * 1e-4, 1e-12);
  EXPECT_EQ(counter(h, "bad_measurement"), 1);
  EXPECT_EQ(counter(h, "no_fix"), 1);
}

TEST(EkfNode, StartInputSetsTheInitialPose) {
  NodeHarness<EkfNode> h("initial_sigma: [0.01, 0.01, 0.01]\n");
  ASSERT_TRUE(h.open());
  msg::MotionIncrement still;  // first frame: no flow yet, no information
  h.push(EkfNode::kIncrement, 0, still);
  msg::Pose2D start;
  start.x = 2.0;
  start.y = 3.0;
  start.theta = M_PI / 2;
  h.push(EkfNode::kStart, 0, start);  // same stamp as the first increment: applied before it
  msg::MotionIncrement forward;
  forward.d_distance = 0.5;
  forward.confidence = 1.0;
  h.push(EkfNode::kIncrement, 33 * kMs, forward);
  msg::Pose2D later = start;
  later.x = 100.0;
  h.push(EkfNode::kStart, 66 * kMs, later);  // after motion: ignored
  ASSERT_TRUE(h.run());
  EXPECT_EQ(counter(h, "started_from_input"), 1);
  const std::vector<msg::Pose2D> poses = h.values(EkfNode::kPose);
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[0].x, 2.0);  // the very first pose is already the start pose
  EXPECT_EQ(poses[0].y, 3.0);
  const msg::Pose2D p = last_pose(h);
  EXPECT_NEAR(p.x, 2.0, 1e-12);
  EXPECT_NEAR(p.y, 3.5, 1e-12);
  EXPECT_NEAR(p.theta, M_PI / 2, 1e-12);
}

TEST(EkfNode, IncrementsWithoutInformationWidenTheCovariance) {
  const auto run = [](bool blind) {
    NodeHarness<EkfNode> h("blind_speed: 1.0\nblind_yaw_rate: 0.5\n");
    EXPECT_TRUE(h.open());
    for (int k = 0; k <= 30; ++k) {
      msg::MotionIncrement inc;
      if (!blind) inc.confidence = 1.0;  // a real "standing still" measurement
      h.push(EkfNode::kIncrement, k * kOdomPeriod, inc);
    }
    EXPECT_TRUE(h.run());
    EXPECT_EQ(counter(h, "blind_increments"), blind ? 30 : 0);
    return last_pose(h);
  };
  const msg::Pose2D still = run(false);
  const msg::Pose2D lost = run(true);
  EXPECT_EQ(lost.x, 0.0);
  EXPECT_EQ(lost.theta, 0.0);
  // ~1 s lost at 1 m/s: the along-track variance grew by about 30 (33 ms)^2 per axis.
  EXPECT_GT(lost.covariance(0, 0), still.covariance(0, 0) + 0.02);
  EXPECT_GT(lost.covariance(2, 2), still.covariance(2, 2) + 0.005);
}


// Issue 17: a fix stamped after the latest increment is applied first to the latest state (zero
// motion) and then again at its exact time once the covering increment arrives; the state uses
// the exact-time update, so the NIS, the counters and the consistency monitor must report that
// one, not the provisional zero-motion one. The vehicle drives at 1 m/s: the provisional
// prediction is 9.5 cm behind the truth (NIS ~45, gated) while the exact one sees the truth.
constexpr const char* kAheadParams =
    "initial_pose: [5.0, 0.0, 0.0]\ninitial_sigma: [0.01, 0.01, 0.001]\n"
    "k_ss: 1e-6\nk_stheta: 1e-6\nk_thetatheta: 1e-6\n";

// 1 m/s along +x from (5, 0): increments at 100 and 200 ms, and between them a fix at 195 ms of
// range `range` (bearing 0), pushed in stamp order (the fix ahead of the odometry).
std::pair<msg::MotionIncrement, msg::RangeBearing> push_fix_ahead(NodeHarness<EkfNode>& h,
                                                                  double range) {
  msg::MotionIncrement inc;
  inc.d_distance = 0.1;
  inc.covariance = Eigen::Vector2d(1e-8, 1e-8).asDiagonal();
  inc.dt = 0.1;
  inc.confidence = 1.0;
  msg::RangeBearing fix;
  fix.valid = true;
  fix.range = range;
  fix.bearing = 0.0;
  fix.covariance = Eigen::Vector2d(0.01 * 0.01, 1e-3 * 1e-3).asDiagonal();
  h.push(EkfNode::kIncrement, 100 * kMs, inc);
  h.push(EkfNode::kFix, 195 * kMs, fix);
  h.push(EkfNode::kIncrement, 200 * kMs, inc);
  return {inc, fix};
}

TEST(EkfNode, FixAheadOfTheOdometryReportsTheUpdateTheStateUsed) {
  NodeHarness<EkfNode> h(kAheadParams);
  ASSERT_TRUE(h.open());
  const auto [inc, fix] = push_fix_ahead(h, 5.195);  // the truth at 195 ms
  ASSERT_TRUE(h.run());

  // The exact-time update: the increment 100..200 ms split at 195 ms.
  Ekf ekf(h.get().filter().options().ekf);
  ekf.reset(Eigen::Vector3d(5.0, 0.0, 0.0), Eigen::Vector3d(1e-4, 1e-4, 1e-6).asDiagonal());
  ASSERT_EQ(ekf.predict(to_increment(inc)), Status::kOk);
  ASSERT_EQ(ekf.predict(scale_increment(to_increment(inc), 0.95)), Status::kOk);
  const UpdateResult exact = ekf.update(to_measurement(fix, StationPose{}, false));
  ASSERT_EQ(exact.status, Status::kOk);
  ASSERT_EQ(ekf.predict(scale_increment(to_increment(inc), 0.05)), Status::kOk);

  const msg::Pose2D pose = last_pose(h);
  EXPECT_NEAR(pose.x, ekf.state().mean(0), 1e-9) << "the state uses the exact-time update";
  EXPECT_EQ(counter(h, "accepted_fixes"), 1);
  EXPECT_EQ(counter(h, "gate_rejected"), 0) << "the provisional decision was reported";
  const std::vector<Packet> nis = h.outputs(EkfNode::kNis);
  ASSERT_EQ(nis.size(), 1u);
  EXPECT_EQ(nis[0].stamp(), 195 * kMs);
  EXPECT_NEAR(nis[0].get<msg::Scalar>().value, exact.nis, 1e-9)
      << "reported the provisional zero-motion NIS";
  // The consistency monitor saw the accepted fix.
  const std::vector<msg::Diagnostics> diag = h.values(EkfNode::kDiagnostics);
  ASSERT_FALSE(diag.empty());
  EXPECT_EQ(diag.back().values.at("nis_count"), 1.0);
  EXPECT_NEAR(diag.back().values.at("nis_mean"), exact.nis, 1e-9);
  EXPECT_EQ(diag.back().values.at("accepted_fixes"), 1.0);
  EXPECT_EQ(diag.back().values.at("gate_rejected"), 0.0);
}

// The mirror case: the provisional (zero-motion) prediction accepts a fix that the exact-time
// update gates. The state is not moved by it, so it must be reported gated.
TEST(EkfNode, FixAheadOfTheOdometryGatedAtItsOwnTimeIsReportedGated) {
  NodeHarness<EkfNode> h(kAheadParams);
  ASSERT_TRUE(h.open());
  push_fix_ahead(h, 5.1);  // where the vehicle was at 100 ms, not at 195 ms
  ASSERT_TRUE(h.run());
  EXPECT_NEAR(last_pose(h).x, 5.2, 1e-3) << "a gated fix does not move the state";
  EXPECT_EQ(counter(h, "gate_rejected"), 1);
  EXPECT_EQ(counter(h, "accepted_fixes"), 0);
  const std::vector<msg::Scalar> nis = h.values(EkfNode::kNis);
  ASSERT_EQ(nis.size(), 1u);
  EXPECT_GT(nis[0].value, 5.991);
}

// Issue 17: min_range applies to the measured range as well: a 0 m range (where the bearing is
// undefined) with the estimate 3 cm from the station (the probe) or 0.5 m from it (where
// the predicted range alone would pass) is skipped, not applied nor gated.
class EkfNodeZeroRange : public ::testing::TestWithParam<double> {};

TEST_P(EkfNodeZeroRange, IsSkipped) {
  const double x = GetParam();
  NodeHarness<EkfNode> h("initial_pose: [" + std::to_string(x) +
                         ", 0.0, 0.0]\ninitial_sigma: [0.05, 0.05, 0.02]\n");
  ASSERT_TRUE(h.open());
  msg::MotionIncrement inc;
  inc.dt = 0.033;
  inc.confidence = 1.0;
  inc.d_distance = 1e-4;
  inc.covariance = Eigen::Vector2d(1e-8, 1e-8).asDiagonal();
  msg::RangeBearing fix;
  fix.valid = true;
  fix.range = 0.0;
  fix.bearing = 0.0;
  fix.covariance = Eigen::Vector2d(0.05 * 0.05, 0.01 * 0.01).asDiagonal();
  h.push(EkfNode::kIncrement, 10 * kMs, inc);
  h.push(EkfNode::kFix, 20 * kMs, fix);
  h.push(EkfNode::kIncrement, 30 * kMs, inc);
  ASSERT_TRUE(h.run());
  EXPECT_EQ(counter(h, "small_range"), 1);
  EXPECT_EQ(counter(h, "accepted_fixes"), 0);
  EXPECT_TRUE(h.values(EkfNode::kNis).empty());
  EXPECT_EQ(counter(h, "gate_rejected"), 0);
  EXPECT_NEAR(last_pose(h).x, x + 2e-4, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(EstimateNearTheStation, EkfNodeZeroRange, ::testing::Values(0.03, 0.5));

TEST(GateNode, ZeroRangeNearTheStationIsSkipped) {
  RangeBearingMeasurement z;
  z.range = 0.0;
  z.covariance = Eigen::Vector2d(0.05 * 0.05, 0.01 * 0.01).asDiagonal();
  for (const double x : {0.03, 0.5}) {
    const GateDecision d = judge_fix(z, Eigen::Vector3d(x, 0.0, 0.0),
                                     Eigen::Vector3d(0.0025, 0.0025, 4e-4).asDiagonal(), NoGate(),
                                     EkfNode::Params{}.ekf.min_range);
    EXPECT_FALSE(d.judged) << x;
    EXPECT_STREQ(d.reason, "small_range") << x;  // text, not the literal's address
  }
}


}  // namespace
}  // namespace furrow::fusion
