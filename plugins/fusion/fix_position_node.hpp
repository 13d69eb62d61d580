// SPDX-License-Identifier: Apache-2.0
#pragma once
// fusion.fix_position: a range-bearing fix as a world position, the stereo station's absolute
// localization alone (thesis 5.5, eq. 5.13; Figure 7.5 plots these against the ground truth).
//
// x = x_s + r cos(bearing + theta_s), y = y_s + r sin(bearing + theta_s), with the position
// covariance J R J^T (J = d(x, y)/d(r, bearing)), the same inversion fusion.ekf uses for
// `init: first_fix`. One fix gives no heading: theta = 0 with variance pi^2 / 3 (uniform).
// Written through io.tum_sink, `furrow eval` scores the station alone.
//
// Input `fix` (RangeBearing). Output `pose` (Pose2D, world frame, at the fix stamp). Invalid
// fixes (tag not seen) and non-finite or ill-formed ones are dropped and counted.
//
//   - id: stereo_position
//     type: fusion.fix_position
//     inputs: {fix: range_bearing.range}
#include <string>

#include "furrow/msg/estimate.hpp"
#include "furrow/node.hpp"

namespace furrow::fusion {

class FixPositionNode : public Node {
 public:
  struct Params {
    double station_x = 0.0;
    double station_y = 0.0;
    double station_theta = 0.0;
    std::string station_source = "params";
  };
  static constexpr Input<msg::RangeBearing> kFix{"fix", "range (m) and bearing (rad) fix"};
  static constexpr Output<msg::Pose2D> kPose{"pose", "tag position in the world, heading unknown"};

  static void declare(Contract<Params>& c);
  explicit FixPositionNode(const Params& p) : p_(p) {}
  furrow::Status open(Context& ctx) override;
  furrow::Status process(const InputSet& in, OutputSet& out) override;

 private:
  Params p_;
  Context* ctx_ = nullptr;
};

}  // namespace furrow::fusion
