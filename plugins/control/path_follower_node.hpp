// SPDX-License-Identifier: Apache-2.0
#pragma once
// control.path_follower: drives the power tiller along a tilling pattern (thesis 7.1: parallel
// passes with headland U-turns in the 10 m x 10 m field) from the EKF pose (fusion.ekf, thesis
// chapter 6), steering as the operator does (thesis 3.1-3.2): to turn towards a side, disengage
// that side's steering clutch; to turn sharply, also brake that wheel.
//
// Planner and law are control::PathFollower (follower.hpp, docs/control.md): pure-pursuit heading
// error with hysteresis and minimum on/off times on the passes (bang-bang clutches that do not
// chatter), headland turns as stop + pivot about the braked wheel + stop, straight, and again.
// A degraded pose (Pose2D::degraded, or non-finite) gives ActuatorCommand::safe() and freezes the
// progress until a good pose arrives; once the last pass is done the node sends safe() on every
// pose and never drives again, and emits `done` once.
//
// Input `pose` (Pose2D, world_T_body at the axle centre). Outputs, one packet per pose at its
// stamp: `command` (ActuatorCommand), `cross_track` (Scalar, m, + = left of the current segment;
// on passes this is the cross-track error against the planned pass), `segment` (Scalar, index of
// the current segment, = number of segments once done); `done` (Scalar 1, once); `diagnostics`
// (Diagnostics: mode, segment, pass, along, heading error, turning, on every mode or segment
// change and every diagnostics_period). util.csv_sink records the Scalars.
//
//   - id: controller
//     type: control.path_follower
//     params: {start_pose: [1, 1, 0], pass_length: 8, pass_spacing: 1.5, passes: 6, gear: 3}
//     inputs: {pose: ekf.pose}
#include <optional>
#include <string>

#include "control/follower.hpp"
#include "control/path_params.hpp"
#include "furrow/msg/estimate.hpp"
#include "furrow/node.hpp"

namespace furrow::control {

class PathFollowerNode : public Node {
 public:
  // The path's and the follower's options are the parameters (angles given in degrees, kept in
  // rad), plus the node's own.
  struct Params : PathParams, FollowerParams {
    double diagnostics_period = 1.0;
  };
  static constexpr Input<msg::Pose2D> kPose{"pose", "estimated world_T_body (fusion.ekf pose)"};
  static constexpr Output<msg::ActuatorCommand> kCommand{
      "command", "clutches, brake, throttle, gear; safe() when degraded or done"};
  static constexpr Output<msg::Scalar> kCrossTrack{
      "cross_track", "m, + = left of the current segment (the planned pass on passes)"};
  static constexpr Output<msg::Scalar> kSegment{
      "segment", "index of the current segment (number of segments once done)"};
  static constexpr Output<msg::Scalar> kDone{"done", "1, once, when the pattern is complete"};
  static constexpr Output<msg::Diagnostics> kDiagnostics{
      "diagnostics", "mode, segment, pass, along, heading error, turning"};

  static void declare(Contract<Params>& c);
  explicit PathFollowerNode(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

 private:
  Params p_;
  Context* ctx_ = nullptr;
  std::optional<PathFollower> follower_;
  int last_segment_ = -1;
  FollowerMode last_mode_ = FollowerMode::kTrack;
  int last_turning_ = 0;
  std::optional<Timestamp> last_diagnostics_;
};

}  // namespace furrow::control
