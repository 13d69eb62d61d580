// SPDX-License-Identifier: Apache-2.0
#include "vo/icr_node.hpp"

#include <algorithm>
#include <cmath>

#include "furrow/plugin.hpp"

namespace furrow::vo {

void IcrNode::declare(Contract<Params>& c) {
  c.summary("Ground flow field -> vehicle motion via the instantaneous centre of rotation");
  c.description(
      "Every flow vector of a rigid planar motion has the ICR on its perpendicular bisector; "
      "pairwise bisector geometry gives the heading change (median over pairs) and the median of "
      "prev - R(dtheta) cur the translation. Stays finite and continuous when driving straight "
      "(ICR at infinity).");
  c.thesis("4.2.2, 4.4.5");
  c.example("- id: motion\n  type: vo.icr\n  inputs: {flow: project.flow}");
  c.input(kFlow);
  c.output(kDisplacement);
  c.param(&Params::heading, "heading",
          "bisector: median of per-pair angles (finite through straight driving); thesis: median "
          "chord / distance to the ICR median (0 when driving straight); lateral_gradient: slope "
          "of the lateral displacement along the forward axis (robust fit; first-order blind to "
          "camera roll, pitch and height changes, which bend the bisectors)")
      .choices({"bisector", "thesis", "lateral_gradient"});
  c.param(&Params::compensate_scale, "compensate_scale",
          "estimate the flow's scale (camera height change between the frames: median ratio of "
          "pair distances) and remove it before the bisectors, which otherwise read it as "
          "rotation; the rotation of the rest is unchanged");
  c.param(&Params::min_tracks, "min_tracks", "fewer tracks give zero motion with confidence 0")
      .range(2, 100000);
  c.param(&Params::max_pairs, "max_pairs", "vector pairs used; beyond, a seeded random subset")
      .range(1, 10000000);
  c.param(&Params::seed, "seed", "seed of the pair subset (deterministic)").range(0, 4294967295.0);
  c.param(&Params::min_separation, "min_separation",
          "pairs whose bisectors nearly coincide (midpoint distance below this share of the point "
          "spread) are skipped")
      .range(0, 1);
  c.param(&Params::min_crossing_sin, "min_crossing_sin",
          "bisectors crossing at a smaller sine add no point to the ICR cloud")
      .range(0, 1);
  c.param(&Params::min_rotation_for_centre, "min_rotation_for_centre",
          "below this heading change the ICR is reported at infinity")
      .range(0, 1)
      .unit("rad");
  c.param(&Params::variance, "variance",
          "of_mean: uncertainty of the estimate (spread / n); sample: spread of one vector (the "
          "thesis' per-frame uncertainty)")
      .choices({"of_mean", "sample"});
  c.param(&Params::min_variance, "min_variance", "variance floor").range(0, 1).unit("m^2");
}

IcrNode::IcrNode(const Params& p) : p_(p), icr_(p) {
  icr_.want_centre = p.heading == "thesis";  // only the thesis heading reads the centre
}

Status IcrNode::open(Context& ctx) {
  ctx_ = &ctx;
  return Status::ok();
}

Status IcrNode::process(const InputSet& in, OutputSet& out) {
  const msg::GroundFlow& f = *in.get(kFlow);
  std::vector<Eigen::Vector2d> prev, cur;
  prev.reserve(f.tracks.size());
  cur.reserve(f.tracks.size());
  for (const msg::Track& t : f.tracks) {
    prev.emplace_back(t.prev.x, t.prev.y);
    cur.emplace_back(t.cur.x, t.cur.y);
  }
  const bool first = first_field_;
  first_field_ = false;
  if (static_cast<int>(prev.size()) < p_.min_tracks || !(f.confidence > 0.0)) {
    report_no_motion(*ctx_, f, prev.size(), static_cast<std::size_t>(p_.min_tracks), first);
    out.emit(kDisplacement, in.stamp(), no_motion(f.camera));
    return Status::ok();
  }
  // The body motion maps current ground points onto previous ones: prev = R cur + t.
  const IcrEstimate e = estimate_icr(cur, prev, icr_);
  if (e.scale != 1.0) {
    // The rest of the estimate (translation, statistics) is about the scale-free motion.
    for (Eigen::Vector2d& c : cur) c = e.scale_centre + e.scale * (c - e.scale_centre);
  }
  double dtheta = e.dtheta;
  if (p_.heading == "thesis") dtheta = e.centre_valid ? e.dtheta_thesis : 0.0;
  bool recompute_translation = p_.heading == "thesis";
  if (p_.heading == "lateral_gradient" && e.valid) {
    // Spread floor: 2 % of the footprint's extent along x, so a line of points gives no slope.
    double lo = cur.front().x(), hi = lo;
    for (const auto& c : cur) {
      lo = std::min(lo, c.x());
      hi = std::max(hi, c.x());
    }
    const LateralHeading lh = heading_from_lateral_gradient(cur, prev, 0.02 * (hi - lo) + 1e-9);
    if (lh.valid) {
      dtheta = lh.dtheta;
      recompute_translation = true;
    } else {
      ctx_->count("lateral_gradient_fallback");
    }
  }
  Eigen::Vector2d t = e.translation;
  if (recompute_translation) {
    // Translation consistent with the heading actually used.
    std::vector<Eigen::Vector2d> d;
    const double c = std::cos(dtheta), s = std::sin(dtheta);
    FusionParams fp;
    for (std::size_t i = 0; i < prev.size(); ++i) {
      d.push_back(prev[i] - Eigen::Vector2d(c * cur[i].x() - s * cur[i].y(),
                                            s * cur[i].x() + c * cur[i].y()));
    }
    t = summarize_displacements(d, fp).value;
  }
  msg::GroundDisplacement g = no_motion(f.camera);
  if (!e.valid || !std::isfinite(dtheta) || !t.allFinite()) {
    // No vector moved: the vehicle stood still (if the tracks are there, that is information).
    if (!e.valid && e.vectors == 0 && !prev.empty()) {
      g.confidence = f.confidence;
      g.var_dx = g.var_dy = std::max(p_.min_variance, 1e-12);
      g.var_dtheta = g.var_dx;
    } else {
      ctx_->degraded(e.valid ? "non_finite" : "no_estimate");
    }
    out.emit(kDisplacement, in.stamp(), g);
    return Status::ok();
  }
  const MotionStatistics st = motion_statistics(prev, cur, dtheta, parse_variance_mode(p_.variance),
                                                p_.min_variance, 1e-6);
  g.dx = t.x();
  g.dy = t.y();
  g.dtheta = dtheta;
  g.var_dx = st.var_dx;
  g.var_dy = st.var_dy;
  g.var_dtheta = st.var_dtheta;
  g.confidence = std::clamp(f.confidence, 0.0, 1.0);
  if (!displacement_is_finite(g)) {
    ctx_->degraded("non_finite");
    g = no_motion(f.camera);
  }
  out.emit(kDisplacement, in.stamp(), g);
  return Status::ok();
}

}  // namespace furrow::vo

FURROW_REGISTER_NODE(furrow::vo::IcrNode, "vo.icr")
