// SPDX-License-Identifier: Apache-2.0
// control.path_follower and control.cross_track through the node harness: messages, the safe
// state, `done` once, parameter errors naming the parameter, the cross-track summary.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "control/cross_track_node.hpp"
#include "control/path_follower_node.hpp"
#include "furrow/testing.hpp"

namespace furrow::control {
namespace {

namespace fs = std::filesystem;
using testing::NodeHarness;

fs::path temp(const std::string& name) {
  return fs::temp_directory_path() / ("furrow_control_" + std::to_string(::getpid()) + "_" + name);
}

msg::Pose2D pose(double x, double y, double theta, bool degraded = false) {
  msg::Pose2D p;
  p.x = x;
  p.y = y;
  p.theta = theta;
  p.degraded = degraded;
  return p;
}

bool is_message_safe(const msg::ActuatorCommand& c) {
  return c == msg::ActuatorCommand::safe();
}

TEST(PathFollowerNode, DrivesStopsWhenDegradedAndReportsDoneOnce) {
  NodeHarness<PathFollowerNode> h("start_pose: [0, 0, 0]\npasses: 1\npass_length: 2\ngear: 2");
  ASSERT_TRUE(h.open());
  int k = 0;
  auto at = [&](double s) { return from_seconds(s); };
  for (; k < 10; ++k) h.push(PathFollowerNode::kPose, at(k / 30.0), pose(0.04 * k, 0, 0));
  for (int j = 0; j < 5; ++j, ++k)
    h.push(PathFollowerNode::kPose, at(k / 30.0), pose(0.04 * k, 0, 0, /*degraded=*/true));
  for (; k < 100; ++k) h.push(PathFollowerNode::kPose, at(k / 30.0), pose(0.04 * k, 0, 0));
  ASSERT_TRUE(h.run());
  const auto cmds = h.values(PathFollowerNode::kCommand);
  ASSERT_EQ(cmds.size(), 100u);  // one command per pose
  EXPECT_EQ(cmds[0].main_clutch, 1.0);
  EXPECT_EQ(cmds[0].gear, 2);
  EXPECT_EQ(cmds[0].brake, 0.0);
  for (int j = 10; j < 15; ++j) EXPECT_TRUE(is_message_safe(cmds[j])) << j;  // degraded
  EXPECT_EQ(cmds[15].main_clutch, 1.0);                                       // good again
  EXPECT_TRUE(is_message_safe(cmds.back()));                                  // done
  const auto done = h.outputs(PathFollowerNode::kDone);
  ASSERT_EQ(done.size(), 1u);
  // Everything after done is safe.
  bool after = false;
  for (std::size_t j = 0; j < cmds.size(); ++j) {
    const auto stamp = h.outputs(PathFollowerNode::kCommand)[j].stamp();
    if (stamp >= done[0].stamp()) after = true;
    if (after) {
      EXPECT_TRUE(is_message_safe(cmds[j])) << j;
    }
  }
  const auto seg = h.values(PathFollowerNode::kSegment);
  ASSERT_EQ(seg.size(), 100u);
  EXPECT_EQ(seg.front().value, 0.0);
  EXPECT_EQ(seg.back().value, 1.0);  // = number of segments once done
  EXPECT_FALSE(h.values(PathFollowerNode::kCrossTrack).empty());
  EXPECT_FALSE(h.values(PathFollowerNode::kDiagnostics).empty());
  EXPECT_EQ(h.counters().at("degraded_poses"), 5);
}

TEST(PathFollowerNode, ParameterErrorsNameTheParameter) {
  NodeHarness<PathFollowerNode> a("turn_on_deg: 1\nturn_off_deg: 2");
  Status st = a.open();
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("turn_off_deg"), std::string::npos) << st.message();
  NodeHarness<PathFollowerNode> b("pass_spacing: 0.4\nturn_radius: 0.3");
  st = b.open();
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("pass_spacing"), std::string::npos) << st.message();
  NodeHarness<PathFollowerNode> c("path_file: /nonexistent/furrow_path.yaml");
  st = c.open();
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("/nonexistent/furrow_path.yaml"), std::string::npos) << st.message();
  EXPECT_THROW(NodeHarness<PathFollowerNode>("turn: up"), GraphError);
  EXPECT_THROW(NodeHarness<PathFollowerNode>("start_pose: [1, 2]"), GraphError);
}

TEST(PathFollowerNode, FollowsAPathFile) {
  const fs::path file = temp("path.yaml");
  std::ofstream(file) << "start: [0, 0, 0]\nsegments:\n  - {line: 1}\n";
  NodeHarness<PathFollowerNode> h("path_file: '" + file.string() + "'");
  ASSERT_TRUE(h.open());
  for (int k = 0; k < 60; ++k) h.push(PathFollowerNode::kPose, from_seconds(k / 30.0), pose(0.04 * k, 0, 0));
  ASSERT_TRUE(h.run());
  EXPECT_EQ(h.outputs(PathFollowerNode::kDone).size(), 1u);
  fs::remove(file);
}

// A segment index past the end means the scorer plans another path than the controller.
TEST(CrossTrackNode, SegmentBeyondItsPathIsAnError) {
  NodeHarness<CrossTrackNode> h("start_pose: [0, 0, 0]\npasses: 2\npass_length: 4\n");
  ASSERT_TRUE(h.open());
  h.push(CrossTrackNode::kPose, from_seconds(0), pose(1.0, 0.0, 0));
  h.push(CrossTrackNode::kSegment, from_seconds(0), msg::Scalar{99});
  const Status st = h.run();
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("same path parameters"), std::string::npos) << st.message();
}

TEST(CrossTrackNode, ScoresPosesOnPassesAndWritesTheSummary) {
  const fs::path summary = temp("summary") / "xt.yaml";
  NodeHarness<CrossTrackNode> h("start_pose: [0, 0, 0]\npasses: 2\npass_length: 4\n"
                                "summary_path: '" + summary.string() + "'");
  ASSERT_TRUE(h.open());
  // Segment 0 (pass 0): +0.1 and -0.2 m; segment 1 (a pivot arc): not scored; then done.
  const double ys[] = {0.1, -0.2};
  for (int k = 0; k < 2; ++k) {
    h.push(CrossTrackNode::kPose, from_seconds(k), pose(1.0 + k, ys[k], 0));
    h.push(CrossTrackNode::kSegment, from_seconds(k), msg::Scalar{0});
  }
  h.push(CrossTrackNode::kPose, from_seconds(2), pose(4.2, 0.1, 1.0));
  h.push(CrossTrackNode::kSegment, from_seconds(2), msg::Scalar{1});
  h.push(CrossTrackNode::kSegment, from_seconds(3), msg::Scalar{99});  // unmatched: dropped
  h.push(CrossTrackNode::kPose, from_seconds(4), pose(0.5, 1.4, M_PI));
  h.push(CrossTrackNode::kSegment, from_seconds(4), msg::Scalar{4});  // pass 1, y = 1.5
  h.push(CrossTrackNode::kPose, from_seconds(5), pose(0.5, 1.4, M_PI));
  h.push(CrossTrackNode::kSegment, from_seconds(5), msg::Scalar{5});  // done
  ASSERT_TRUE(h.run());
  ASSERT_TRUE(h.close());
  const auto xt = h.values(CrossTrackNode::kCrossTrack);
  ASSERT_EQ(xt.size(), 3u);
  EXPECT_NEAR(xt[0].value, 0.1, 1e-12);
  EXPECT_NEAR(xt[1].value, -0.2, 1e-12);
  EXPECT_NEAR(xt[2].value, 0.1, 1e-9);  // heading -x: y = 1.4 is left of the pass at y = 1.5
  std::ifstream f(summary);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string text = ss.str();
  EXPECT_NE(text.find("passes_max_m: 0.2\n"), std::string::npos) << text;
  EXPECT_NE(text.find("passes_rms_m: 0.141421"), std::string::npos) << text;
  EXPECT_NE(text.find("completed: true"), std::string::npos) << text;
  EXPECT_NE(text.find("pass_samples: 3"), std::string::npos) << text;
  fs::remove_all(summary.parent_path());
}

}  // namespace
}  // namespace furrow::control
