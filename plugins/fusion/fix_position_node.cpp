// SPDX-License-Identifier: Apache-2.0
#include "fusion/fix_position_node.hpp"

#include <cmath>

#include "furrow/plugin.hpp"
#include "fusion/ekf.hpp"
#include "fusion/ekf_node.hpp"

namespace furrow::fusion {

void FixPositionNode::declare(Contract<Params>& c) {
  c.summary("Range-bearing fix -> world position (stereo station alone, eq. 5.13)");
  c.description(
      "Inverts each valid fix to the tag position with covariance J R J^T; heading unknown "
      "(theta 0, variance pi^2/3). Counters: positions, no_fix, bad_measurement.");
  c.example(
      "- id: stereo_position\n"
      "  type: fusion.fix_position\n"
      "  inputs: {fix: range_bearing.range}\n");
  c.thesis("5.5, eq. 5.13");
  c.input(kFix);
  c.output(kPose);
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
}

furrow::Status FixPositionNode::open(Context& ctx) {
  ctx_ = &ctx;
  return furrow::Status::ok();
}

furrow::Status FixPositionNode::process(const InputSet& in, OutputSet& out) {
  const msg::RangeBearing& fix = *in.get(kFix);
  if (!fix.valid) {
    ctx_->count("no_fix");
    return furrow::Status::ok();
  }
  const RangeBearingMeasurement z =
      to_measurement(fix, StationPose{p_.station_x, p_.station_y, p_.station_theta},
                     p_.station_source == "message");
  if (validate_measurement(z) != Status::kOk) {
    ctx_->count("bad_measurement");
    return furrow::Status::ok();
  }
  const double angle = z.bearing + z.station.theta;
  const double c = std::cos(angle), s = std::sin(angle);
  Eigen::Matrix2d J;
  J << c, -z.range * s, s, z.range * c;
  msg::Pose2D pose;
  pose.x = z.station.x + z.range * c;
  pose.y = z.station.y + z.range * s;
  pose.theta = 0.0;
  pose.covariance.setZero();
  pose.covariance.topLeftCorner<2, 2>() = J * z.covariance * J.transpose();
  pose.covariance(2, 2) = M_PI * M_PI / 3.0;
  pose.degraded = false;
  ctx_->count("positions");
  out.emit(kPose, in.stamp(), pose);
  return furrow::Status::ok();
}

}  // namespace furrow::fusion

FURROW_REGISTER_NODE(furrow::fusion::FixPositionNode, "fusion.fix_position")
