// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <string>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "vo/common_node.hpp"
#include "vo/rigid_motion.hpp"

namespace furrow::vo {

// vo.rigid_motion: vehicle motion from a ground flow field by a robust 2-D rigid fit (seeded
// two-point RANSAC, then least squares on the inliers). The A/B alternative to vo.icr (4.2.2):
// same ports, same units. threshold: robust (default) takes the inlier test from the residuals
// (LMedS hypotheses, then robust_k robust sigmas), fixed uses inlier_threshold.
//
// Input `flow` (GroundFlow, metres, body frame). Output `displacement`
// (GroundDisplacement): pose of body(k) in body(k-1) (dx, dy m; dtheta rad), variances from the
// inliers' spread, confidence = field confidence * inlier ratio.
//
//   - id: motion
//     type: vo.rigid_motion
//     params: {threshold: robust}
//     inputs: {flow: project.flow}
class RigidMotionNode : public Node {
 public:
  // The rigid fit's options (confidence is the parameter ransac_confidence, robust_threshold
  // the parameter threshold) + the node's own. Ground flow is in metres, so the fit's thresholds
  // default to a 2 mm fixed inlier residual and a 0.01 mm robust floor, and the robust test is on.
  struct Params : RigidFitParams {
    Params() {
      inlier_threshold = 0.002;
      min_inlier_threshold = 1e-5;
      robust_threshold = true;
    }
    int min_tracks = 6;
    std::string variance = "of_mean";
    double min_variance = 1e-10;
  };
  static constexpr Input<msg::GroundFlow> kFlow{"flow", "ground flow (m, body frame)"};
  static constexpr Output<msg::GroundDisplacement> kDisplacement{
      "displacement", "body(k) in body(k-1): dx, dy (m), dtheta (rad) with variances"};
  static void declare(Contract<Params>& c);

  explicit RigidMotionNode(const Params& p);
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

 private:
  Params p_;
  Context* ctx_ = nullptr;
  bool first_field_ = true;  // the first field of a stream has no tracks by construction
};

}  // namespace furrow::vo
