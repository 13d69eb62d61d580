// SPDX-License-Identifier: Apache-2.0
// The tilling-pattern planner and path files (plugins/control/path.hpp).
#include <gtest/gtest.h>

#include <cmath>

#include "control/path.hpp"

namespace furrow::control {
namespace {

void expect_continuous(const Path& p) {
  for (std::size_t i = 1; i < p.segments.size(); ++i) {
    const Segment& a = p.segments[i - 1];
    const Segment& b = p.segments[i];
    EXPECT_NEAR((a.end() - b.start).norm(), 0.0, 1e-9) << "gap before segment " << i;
    EXPECT_NEAR(wrap_angle(a.end_heading() - b.start_heading), 0.0, 1e-9)
        << "heading jump before segment " << i;
  }
}

TEST(Planner, TillingPatternHasPassesJoinedByPivotUTurns) {
  TillingSpec spec;  // (1, 1) along +x, 8 m passes 1.5 m apart, first turn left, r = 0.3 m
  spec.passes = 3;
  const Path p = plan_tilling(spec);
  // pass, arc, link, arc, pass, arc, link, arc, pass
  ASSERT_EQ(p.segments.size(), 9u);
  EXPECT_EQ(p.passes(), 3);
  expect_continuous(p);
  const double expected_turn = M_PI * 0.3 / 2 * 2 + (1.5 - 0.6);
  EXPECT_NEAR(p.length(), 3 * 8.0 + 2 * expected_turn, 1e-9);
  for (int k = 0; k < 3; ++k) {
    const Segment& pass = p.segments[4 * k];
    EXPECT_TRUE(pass.pass);
    EXPECT_EQ(pass.pass_index, k);
    EXPECT_EQ(pass.kind, Segment::Kind::kLine);
    EXPECT_NEAR(pass.length, 8.0, 1e-12);
    EXPECT_NEAR(pass.start.y(), 1.0 + 1.5 * k, 1e-9) << "pass spacing";
    // Passes alternate direction and all start and end at x = 1 or x = 9.
    EXPECT_NEAR(pass.start.x(), k % 2 == 0 ? 1.0 : 9.0, 1e-9);
    EXPECT_NEAR(pass.end().x(), k % 2 == 0 ? 9.0 : 1.0, 1e-9);
    EXPECT_NEAR(std::cos(pass.start_heading), k % 2 == 0 ? 1.0 : -1.0, 1e-12);
  }
  // First U-turn to the left (CCW), the second to the right; pivot arcs of Tf / 2.
  EXPECT_GT(p.segments[1].sweep, 0);
  EXPECT_GT(p.segments[3].sweep, 0);
  EXPECT_LT(p.segments[5].sweep, 0);
  EXPECT_NEAR(p.segments[1].radius, 0.3, 1e-12);
  EXPECT_FALSE(p.segments[2].pass);
  EXPECT_NEAR(p.segments[2].length, 0.9, 1e-12);
}

TEST(Planner, RightTurnsAndSemicircleWhenTheRadiusIsHalfTheSpacing) {
  TillingSpec spec;
  spec.passes = 2;
  spec.first_turn = -1;
  spec.pass_spacing = 1.5;
  spec.turn_radius = 0.75;  // arc + arc, no straight in between
  const Path p = plan_tilling(spec);
  ASSERT_EQ(p.segments.size(), 4u);
  expect_continuous(p);
  EXPECT_NEAR(p.segments[3].start.y(), 1.0 - 1.5, 1e-9);  // to the right of a +x pass
}

TEST(Planner, ValidationNamesTheParameter) {
  TillingSpec spec;
  spec.pass_spacing = 0.5;  // < 2 x 0.3
  auto e = validate(spec);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_NE(e[0].find("pass_spacing"), std::string::npos) << e[0];
  spec = TillingSpec{};
  spec.pass_length = 0;
  spec.passes = 0;
  e = validate(spec);
  ASSERT_EQ(e.size(), 2u);
  EXPECT_NE(e[0].find("pass_length"), std::string::npos);
  EXPECT_NE(e[1].find("passes"), std::string::npos);
  spec = TillingSpec{};
  spec.passes = 1;
  spec.pass_spacing = 0;  // one pass needs no turn
  EXPECT_TRUE(validate(spec).empty());
}

TEST(Planner, ProjectionOnLinesAndArcs) {
  const Path p = PathBuilder(0, 0, 0).line(4, true).arc(M_PI / 2, 1.0).build();
  const Projection a = p.segments[0].project({2.0, 0.25});
  EXPECT_NEAR(a.along, 2.0, 1e-12);
  EXPECT_NEAR(a.cross_track, 0.25, 1e-12);  // + = left
  const Segment& arc = p.segments[1];
  EXPECT_NEAR((arc.center - Eigen::Vector2d(4, 1)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((arc.end() - Eigen::Vector2d(5, 1)).norm(), 0.0, 1e-12);
  // Outside the circle is right of a left turn.
  const Projection b = arc.project({4 + 1.2 * std::cos(-M_PI / 4), 1 + 1.2 * std::sin(-M_PI / 4)});
  EXPECT_NEAR(b.along, M_PI / 4, 1e-9);
  EXPECT_NEAR(b.cross_track, -0.2, 1e-9);
  EXPECT_NEAR(b.heading, M_PI / 4, 1e-9);
  EXPECT_NEAR(arc.project({4, 0}).along, 0.0, 1e-9);
}

TEST(PathFile, TurtleSegmentsMatchThePlanner) {
  const PathLoad r = parse_path(
      "start: [1, 1, 0]\n"
      "segments:\n"
      "  - {line: 8}\n"
      "  - {arc: 90, radius: 0.3}\n"
      "  - {line: 0.9, pass: false}\n"
      "  - {arc: 90, radius: 0.3}\n"
      "  - {line: 8}\n",
      "p.yaml");
  ASSERT_TRUE(r.ok()) << r.errors.front();
  TillingSpec spec;
  spec.passes = 2;
  const Path planned = plan_tilling(spec);
  ASSERT_EQ(r.path->segments.size(), planned.segments.size());
  for (std::size_t i = 0; i < planned.segments.size(); ++i) {
    EXPECT_NEAR((r.path->segments[i].end() - planned.segments[i].end()).norm(), 0.0, 1e-9);
    EXPECT_EQ(r.path->segments[i].pass, planned.segments[i].pass);
  }
}

TEST(PathFile, EveryErrorWithLineAndColumn) {
  const PathLoad r = parse_path(
      "start: [1, 1]\n"
      "segments:\n"
      "  - {line: -2}\n"
      "  - {arc: 90}\n"
      "  - {curve: 3}\n",
      "bad.yaml");
  ASSERT_FALSE(r.ok());
  ASSERT_EQ(r.errors.size(), 4u);
  EXPECT_EQ(r.errors[0].rfind("bad.yaml:1:", 0), 0u) << r.errors[0];
  EXPECT_NE(r.errors[1].find("bad.yaml:3:"), std::string::npos) << r.errors[1];
  EXPECT_NE(r.errors[2].find("bad.yaml:4:"), std::string::npos) << r.errors[2];
  EXPECT_NE(r.errors[3].find("unknown key 'curve'"), std::string::npos) << r.errors[3];
  EXPECT_FALSE(load_path_file("/nonexistent/path.yaml").ok());
  EXPECT_FALSE(parse_path("start: [0, 0, 0\n", "syntax.yaml").ok());
}

}  // namespace
}  // namespace furrow::control
