// SPDX-License-Identifier: Apache-2.0
#include "vo/rigid_motion_node.hpp"

#include <algorithm>
#include <cmath>

#include "furrow/plugin.hpp"
#include "vo/ground_projection.hpp"

namespace furrow::vo {

void RigidMotionNode::declare(Contract<Params>& c) {
  c.summary("Ground flow field -> vehicle motion by a robust rigid fit (RANSAC + least squares)");
  c.description(
      "Fits prev = R(dtheta) cur + t over the tracks with seeded two-point RANSAC and refines on "
      "the inliers (deterministic). Drop-in alternative to vo.icr.");
  c.thesis("4.2.2, 4.4.5");
  c.example("- id: motion\n  type: vo.rigid_motion\n  params: {threshold: robust}\n"
            "  inputs: {flow: project.flow}");
  c.input(kFlow);
  c.output(kDisplacement);
  c.param(&Params::min_tracks, "min_tracks", "fewer tracks give zero motion with confidence 0")
      .range(2, 100000);
  c.param(&Params::robust_threshold, "threshold",
          "robust: inliers within robust_k robust sigmas of the residuals (LMedS hypotheses; "
          "unbiased when the flow is not rigid); fixed: within inlier_threshold",
          ParamConverter<bool, std::string>{
              [](const bool& robust) { return std::string(robust ? "robust" : "fixed"); },
              [](const std::string& s) { return s == "robust"; }})
      .choices({"robust", "fixed"});
  c.param(&Params::inlier_threshold, "inlier_threshold",
          "threshold fixed: ground residual |prev - (R cur + t)| of an inlier")
      .range(1e-6, 1)
      .unit("m");
  c.param(&Params::robust_k, "robust_k",
          "threshold robust: inliers within this many robust sigmas (median residual / 1.1774)")
      .range(1, 10);
  c.param(&Params::min_inlier_threshold, "min_inlier_threshold",
          "threshold robust: the inlier threshold is never below this")
      .range(0, 1)
      .unit("m");
  c.param(&Params::max_iterations, "max_iterations", "RANSAC iterations at most (adaptive stop)")
      .range(1, 100000);
  c.param(&Params::confidence, "ransac_confidence", "RANSAC stops at this success probability")
      .range(0.5, 0.999999);
  c.param(&Params::seed, "seed", "RANSAC seed (deterministic)").range(0, 4294967295.0);
  c.param(&Params::refine_iterations, "refine_iterations",
          "least-squares re-fit + inlier re-selection rounds")
      .range(0, 100);
  c.param(&Params::variance, "variance",
          "of_mean: uncertainty of the estimate (spread / n); sample: spread of one vector")
      .choices({"of_mean", "sample"});
  c.param(&Params::min_variance, "min_variance", "variance floor").range(0, 1).unit("m^2");
}

RigidMotionNode::RigidMotionNode(const Params& p) : p_(p) {}

Status RigidMotionNode::open(Context& ctx) {
  ctx_ = &ctx;
  return Status::ok();
}

Status RigidMotionNode::process(const InputSet& in, OutputSet& out) {
  const msg::GroundFlow& f = *in.get(kFlow);
  GroundFlow flow;
  for (const msg::Track& t : f.tracks) {
    flow.prev.emplace_back(t.prev.x, t.prev.y);
    flow.cur.emplace_back(t.cur.x, t.cur.y);
    flow.ids.push_back(t.id);
  }
  const bool first = first_field_;
  first_field_ = false;
  if (static_cast<int>(flow.prev.size()) < p_.min_tracks || !(f.confidence > 0.0)) {
    report_no_motion(*ctx_, f, flow.prev.size(), static_cast<std::size_t>(p_.min_tracks), first);
    out.emit(kDisplacement, in.stamp(), no_motion(f.camera));
    return Status::ok();
  }
  const BodyMotion m = estimate_body_motion(flow, p_);
  msg::GroundDisplacement g = no_motion(f.camera);
  if (!m.valid) {
    ctx_->degraded("fit_failed");
    out.emit(kDisplacement, in.stamp(), g);
    return Status::ok();
  }
  // Statistics over the inliers only: their per-vector displacements are in m.displacements.
  FusionParams fp;
  fp.variance = parse_variance_mode(p_.variance);
  fp.min_variance = p_.min_variance;
  const DisplacementMeasurement dm = summarize_displacements(m.displacements, fp);
  const MotionStatistics st = motion_statistics(flow.prev, flow.cur, m.dtheta, fp.variance,
                                                p_.min_variance, 1e-6);
  g.dx = m.dx;
  g.dy = m.dy;
  g.dtheta = m.dtheta;
  g.var_dx = dm.valid ? dm.variance.x() : st.var_dx;
  g.var_dy = dm.valid ? dm.variance.y() : st.var_dy;
  // Heading variance from the inlier residual, not the outliers' spread.
  const double sigma2 = m.rms_residual * m.rms_residual * 0.5;
  double spread = 0.0;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (const auto& q : flow.cur) centroid += q;
  centroid /= static_cast<double>(flow.cur.size());
  for (const auto& q : flow.cur) spread += (q - centroid).squaredNorm();
  spread *= std::max(m.inlier_ratio, 1e-9);
  g.var_dtheta = std::max(sigma2 / std::max(spread, 1e-12), p_.min_variance);
  if (fp.variance == VarianceMode::kSample) {
    g.var_dtheta *= std::max(1.0, m.inlier_ratio * static_cast<double>(flow.cur.size()));
  }
  g.confidence = std::clamp(f.confidence * m.inlier_ratio, 0.0, 1.0);
  if (!displacement_is_finite(g)) {
    ctx_->degraded("non_finite");
    g = no_motion(f.camera);
  }
  out.emit(kDisplacement, in.stamp(), g);
  return Status::ok();
}

}  // namespace furrow::vo

FURROW_REGISTER_NODE(furrow::vo::RigidMotionNode, "vo.rigid_motion")
