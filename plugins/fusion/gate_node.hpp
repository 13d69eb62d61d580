// SPDX-License-Identifier: Apache-2.0
#pragma once
// fusion.gate: the chi-square validation gate of thesis 6.0.4 (eq. 6.9-6.10) as its own node.
//
// For users who want the gate explicit in the graph (e.g. to record or plot what it drops). For
// each range-bearing fix it predicts the measurement from the newest pose on `prediction`
// (h(q) of eq. 6.4, H of eq. 6.6), forms S = H P H^T + R and NIS = v^T S^-1 v, and forwards the
// fix on `fix` if the gate accepts it, else on `rejected`.
//
// Inputs (policy `latest`: one call per fix, with the newest prediction seen):
//   fix         RangeBearing  range (m), bearing (rad from the station's x axis), R 2x2
//   prediction  Pose2D        world_T_body with 3x3 covariance, e.g. fusion.ekf's pose
// Outputs:
//   fix       RangeBearing  fixes that passed (same packet, no copy)
//   rejected  RangeBearing  fixes the gate refused
//   nis       Scalar        NIS of each judged fix
//
// Caveat, and why fusion.ekf has its own gate: wired back from fusion.ekf, `prediction` is a
// feedback edge, which the replay executor delivers at the next epoch. The gate then judges a
// fix against the pose of the last increment before it (not propagated to the fix time) and
// cannot re-judge a delayed fix the way the filter's replay does. Put `gate: none` on the EKF
// when this node does the gating.
//
//   - id: gate
//     type: fusion.gate
//     params: {gate: chi_square, gate_probability: 0.95}
//     inputs:
//       fix: range_bearing.range
//       prediction: {from: ekf.pose, feedback: true}
#include <memory>
#include <string>

#include "furrow/msg/estimate.hpp"
#include "furrow/node.hpp"
#include "fusion/ekf.hpp"
#include "fusion/ekf_node.hpp"  // GateParams
#include "fusion/gate.hpp"

namespace furrow::fusion {

// The gate's verdict on one fix against one predicted pose (no framework types).
struct GateDecision {
  bool judged = false;  // false: the inputs did not allow a decision (see `reason`)
  bool accepted = false;
  double nis = 0.0;
  const char* reason = "";  // counter name when not judged
};
GateDecision judge_fix(const RangeBearingMeasurement& z, const Eigen::Vector3d& pose,
                       const Eigen::Matrix3d& covariance, const Gate& gate, double min_range);

class GateNode : public Node {
 public:
  struct Params : GateParams {
    double station_x = 0.0;
    double station_y = 0.0;
    double station_theta = 0.0;
    std::string station_source = "params";
    double min_range = 0.1;
    double max_prediction_age = 1.0;
    bool pass_without_prediction = true;
  };

  static constexpr Input<msg::RangeBearing> kFixIn{"fix", "range-bearing fix to judge"};
  static constexpr Input<msg::Pose2D> kPrediction{
      "prediction", "predicted pose with covariance (newest one is used)", true};
  static constexpr Output<msg::RangeBearing> kFixOut{"fix", "fixes that passed the gate"};
  static constexpr Output<msg::RangeBearing> kRejected{"rejected", "fixes the gate refused"};
  static constexpr Output<msg::Scalar> kNis{"nis", "NIS (eq. 6.10) of each judged fix"};

  static void declare(Contract<Params>& c);

  explicit GateNode(const Params& p) : p_(p) {}
  furrow::Status open(Context& ctx) override;
  furrow::Status process(const InputSet& in, OutputSet& out) override;

 private:
  Params p_;
  Context* ctx_ = nullptr;
  std::shared_ptr<const Gate> gate_;
  StationPose station_;
};

}  // namespace furrow::fusion
