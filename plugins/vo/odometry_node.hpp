// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <string>
#include <vector>

#include "furrow/msg/estimate.hpp"
#include "furrow/node.hpp"
#include "vo/odometry.hpp"

namespace furrow::vo {

// vo.odometry: dead reckoning of body displacements into a world pose (thesis 4.3.2, eq. 4.6)
// with first-order covariance propagation, and the (dD, dtheta) increment the EKF consumes
// (eq. 6.11).
//
// Input `displacement` (GroundDisplacement, body frame). Outputs `pose` (Pose2D, world_T_body,
// 3x3 covariance over x, y, theta; one per input, also for zero-confidence inputs, which leave the
// pose unchanged) and `increment` (MotionIncrement: dD = signed chord length (arc length for
// model exact_arc), dtheta, 2x2 covariance, dt since the previous input). `model`: se2 composes the
// full (dx, dy, dtheta) (keeps lateral slip); thesis (eq. 4.6: turn, then move dD along the new
// heading), midpoint and exact_arc integrate (dD, dtheta). Inputs with a stamp not after the
// previous one, or non-finite values, are rejected with a counted warning. After `degraded_after`
// zero-confidence inputs in a row the pose is flagged degraded. Optional input `start` (Pose2D):
// the first start packet that arrives before any motion was integrated replaces `initial_pose`
// (pose and covariance); it emits nothing.
//
//   - id: odom
//     type: vo.odometry
//     params: {model: se2, initial_pose: [0, 0, 0]}
//     inputs: {displacement: motion.displacement}
class OdometryNode : public Node {
 public:
  struct Params {
    std::string model = "se2";
    std::vector<double> initial_pose{0.0, 0.0, 0.0};
    std::vector<double> initial_std{0.0, 0.0, 0.0};
    int degraded_after = 3;
  };
  static constexpr Input<msg::GroundDisplacement> kDisplacement{
      "displacement", "body(k) in body(k-1) from a motion node or vo.camera_fusion"};
  static constexpr Input<msg::Pose2D> kStart{
      "start", "known start pose (e.g. the dataset's groundtruth): the first packet before any "
      "motion sets the pose, later ones are ignored", true};
  static constexpr Output<msg::Pose2D> kPose{"pose", "world_T_body with 3x3 covariance"};
  static constexpr Output<msg::MotionIncrement> kIncrement{
      "increment", "dD (m), dtheta (rad), 2x2 covariance, for fusion.ekf"};
  static void declare(Contract<Params>& c);

  explicit OdometryNode(const Params& p);
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

 private:
  void emit_pose(Timestamp stamp, OutputSet& out);

  Params p_;
  OdometryIntegrator integrator_;
  bool se2_ = true;
  bool arc_length_ = false;
  Context* ctx_ = nullptr;
  bool has_prev_ = false;
  Timestamp prev_stamp_ = 0;
  int blind_ = 0;
  bool moved_ = false;    // a displacement with confidence > 0 was integrated
  bool started_ = false;  // a `start` packet was used
};

}  // namespace furrow::vo
