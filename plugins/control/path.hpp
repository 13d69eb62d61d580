// SPDX-License-Identifier: Apache-2.0
#pragma once
// Planned paths of the field controller: straight lines and circular arcs, each tagged as a
// working pass or as part of a headland turn, and the tilling pattern planner (thesis 7.1: parallel
// passes in the 10 m x 10 m field, joined by U-turns at the headlands).
//
// Headland turn (docs/control.md): the power tiller steers by releasing one steering clutch and
// braking that wheel (thesis 3.1-3.2), so its sharpest turn is a pivot about the braked wheel, with
// the axle centre on a circle of radius Tf / 2 = 0.3 m. A U-turn between passes `spacing` apart is
// planned as arc(turn_radius, 90 deg) + straight(spacing - 2 turn_radius) + arc(turn_radius,
// 90 deg); with the default turn_radius = Tf / 2 that is pivot + straight + pivot, which the vehicle
// model executes directly (the arcs are "pivot arcs", see PathFollower).
//
// Path files (YAML, "turtle" form: every segment starts where the previous one ends, so a path is
// continuous by construction):
//   start: [1.0, 1.0, 0.0]              # x m, y m, heading rad (world frame)
//   segments:
//     - {line: 8.0}                     # straight of 8 m along the current heading (a pass)
//     - {arc: 90, radius: 0.3}          # arc of 90 deg, + = left (CCW), - = right
//     - {line: 0.9, pass: false}        # a straight that is not a working pass
//     - {arc: 90, radius: 0.3}
//     - {line: 8.0}
// Lines are passes unless `pass: false`; arcs are never passes.
//
// No framework types. Frames: world x-y on the field, heading CCW from world x (docs/simulator.md).
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "furrow/angle.hpp"  // furrow::wrap_angle

namespace furrow::control {

// Where a point lies relative to a segment.
struct Projection {
  double along = 0.0;        // m along the segment from its start (may be < 0 or > length)
  double cross_track = 0.0;  // m, signed: + = left of the direction of travel
  double heading = 0.0;      // rad, path tangent at the projection
};

struct Segment {
  enum class Kind { kLine, kArc };
  Kind kind = Kind::kLine;
  bool pass = false;  // a working pass (cross-track is reported on these)
  int pass_index = -1;  // 0, 1, ... for passes, -1 otherwise
  Eigen::Vector2d start = Eigen::Vector2d::Zero();
  double start_heading = 0.0;  // rad
  double length = 0.0;         // m (arc length for arcs)
  // Arcs only.
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double radius = 0.0;  // m
  double sweep = 0.0;   // rad, signed: + = left (CCW)

  double end_heading() const;
  Eigen::Vector2d end() const;
  // Point and tangent at arc length s from the start; s outside [0, length] continues the line or
  // the circle.
  Eigen::Vector2d point_at(double s) const;
  double heading_at(double s) const;
  Projection project(const Eigen::Vector2d& p) const;
};

struct Path {
  std::vector<Segment> segments;
  double length() const;
  int passes() const;
};

// Builds a path from segments given as (line length) or (arc sweep, radius), starting at a pose.
class PathBuilder {
 public:
  PathBuilder(double x, double y, double heading);
  PathBuilder& line(double length, bool pass);
  PathBuilder& arc(double sweep_rad, double radius);
  Path build() const { return path_; }

 private:
  Path path_;
  Eigen::Vector2d at_;
  double heading_;
  int next_pass_ = 0;
};

// The tilling pattern: `passes` parallel passes of `pass_length`, `pass_spacing` apart, the first
// starting at the start pose along its heading; the first headland turn goes to `first_turn`
// (+1 left, -1 right), then they alternate.
struct TillingSpec {
  double start_x = 1.0, start_y = 1.0, start_theta = 0.0;  // m, m, rad
  double pass_length = 8.0;   // m
  double pass_spacing = 1.5;  // m (working width)
  int passes = 6;
  int first_turn = +1;
  double turn_radius = 0.3;  // m, headland arcs; Tf / 2 = pivot about the braked wheel
};

// Every problem of a spec, naming the parameter; empty when valid.
std::vector<std::string> validate(const TillingSpec& spec);
// Precondition: validate(spec) is empty.
Path plan_tilling(const TillingSpec& spec);

struct PathLoad {
  std::optional<Path> path;
  std::vector<std::string> errors;  // "file:line:col: message", all at once
  bool ok() const { return path.has_value(); }
};
PathLoad parse_path(const std::string& yaml_text, const std::string& name);
PathLoad load_path_file(const std::string& file);

}  // namespace furrow::control
