// SPDX-License-Identifier: Apache-2.0
#include "stereo/range_bearing_node.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "furrow/plugin.hpp"

namespace furrow::stereo {

void RangeBearingNode::declare(Contract<Params>& c) {
  c.summary("Disparity -> range, bearing (world) and their covariance; world x/y by eq. 5.13")
      .description(
          "Pinhole depth z = f B / (d + doffs) (eq. 5.12) from `calibration` (OpenCV FileStorage: "
          "P1/P2 or camera_matrix + baseline) or the focal_px/cx_px/baseline_m/doffs_px "
          "parameters, or a fitted `range_curve` (YAML: model inverse|poly2, coefficients [3], "
          "disparity_min, disparity_max, optional sigma_disparity). Invalid measurements are "
          "emitted with valid = false and counted by reason.")
      .thesis("5.1, 5.4, 5.5, eq. 5.12-5.13")
      .input_policy(InputPolicy::kLatest)
      .example(
          "- id: range\n  type: stereo.range_bearing\n  params: {calibration: calib/stereo.yaml}\n"
          "  inputs: {tag: match.tag, servo: camera.servo}");
  c.input(kTag);
  c.input(kServo);
  c.output(kRange);
  c.param(&Params::calibration, "calibration",
          "stereo calibration YAML (relative to the graph folder); empty = use the parameters below");
  c.param(&Params::focal_px, "focal_px", "focal length f (without calibration file)").unit("px").min(1);
  c.param(&Params::cx_px, "cx_px", "principal point column of the left camera").unit("px");
  c.param(&Params::baseline_m, "baseline_m", "baseline B (thesis: 0.40)").unit("m").range(1e-3, 100);
  c.param(&Params::doffs_px, "doffs_px", "cx_right - cx_left (0 for OpenCV-rectified pairs)").unit("px");
  c.param(&Params::range_curve, "range_curve",
          "fitted depth-vs-disparity curve YAML (thesis 5.5); empty = pinhole model");
  c.param(&Params::sigma_disparity, "sigma_disparity",
          "disparity standard deviation at NCC score 1 (divided by the score); default: the "
          "simulated station's, measured against ground truth").unit("px").range(1e-3, 20);
  c.param(&Params::sigma_u, "sigma_u",
          "standard deviation of the tag centre column; default: the simulated station's")
      .unit("px").range(0, 50);
  c.param(&Params::sigma_pan, "sigma_pan",
          "standard deviation of the pan angle: 0 for a recorded (measured) angle, the servo's "
          "positioning error for the tracker's estimate (live)").unit("rad").range(0, 1);
  c.param(&Params::min_confidence, "min_confidence", "tags below this confidence give no range").range(0, 1);
  c.param(&Params::min_range, "min_range", "nearer results are rejected").unit("m").range(0, 1e3);
  c.param(&Params::max_range, "max_range", "farther results are rejected (thesis: 15 m usable)").unit("m").range(0, 1e4);
  c.param(&Params::station_x, "station_x", "station position in the world (thesis: the field corner)").unit("m");
  c.param(&Params::station_y, "station_y", "station position in the world").unit("m");
  c.param(&Params::station_theta, "station_theta", "rotation of the station frame in the world (0: pan and bearing as in eq. 5.13)").unit("rad");
  c.param(&Params::pan, "pan",
          "pan angle of eq. 5.13 from the servo packet: applied (the angle it reports having "
          "reached) or commanded (the target sent, all a servo without read-back tells: the thesis)")
      .choices({"applied", "commanded"});
}

Status RangeBearingNode::open(Context& ctx) {
  ctx_ = &ctx;
  calib_.focal_px = p_.focal_px;
  calib_.cx_px = p_.cx_px;
  calib_.baseline_m = p_.baseline_m;
  calib_.doffs_px = p_.doffs_px;
  const auto resolve = [&](const std::string& path) { return ctx.resolve_path(path).string(); };
  std::string error;
  if (!p_.calibration.empty()) {
    auto c = load_stereo_calibration(resolve(p_.calibration), &error);
    if (!c) return Status::error("parameter calibration: " + error);
    calib_ = *c;
  }
  if (!p_.range_curve.empty()) {
    curve_ = load_range_curve(resolve(p_.range_curve), &error);
    if (!curve_) return Status::error("parameter range_curve: " + error);
  }
  if (p_.max_range <= p_.min_range) return Status::error("parameter max_range must exceed min_range");
  return Status::ok();
}

msg::RangeBearing RangeBearingNode::measure(const msg::TagObservation& tag, double pan,
                                            std::string* reason) const {
  msg::RangeBearing m;
  m.station_x = p_.station_x;
  m.station_y = p_.station_y;
  m.station_theta = p_.station_theta;
  const auto fail = [&](const char* why) {
    if (reason) *reason = why;
    return m;
  };
  if (!tag.found) return fail("no_tag");
  if (!(tag.confidence >= p_.min_confidence)) return fail("low_confidence");
  if (!std::isfinite(tag.disparity) || !(tag.disparity > 0.0)) return fail("bad_disparity");
  RangeBearingInput in;
  in.disparity = tag.disparity;
  in.u_left = tag.left_px.x;
  in.u_right = tag.right_px.x;
  in.pan_rad = pan;
  double sd = curve_ && curve_->sigma_disparity ? *curve_->sigma_disparity : p_.sigma_disparity;
  in.sigma_disparity = sd / std::clamp(tag.match_score, 0.25, 1.0);
  in.sigma_u = p_.sigma_u;
  in.sigma_pan = p_.sigma_pan;
  const RangeBearingResult r =
      range_bearing(calib_, in, curve_ ? &*curve_ : nullptr, p_.min_range, p_.max_range);
  if (!r.valid) return fail(r.reason == "disparity <= 0" ? "bad_disparity" : "out_of_range");
  if (r.range < p_.min_range || r.range > p_.max_range) return fail("out_of_range");
  m.valid = true;
  m.range = r.range;
  m.bearing = wrap_angle(r.bearing + p_.station_theta);
  m.covariance = r.covariance;
  const double c = std::cos(p_.station_theta), s = std::sin(p_.station_theta);
  m.world_x = p_.station_x + c * r.world_x - s * r.world_y;
  m.world_y = p_.station_y + s * r.world_x + c * r.world_y;
  return m;
}

Status RangeBearingNode::process(const InputSet& in, OutputSet& out) {
  const msg::TagObservation* tag = in.get(kTag);
  const msg::ServoCommand* servo = in.get(kServo);
  std::string reason;
  msg::RangeBearing m;
  if (tag) {
    const double pan = !servo                  ? tag->pan_angle
                       : p_.pan == "commanded" ? servo->pan_angle
                                               : servo->applied_pan_angle;
    m = measure(*tag, pan, &reason);
  }
  if (!m.valid) ctx_->count(reason.empty() ? "invalid" : reason);
  out.emit(kRange, in.stamp(), m);
  return Status::ok();
}

}  // namespace furrow::stereo

FURROW_REGISTER_NODE(furrow::stereo::RangeBearingNode, "stereo.range_bearing")
