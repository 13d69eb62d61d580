// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <string>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "vo/common_node.hpp"
#include "vo/icr.hpp"

namespace furrow::vo {

// vo.icr: vehicle motion from a ground flow field through the instantaneous centre of rotation
// (thesis 4.2.2, fig. 4.6, and 4.4.5 steps 4-5).
//
// Input `flow` (GroundFlow, metres, body frame; from vo.ground_projection). Output
// `displacement` (GroundDisplacement): pose of body(k) in body(k-1), dx forward and dy left in
// metres, dtheta counter-clockwise in rad, per-axis variances (m^2, rad^2) and confidence. The
// heading is the median over vector pairs of the bisector geometry (`heading: bisector`, finite
// when driving straight), or the thesis' chord / distance-to-ICR (`heading: thesis`); the
// translation is the median of prev - R cur. Fewer than `min_tracks` tracks give zero motion,
// confidence 0.
//
//   - id: motion
//     type: vo.icr
//     params: {min_tracks: 8}
//     inputs: {flow: project.flow}
class IcrNode : public Node {
 public:
  // The ICR estimator's options + the node's own. want_centre follows `heading` (only the
  // thesis heading reads the centre); compensate_scale is on by default here (docs/vo.md).
  struct Params : IcrParams {
    Params() { compensate_scale = true; }
    std::string heading = "bisector";
    int min_tracks = 6;
    std::string variance = "of_mean";
    double min_variance = 1e-10;
  };
  static constexpr Input<msg::GroundFlow> kFlow{"flow", "ground flow (m, body frame)"};
  static constexpr Output<msg::GroundDisplacement> kDisplacement{
      "displacement", "body(k) in body(k-1): dx, dy (m), dtheta (rad) with variances"};
  static void declare(Contract<Params>& c);

  explicit IcrNode(const Params& p);
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

 private:
  Params p_;
  IcrParams icr_;
  Context* ctx_ = nullptr;
  bool first_field_ = true;  // the first field of a stream has no tracks by construction
};

}  // namespace furrow::vo
