// SPDX-License-Identifier: Apache-2.0
// The whole system in a closed loop (issue #9): graphs/closed_loop_sim.yaml at a smaller size
// (3 passes of 8 m, 1.5 m apart; the stereo station at 2.5 Hz instead of 5 to halve the ray-traced
// renders, the dominant cost). The power-tiller model is steered by control.path_follower from the
// EKF pose only (VO from rendered downward frames + stereo fixes from rendered station pairs);
// the cross-track error against the planned passes is measured on the model's true pose.
//
// Asserts: the graph feeds the controller the EKF pose and no estimator node reads the ground
// truth; the pattern completes; cross-track RMS on the true pose < 20 cm; the vehicle ends
// stopped near the end of the last pass. Calibration comes from scenarios/closed_loop_calib.yaml
// (`furrow sim`, cached under <build>/test_data/control/). Skips when the furrow binary or a
// plugin the graph needs is not built. About 30-40 s of CPU (27-53 s wall on the shared machine).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "control/path.hpp"
#include "furrow/eval/trajectory.hpp"
#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/registry.hpp"
#include "test_data.hpp"

namespace furrow::control {
namespace {

namespace fs = std::filesystem;

const fs::path kFurrow = fs::path(::furrow::test::binary_dir()) / "bin" / "furrow";

bool plugins_available() {
  NodeRegistry registry;
  registry.load_default_path();
  for (const char* t : {"sim.power_tiller", "sim.camera", "sim.stereo_station", "undistort",
                        "vo.klt", "vo.icr", "stereo.tag_detect", "stereo.range_bearing",
                        "fusion.ekf", "control.path_follower", "io.tum_sink", "util.csv_sink"}) {
    if (!registry.find(t)) return false;
  }
  return fs::exists(kFurrow);
}

TEST(ClosedLoopSim, ThreePassesOnTheEstimatedPose) {
  if (!plugins_available()) GTEST_SKIP() << "furrow binary or sim/vo/stereo/fusion/control plugins not built";
  const fs::path work = fs::path(::furrow::test::binary_dir()) / "test_data" / "control";
  const fs::path calib_data = work / "closed_loop_calib";
  const std::string failed = ::furrow::test::simulate_once(
      fs::path(::furrow::test::source_dir()) / "scenarios" / "closed_loop_calib.yaml", calib_data);
  ASSERT_TRUE(failed.empty()) << failed;
  const fs::path out = work / "closed_loop_out";
  fs::remove_all(out);

  GraphOptions opt;
  opt.vars["out"] = out.string();
  opt.vars["calib"] = (calib_data / "calib").string();
  opt.vars["passes"] = "3";
  opt.vars["pass_length"] = "8.0";
  opt.vars["duration"] = "90";
  opt.sets.push_back("station.rate_hz=2.5");
  NodeRegistry registry;
  registry.load_default_path();
  const GraphSpec spec = parse_graph_file(
      fs::path(::furrow::test::source_dir()) / "graphs" / "closed_loop_sim.yaml", opt);
  // Control on the estimate: the controller reads the EKF pose; no estimator reads the truth.
  bool controller_on_ekf = false;
  for (const EdgeSpec& e : spec.edges) {
    if (e.to_node == "controller" && e.to_port == "pose")
      controller_on_ekf = e.from_node == "ekf" && e.from_port == "pose";
    for (const char* est : {"controller", "ekf", "down.odometry", "stereo.range_bearing", "down.motion", "down.flow"}) {
      if (e.to_node == est) {
        EXPECT_NE(e.from_node, "tiller") << est << " reads the simulator's " << e.from_port;
      }
    }
  }
  EXPECT_TRUE(controller_on_ekf);

  const ValidatedGraph g = validate_graph(spec, registry);
  RunOptions ro;
  ro.threads = 2;
  const RunResult rr = run_graph(g, ro);
  ASSERT_TRUE(rr.status) << rr.status.message();

  // Issue 7: with the servo tracker in its loop the tag stays in view through the field pattern
  // (the station sees the ball only where the tracker has turned it).
  std::int64_t pairs = 0, not_found = 0;
  for (const NodeStats& n : rr.nodes) {
    if (n.id != "stereo.detect") continue;
    pairs = n.calls;
    const auto it = n.counters.find("not_found");
    not_found = it == n.counters.end() ? 0 : it->second;
  }
  std::cout << "[ figures  ] tag found in " << pairs - not_found << " of " << pairs
            << " station pairs\n";
  EXPECT_GT(pairs, 50);
  EXPECT_LE(not_found, pairs / 20) << "the tracker lost the tag on more than 5 % of the pairs";

  const YAML::Node truth = YAML::LoadFile((out / "cross_track_true.yaml").string());
  const YAML::Node est = YAML::LoadFile((out / "cross_track_est.yaml").string());
  const double rms_true = truth["passes_rms_m"].as<double>();
  const double max_true = truth["passes_max_m"].as<double>();
  const double rms_est = est["passes_rms_m"].as<double>();
  const double max_est = est["passes_max_m"].as<double>();
  std::cout << "[ figures  ] closed loop 3 x 8 m: cross-track on passes, true pose RMS " << rms_true
            << " m, max " << max_true << " m; estimated pose RMS " << rms_est << " m, max "
            << max_est << " m\n";
  ::testing::Test::RecordProperty("cross_track_true_rms_m", std::to_string(rms_true));
  ::testing::Test::RecordProperty("cross_track_true_max_m", std::to_string(max_true));
  ::testing::Test::RecordProperty("cross_track_est_rms_m", std::to_string(rms_est));
  ::testing::Test::RecordProperty("cross_track_est_max_m", std::to_string(max_est));
  EXPECT_TRUE(truth["completed"].as<bool>()) << "the controller did not finish the pattern";
  EXPECT_GT(truth["pass_samples"].as<int>(), 400);  // ~24 m of passes at 1.3 m/s, 30 Hz
  EXPECT_LT(rms_true, 0.20);
  EXPECT_LT(max_true, 0.50);

  // Ends stopped, near the end of the last pass: the run ends 2 s after `done`; the vehicle
  // brakes in ~0.3 s, so the last 0.5 s of ground truth must not move.
  const eval::Trajectory gt = eval::read_tum(out / "groundtruth.tum");
  ASSERT_GT(gt.size(), 30u);
  const eval::StampedPose2& last = gt.back();
  const eval::StampedPose2& before = gt[gt.size() - 16];
  EXPECT_LT(std::hypot(last.x - before.x, last.y - before.y), 0.005) << "still moving at the end";
  TillingSpec pattern;
  pattern.passes = 3;
  const Segment end = plan_tilling(pattern).segments.back();
  EXPECT_LT(std::hypot(last.x - end.end().x(), last.y - end.end().y()), 0.5);
  EXPECT_LT(last.t_ns, from_seconds(60.0));  // ended by the controller's `done`, not the bound
  EXPECT_FALSE(eval::read_tum(out / "trajectory.tum").empty());
  EXPECT_TRUE(fs::exists(out / "cross_track.csv"));
}

}  // namespace
}  // namespace furrow::control
