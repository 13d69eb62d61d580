// SPDX-License-Identifier: Apache-2.0
#include "control/path_follower_node.hpp"

#include <cmath>

#include "furrow/plugin.hpp"

namespace furrow::control {

namespace {
constexpr double kDeg = M_PI / 180.0;
// An angle kept in rad, given in degrees.
constexpr ParamConverter<double, double> kDegrees{
    [](const double& rad) { return rad * 180.0 / M_PI; },
    [](const double& deg) { return deg * kDeg; }};
}

void PathFollowerNode::declare(Contract<Params>& c) {
  c.summary("Follows a tilling pattern from the EKF pose by clutch-and-brake steering")
      .thesis("3.1, 3.2, 7.1")
      .description(
          "Passes: pure-pursuit heading error to the point `lookahead` ahead on the pass, bang-bang "
          "on the steering clutches with hysteresis (turn_on_deg / turn_off_deg) and minimum "
          "on/off times; beyond brake_on_deg the released wheel is braked too. Headland turns "
          "(arcs of radius <= pivot_radius): stop, pivot about the braked inner wheel, stop, drive "
          "on. A degraded pose gives ActuatorCommand::safe() until a good one arrives; after the "
          "last pass safe() on every pose and `done` once. Counters: degraded_poses, pivots, "
          "clutch_switches. See docs/control.md.")
      .example(
          "- id: controller\n  type: control.path_follower\n  params: {start_pose: [1, 1, 0], "
          "pass_length: 8, pass_spacing: 1.5, passes: 6}\n  inputs: {pose: ekf.pose}");
  c.input(kPose);
  c.output(kCommand).output(kCrossTrack).output(kSegment).output(kDone).output(kDiagnostics);
  declare_path_params(c);
  c.param(&Params::gear, "gear", "forward gear while driving (third: 1.29 m/s)").range(1, 6);
  c.param(&Params::throttle, "throttle", "throttle while driving").range(0, 1);
  c.param(&Params::lookahead_m, "lookahead",
          "pure-pursuit distance ahead of the projection on the current segment")
      .range(0.1, 20)
      .unit("m");
  c.param(&Params::turn_on_rad, "turn_on_deg", "heading error that starts a turn (clutch out)",
          kDegrees)
      .range(0.01, 90)
      .unit("deg");
  c.param(&Params::turn_off_rad, "turn_off_deg",
          "a turn ends once the error in its direction is below this (< turn_on_deg)", kDegrees)
      .range(-90, 90)
      .unit("deg");
  c.param(&Params::brake_on_rad, "brake_on_deg",
          "heading error beyond which the released wheel is braked as well (off below half)",
          kDegrees)
      .range(0.01, 180)
      .unit("deg");
  c.param(&Params::min_on_s, "min_on_time", "shortest clutch release").range(0, 10).unit("s");
  c.param(&Params::min_off_s, "min_off_time", "shortest straight run between two turns")
      .range(0, 10)
      .unit("s");
  c.param(&Params::anticipation_s, "anticipation",
          "lead for the stops before a pivot and at the end (speed x this, plus braking distance)")
      .range(0, 2)
      .unit("s");
  c.param(&Params::pivot_anticipation_s, "pivot_anticipation",
          "a pivot stops driving when the heading still to turn is below yaw rate x this")
      .range(0, 2)
      .unit("s");
  c.param(&Params::pivot_radius_m, "pivot_radius",
          "arcs of at most this radius are driven as pivots (stop, turn about the braked wheel)")
      .range(0, 50)
      .unit("m");
  c.param(&Params::pivot_stop_s, "pivot_stop",
          "shortest standstill before and after a pivot (then until at rest, at most 3x)")
      .range(0, 10)
      .unit("s");
  c.param(&Params::braking_decel_mps2, "braking_decel",
          "deceleration of a full stop, for the stopping distance v^2 / 2a")
      .range(0.1, 50)
      .unit("m/s^2");
  c.param(&Params::rate_window_s, "rate_window",
          "speed and yaw rate (stop leads, pivot end, at-rest test) from poses this far apart")
      .range(0.01, 5)
      .unit("s");
  c.param(&Params::diagnostics_period, "diagnostics_period",
          "diagnostics also every this much pose time (besides every mode or segment change)")
      .range(0.001, 3600)
      .unit("s");
}

Status PathFollowerNode::open(Context& ctx) {
  ctx_ = &ctx;
  if (!(p_.turn_off_rad < p_.turn_on_rad)) {
    return Status::error("turn_off_deg (" + format_param_value(kDegrees.to_param(p_.turn_off_rad)) +
                         ") must be below turn_on_deg (" +
                         format_param_value(kDegrees.to_param(p_.turn_on_rad)) +
                         "): that is the hysteresis");
  }
  Path path;
  const std::string file = p_.path_file.empty() ? "" : ctx.resolve_path(p_.path_file).string();
  Status st = make_path(p_, file, path);
  if (!st) return st;
  follower_.emplace(std::move(path), static_cast<const FollowerParams&>(p_));
  last_segment_ = -1;
  last_mode_ = FollowerMode::kTrack;
  last_turning_ = 0;
  last_diagnostics_.reset();
  return Status::ok();
}

Status PathFollowerNode::process(const InputSet& in, OutputSet& out) {
  const msg::Pose2D* pose = in.get(kPose);
  const Timestamp t = in.stamp();
  const bool finite = std::isfinite(pose->x) && std::isfinite(pose->y) && std::isfinite(pose->theta);
  if (!finite) ctx_->count("non_finite_poses");
  if (pose->degraded) ctx_->count("degraded_poses");
  const FollowerStep s =
      follower_->update(to_seconds(t), pose->x, pose->y, pose->theta, pose->degraded || !finite);
  // Done, degraded and the stops around a pivot give exactly msg::ActuatorCommand::safe().
  out.emit(kCommand, t, s.command);
  const int n = static_cast<int>(follower_->path().segments.size());
  if (s.segment < n && finite) out.emit(kCrossTrack, t, msg::Scalar{s.cross_track_m});
  out.emit(kSegment, t, msg::Scalar{static_cast<double>(s.segment)});
  if (s.finished_now) {
    out.emit(kDone, t, msg::Scalar{1.0});
    ctx_->info("pattern complete at t = " + std::to_string(to_seconds(t)) + " s");
  }
  if (s.mode == FollowerMode::kPivot && last_mode_ != FollowerMode::kPivot) ctx_->count("pivots");
  if (s.turning != last_turning_) ctx_->count("clutch_switches");
  const bool changed = s.segment != last_segment_ || s.mode != last_mode_;
  const bool due = !last_diagnostics_ ||
                   t - *last_diagnostics_ >= from_seconds(p_.diagnostics_period);
  if (changed || due) {
    msg::Diagnostics d;
    d.source = ctx_->node_id();
    d.level = s.mode == FollowerMode::kDegraded ? msg::Diagnostics::Level::kWarn
                                                 : msg::Diagnostics::Level::kOk;
    d.message = to_string(s.mode);
    d.values["segment"] = s.segment;
    d.values["segments"] = n;
    d.values["pass"] = s.pass;
    d.values["on_pass"] = s.on_pass ? 1.0 : 0.0;
    d.values["turning"] = s.turning;
    if (finite && s.segment < n) {
      d.values["cross_track_m"] = s.cross_track_m;
      d.values["along_m"] = s.along_m;
      d.values["heading_error_rad"] = s.heading_error_rad;
    }
    out.emit(kDiagnostics, t, std::move(d));
    last_diagnostics_ = t;
  }
  last_segment_ = s.segment;
  last_mode_ = s.mode;
  last_turning_ = s.turning;
  return Status::ok();
}

}  // namespace furrow::control

FURROW_REGISTER_NODE(furrow::control::PathFollowerNode, "control.path_follower")
