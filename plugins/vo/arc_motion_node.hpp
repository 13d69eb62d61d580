// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <string>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "vo/common_node.hpp"
#include "vo/phase_correlation.hpp"

namespace furrow::vo {

// vo.arc_motion: heading from the lateral shift of a camera mounted ahead of the axle (thesis
// 4.1.1, fig. 4.4), with the driving-intention filter. The motion node of the phase-correlation
// chain (one vector per frame), usable after vo.klt too.
//
// Input `flow` (GroundFlow, metres, body frame): the camera's ground point moved from
// median(prev) to median(cur); its offset L ahead of the axle is median(cur).x (the ground
// projection's `ahead` for the phase-correlation vector). Inverting the no-slip arc model gives the
// axle path length ds and heading change dtheta. Optional input `actuators` (ActuatorCommand, the
// newest one is used): with `intention_filter: true` rotations that contradict the commanded
// manoeuvre (clutches: both engaged = straight, left out = turn left, right out = turn right; brake
// or main clutch out = stopped) are replaced by 0 (counter heading_rejected). Output
// `displacement` (GroundDisplacement, body frame): dx = ds sinc(dtheta), dy = ds (1 - cos) / dtheta.
//
//   - id: motion
//     type: vo.arc_motion
//     params: {intention_filter: false}
//     inputs: {flow: project.flow}
class ArcMotionNode : public Node {
 public:
  struct Params {
    double min_offset = 0.05;
    double vector_std = 0.0003;
    bool intention_filter = false;
    double straight_max_dtheta = 0.004;
    double turn_max_dtheta = 0.08;
    double wrong_way_dtheta = 0.002;
  };
  static constexpr Input<msg::GroundFlow> kFlow{"flow", "ground flow (m, body frame)"};
  static constexpr Input<msg::ActuatorCommand> kActuators{
      "actuators", "clutch/brake commands: the driving intention (optional)", true};
  static constexpr Output<msg::GroundDisplacement> kDisplacement{
      "displacement", "body(k) in body(k-1): dx, dy (m), dtheta (rad) with variances"};
  static void declare(Contract<Params>& c);

  explicit ArcMotionNode(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

  static DrivingIntention intention_of(const msg::ActuatorCommand& a);

 private:
  Params p_;
  Context* ctx_ = nullptr;
  bool first_field_ = true;  // the first field of a stream has no tracks by construction
};

}  // namespace furrow::vo
