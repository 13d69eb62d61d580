// SPDX-License-Identifier: Apache-2.0
#include "vo/camera_fusion_node.hpp"

#include <algorithm>
#include <cmath>

#include "furrow/plugin.hpp"
#include "vo/common_node.hpp"

namespace furrow::vo {
namespace {

bool usable(const msg::GroundDisplacement& d) {
  return d.confidence > 0.0 && displacement_is_finite(d);
}

}  // namespace

void CameraFusionNode::declare(Contract<Params>& c) {
  c.summary("Inverse-variance fusion of two cameras' displacements (eq. 4.10)");
  c.description(
      "Per axis (dx, dy, dtheta) the measurement with the smaller variance dominates; the fused "
      "variance is below both. Inputs are joined by equal stamps.");
  c.thesis("4.4.4, eq. 4.10");
  c.example("- id: fuse\n  type: vo.camera_fusion\n"
            "  inputs: {a: down_motion.displacement, b: front_motion.displacement}");
  c.input_policy(InputPolicy::kSync);
  c.input(kA);
  c.input(kB);
  c.output(kDisplacement);
  c.param(&Params::min_variance, "min_variance",
          "variance floor, so a perfect field cannot claim infinite weight")
      .range(0, 1)
      .unit("m^2 or rad^2");
}

msg::GroundDisplacement CameraFusionNode::fuse_pair(const msg::GroundDisplacement& a,
                                                    const msg::GroundDisplacement& b,
                                                    double min_variance) {
  msg::GroundDisplacement out;
  out.camera = a.camera + "+" + b.camera;
  const bool ua = usable(a), ub = usable(b);
  if (!ua && !ub) return out;
  if (ua != ub) {
    out = ua ? a : b;
    out.camera = a.camera + "+" + b.camera;
    return out;
  }
  auto fuse1 = [min_variance](double q1, double v1, double q2, double v2, double& q, double& v) {
    v1 = std::max(v1, min_variance);
    v2 = std::max(v2, min_variance);
    if (!(v1 + v2 > 0.0)) {  // both exact: the mean
      q = 0.5 * (q1 + q2);
      v = 0.0;
      return;
    }
    q = q1 + v1 / (v1 + v2) * (q2 - q1);  // eq. 4.10
    v = v1 * v2 / (v1 + v2);
  };
  fuse1(a.dx, a.var_dx, b.dx, b.var_dx, out.dx, out.var_dx);
  fuse1(a.dy, a.var_dy, b.dy, b.var_dy, out.dy, out.var_dy);
  fuse1(a.dtheta, a.var_dtheta, b.dtheta, b.var_dtheta, out.dtheta, out.var_dtheta);
  out.confidence = std::max(a.confidence, b.confidence);
  return out;
}

Status CameraFusionNode::open(Context& ctx) {
  ctx_ = &ctx;
  return Status::ok();
}

Status CameraFusionNode::process(const InputSet& in, OutputSet& out) {
  const msg::GroundDisplacement* a = in.get(kA);
  const msg::GroundDisplacement* b = in.get(kB);
  const bool ua = a && usable(*a), ub = b && usable(*b);
  if (!ua && !ub && !first_) ctx_->degraded("no_usable_input");
  if (ua != ub) ctx_->count("one_camera_only");
  first_ = false;
  if (!a || !b) {
    // Only reachable under a non-default policy: pass the one we have.
    const msg::GroundDisplacement empty;
    out.emit(kDisplacement, in.stamp(), fuse_pair(a ? *a : empty, b ? *b : empty, p_.min_variance));
    return Status::ok();
  }
  out.emit(kDisplacement, in.stamp(), fuse_pair(*a, *b, p_.min_variance));
  return Status::ok();
}

}  // namespace furrow::vo

FURROW_REGISTER_NODE(furrow::vo::CameraFusionNode, "vo.camera_fusion")
