// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <string>

#include "furrow/msg/plain.hpp"
#include "furrow/node.hpp"
#include "vo/camera_fusion.hpp"

namespace furrow::vo {

// vo.camera_fusion: inverse-variance (static Kalman) fusion of two cameras' body displacements
// (thesis 4.4.4, eq. 4.10: q = q1 + s1^2 / (s1^2 + s2^2) (q2 - q1), per axis, heading included).
//
// Inputs `a`, `b` (GroundDisplacement, body frame), joined by equal stamps (`sync` policy: both
// cameras are triggered together; mismatches are dropped and counted by the runtime). A
// zero-confidence input is ignored and the other passes through; both zero gives zero motion with
// confidence 0. Output `displacement` (GroundDisplacement, camera "a+b"), variance
// s1^2 s2^2 / (s1^2 + s2^2), confidence max of the inputs used.
//
//   - id: fuse
//     type: vo.camera_fusion
//     inputs: {a: down_motion.displacement, b: front_motion.displacement}
class CameraFusionNode : public Node {
 public:
  struct Params {
    double min_variance = 1e-12;
  };
  static constexpr Input<msg::GroundDisplacement> kA{"a", "first camera's displacement"};
  static constexpr Input<msg::GroundDisplacement> kB{"b", "second camera's displacement"};
  static constexpr Output<msg::GroundDisplacement> kDisplacement{
      "displacement", "inverse-variance fused displacement, same stamp"};
  static void declare(Contract<Params>& c);

  explicit CameraFusionNode(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

  static msg::GroundDisplacement fuse_pair(const msg::GroundDisplacement& a,
                                           const msg::GroundDisplacement& b, double min_variance);

 private:
  Params p_;
  Context* ctx_ = nullptr;
  bool first_ = true;  // the first frame of a stream has no motion on either camera
};

}  // namespace furrow::vo
