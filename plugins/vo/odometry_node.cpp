// SPDX-License-Identifier: Apache-2.0
#include "vo/odometry_node.hpp"

#include <cmath>

#include "furrow/plugin.hpp"
#include "vo/common_node.hpp"

namespace furrow::vo {
namespace {

IntegrationModel model_of(const std::string& s) {
  if (s == "midpoint") return IntegrationModel::kMidpoint;
  if (s == "exact_arc") return IntegrationModel::kExactArc;
  return IntegrationModel::kThesis;
}

}  // namespace

void OdometryNode::declare(Contract<Params>& c) {
  c.summary("Integrates body displacements into a world pose with covariance (eq. 4.6)");
  c.description(
      "P' = F P F^T + G Q G^T with Q from the input variances. Zero-confidence inputs leave the "
      "pose unchanged (a pose is still emitted at their stamp); the pose is never NaN.");
  c.thesis("4.3.2, eq. 4.6");
  c.example("- id: odom\n  type: vo.odometry\n  params: {model: se2}\n"
            "  inputs: {displacement: motion.displacement}");
  // `start` first: at equal stamps the merge policy delivers the lower port first, so a start
  // pose stamped with the first frame is applied before that frame's (empty) displacement.
  c.input(kStart);
  c.input(kDisplacement);
  c.output(kPose);
  c.output(kIncrement);
  c.param(&Params::model, "model",
          "se2: exact composition of (dx, dy, dtheta); thesis: eq. 4.6 on (dD, dtheta); midpoint: "
          "move along theta + dtheta/2; exact_arc: arc chord along theta + dtheta/2")
      .choices({"se2", "thesis", "midpoint", "exact_arc"});
  c.param(&Params::initial_pose, "initial_pose", "start pose [x m, y m, theta rad] in the world")
      .size(3)
      .unit("m, m, rad");
  c.param(&Params::initial_std, "initial_std", "start pose standard deviations [x, y, theta]")
      .size(3)
      .min(0)
      .unit("m, m, rad");
  c.param(&Params::degraded_after, "degraded_after",
          "zero-confidence inputs in a row after which the pose is flagged degraded")
      .range(1, 1000000);
}

OdometryNode::OdometryNode(const Params& p)
    : p_(p),
      integrator_(model_of(p.model)),
      se2_(p.model == "se2"),
      arc_length_(p.model == "exact_arc") {}

Status OdometryNode::open(Context& ctx) {
  ctx_ = &ctx;
  for (double v : p_.initial_pose) {
    if (!std::isfinite(v)) return Status::error("initial_pose must be finite");
  }
  Pose2D start{p_.initial_pose[0], p_.initial_pose[1], wrap_angle(p_.initial_pose[2])};
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 3; ++i) cov(i, i) = p_.initial_std[i] * p_.initial_std[i];
  integrator_.reset(start, cov);
  return Status::ok();
}

void OdometryNode::emit_pose(Timestamp stamp, OutputSet& out) {
  msg::Pose2D pose;
  pose.x = integrator_.pose().x;
  pose.y = integrator_.pose().y;
  pose.theta = integrator_.pose().theta;
  pose.covariance = integrator_.covariance();
  pose.degraded = blind_ >= p_.degraded_after;
  out.emit(kPose, stamp, pose);
}

Status OdometryNode::process(const InputSet& in, OutputSet& out) {
  if (const msg::Pose2D* start = in.get(kStart)) {
    if (started_ || moved_) return Status::ok();
    if (!std::isfinite(start->x) || !std::isfinite(start->y) || !std::isfinite(start->theta) ||
        !start->covariance.allFinite()) {
      ctx_->warning("non-finite start pose ignored");
      return Status::ok();
    }
    integrator_.reset(Pose2D{start->x, start->y, wrap_angle(start->theta)}, start->covariance);
    started_ = true;
    return Status::ok();
  }
  const msg::GroundDisplacement* dp = in.get(kDisplacement);
  if (!dp) return Status::ok();
  const msg::GroundDisplacement& d = *dp;
  const Timestamp stamp = in.stamp();
  if (has_prev_ && stamp <= prev_stamp_) {
    ctx_->warning("displacement at " + std::to_string(stamp) +
                  " ns is not after the previous one (" + std::to_string(prev_stamp_) +
                  " ns): rejected");
    ctx_->count("out_of_order");
    return Status::ok();
  }
  const double dt = has_prev_ ? to_seconds(stamp - prev_stamp_) : 0.0;
  has_prev_ = true;
  prev_stamp_ = stamp;

  msg::MotionIncrement inc;
  inc.dt = dt;
  const bool finite = displacement_is_finite(d);
  if (!finite) {
    ctx_->warning("non-finite displacement at " + std::to_string(stamp) + " ns: ignored");
    ctx_->count("non_finite");
  }
  if (!finite || !(d.confidence > 0.0)) {
    ++blind_;
    if (finite) ctx_->count("zero_confidence");
    emit_pose(stamp, out);
    out.emit(kIncrement, stamp, inc);
    return Status::ok();
  }
  blind_ = 0;
  moved_ = true;
  const double chord = std::copysign(std::hypot(d.dx, d.dy), d.dx);
  double ds = chord;
  if (arc_length_ && std::abs(d.dtheta) > 1e-9) {
    ds = chord * (0.5 * d.dtheta) / std::sin(0.5 * d.dtheta);
  }
  inc.d_distance = ds;
  inc.d_theta = d.dtheta;
  // dD is dominated by dx (forward), its variance by var_dx (first order: dD ~ dx).
  inc.covariance << std::max(d.var_dx, 0.0), 0.0, 0.0, std::max(d.var_dtheta, 0.0);
  inc.confidence = std::min(1.0, d.confidence);
  bool ok = false;
  if (se2_) {
    Eigen::Matrix3d q = Eigen::Matrix3d::Zero();
    q(0, 0) = std::max(d.var_dx, 0.0);
    q(1, 1) = std::max(d.var_dy, 0.0);
    q(2, 2) = std::max(d.var_dtheta, 0.0);
    ok = integrator_.integrate_body(Eigen::Vector3d(d.dx, d.dy, d.dtheta), q);
  } else {
    ok = integrator_.integrate(OdometryIncrement{ds, d.dtheta, inc.covariance});
  }
  if (!ok) {
    ctx_->count("rejected");
    inc = msg::MotionIncrement{};
    inc.dt = dt;
  }
  emit_pose(stamp, out);
  out.emit(kIncrement, stamp, inc);
  return Status::ok();
}

}  // namespace furrow::vo

FURROW_REGISTER_NODE(furrow::vo::OdometryNode, "vo.odometry")
