// SPDX-License-Identifier: Apache-2.0
#include "fusion/gate_node.hpp"

#include <Eigen/Cholesky>
#include <cmath>

#include "furrow/plugin.hpp"
#include "fusion/ekf_node.hpp"

namespace furrow::fusion {

GateDecision judge_fix(const RangeBearingMeasurement& z, const Eigen::Vector3d& pose,
                       const Eigen::Matrix3d& covariance, const Gate& gate, double min_range) {
  GateDecision d;
  if (validate_measurement(z) != Status::kOk) {
    d.reason = "bad_measurement";
    return d;
  }
  if (!pose.allFinite() || !covariance.allFinite()) {
    d.reason = "bad_prediction";
    return d;
  }
  const double dx = pose(0) - z.station.x;
  const double dy = pose(1) - z.station.y;
  if (!(z.range >= min_range) || std::hypot(dx, dy) < min_range) {  // measured or predicted
    d.reason = "small_range";
    return d;
  }
  const Eigen::Vector2d h = measurement_model(pose, z.station);
  const Matrix23d H = measurement_jacobian(pose, z.station);
  Eigen::Vector2d v(z.range - h(0), wrap_angle(z.bearing - h(1)));
  Eigen::Matrix2d S = H * covariance * H.transpose() + z.covariance;
  S = 0.5 * (S + S.transpose());
  const Eigen::LLT<Eigen::Matrix2d> llt(S);
  if (llt.info() != Eigen::Success) {
    d.reason = "numerical_rejected";
    return d;
  }
  const double nis = v.dot(llt.solve(v));
  if (!std::isfinite(nis)) {
    d.reason = "numerical_rejected";
    return d;
  }
  GateQuery q;
  q.innovation = v;
  q.innovation_covariance = S;
  q.nis = nis;
  q.dof = 2;
  d.judged = true;
  d.nis = nis;
  d.accepted = gate.accept(q);
  return d;
}

void GateNode::declare(Contract<Params>& c) {
  c.summary("Validation gate on range-bearing fixes against a predicted pose (NIS, eq. 6.10)");
  c.description(
      "Forwards a fix on `fix` when its normalized innovation squared against the newest "
      "`prediction` passes the gate, else on `rejected`. fusion.ekf has the same gate inside "
      "(param `gate`), which sees the prediction at the fix's exact time; use this node when "
      "the gating must be visible in the graph, and set the EKF's gate to none. Counters: "
      "accepted, gate_rejected, no_prediction, stale_prediction, bad_measurement, "
      "bad_prediction, small_range, numerical_rejected, no_fix.");
  c.example(
      "- id: gate\n"
      "  type: fusion.gate\n"
      "  params: {gate: chi_square, gate_probability: 0.95}\n"
      "  inputs:\n"
      "    fix: range_bearing.range\n"
      "    prediction: {from: ekf.pose, feedback: true}\n");
  c.thesis("6.0.4, eq. 6.9-6.10");
  c.input_policy(InputPolicy::kLatest);
  c.input(kFixIn);
  c.input(kPrediction);
  c.output(kFixOut);
  c.output(kRejected);
  c.output(kNis);
  declare_gate_params(c);
  c.param(&Params::station_x, "station_x", "stereo station x in the world")
      .unit("m")
      .range(-1e4, 1e4);
  c.param(&Params::station_y, "station_y", "stereo station y in the world")
      .unit("m")
      .range(-1e4, 1e4);
  c.param(&Params::station_theta, "station_theta",
          "world direction of bearing zero (0 for stereo.range_bearing, world-frame bearing)")
      .unit("rad")
      .range(-M_PI, M_PI);
  c.param(&Params::station_source, "station_source",
          "params: station_x/y/theta above; message: station_x/y carried by each RangeBearing "
          "(bearing taken as world-frame)")
      .choices({"params", "message"});
  c.param(&Params::min_range, "min_range",
          "fixes whose measured or predicted range is below this are dropped (bearing undefined)")
      .unit("m")
      .range(1e-6, 100.0);
  c.param(&Params::max_prediction_age, "max_prediction_age",
          "a prediction older than this (relative to the fix) counts as missing")
      .unit("s")
      .range(0.0, 3600.0);
  c.param(&Params::pass_without_prediction, "pass_without_prediction",
          "forward fixes while there is no (fresh) prediction; false drops them to `rejected`");
}

furrow::Status GateNode::open(Context& ctx) {
  ctx_ = &ctx;
  std::string error;
  gate_ = make_gate_from_params(p_, &error);
  if (!gate_) return furrow::Status::error(error);
  station_ = StationPose{p_.station_x, p_.station_y, p_.station_theta};
  return furrow::Status::ok();
}

furrow::Status GateNode::process(const InputSet& in, OutputSet& out) {
  const Packet* fix_packet = in.packet(kFixIn);
  if (!fix_packet) return furrow::Status::ok();
  const msg::RangeBearing& fix = fix_packet->get<msg::RangeBearing>();
  if (!fix.valid) {
    ctx_->count("no_fix");
    return furrow::Status::ok();
  }
  const Packet* pred_packet = in.packet(kPrediction);
  const bool fresh =
      pred_packet && in.stamp() - pred_packet->stamp() <= from_seconds(p_.max_prediction_age);
  if (!fresh) {
    ctx_->count(pred_packet ? "stale_prediction" : "no_prediction");
    if (p_.pass_without_prediction) {
      out.emit(kFixOut, *fix_packet);
    } else {
      out.emit(kRejected, *fix_packet);
    }
    return furrow::Status::ok();
  }
  const msg::Pose2D& pose = pred_packet->get<msg::Pose2D>();
  const GateDecision d =
      judge_fix(to_measurement(fix, station_, p_.station_source == "message"),
                Eigen::Vector3d(pose.x, pose.y, pose.theta), pose.covariance, *gate_, p_.min_range);
  if (!d.judged) {
    ctx_->count(d.reason);
    out.emit(kRejected, *fix_packet);
    return furrow::Status::ok();
  }
  out.emit(kNis, in.stamp(), msg::Scalar{d.nis});
  if (d.accepted) {
    ctx_->count("accepted");
    out.emit(kFixOut, *fix_packet);
  } else {
    ctx_->count("gate_rejected");
    out.emit(kRejected, *fix_packet);
  }
  return furrow::Status::ok();
}

}  // namespace furrow::fusion

FURROW_REGISTER_NODE(furrow::fusion::GateNode, "fusion.gate")
