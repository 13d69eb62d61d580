// SPDX-License-Identifier: Apache-2.0
#include "sim/nodes/stereo_station_node.hpp"

#include <algorithm>
#include <cmath>

#include "furrow/plugin.hpp"

namespace furrow::sim {

void StereoStationNode::declare(Contract<Params>& c) {
  c.summary("Renders the stereo station's pair of the red ball on the tractor, with a panning rig")
      .thesis("5.1, 5.2, 7.1")
      .example(
          "- id: station\n  type: sim.stereo_station\n  params: {rate_hz: 5}\n  inputs: "
          "{groundtruth: tiller.groundtruth}");
  c.input(kGroundtruth).input(kServo);
  c.output(kStereo).output(kServoOut);
  c.param(&Params::rate_hz, "rate_hz", "pair rate (stamps taken from the ground-truth input)")
      .range(0.1, 100)
      .unit("Hz");
  c.param(&Params::width, "width", "image width").range(64, 4096).unit("px");
  c.param(&Params::height, "height", "image height").range(48, 4096).unit("px");
  c.param(&Params::focal_px, "focal_px", "focal length of both rectified cameras")
      .range(10, 1e5)
      .unit("px");
  c.param(&Params::baseline_m, "baseline_m", "stereo baseline (thesis 5.2: 40 cm)")
      .range(0.01, 5)
      .unit("m");
  c.param(&Params::mount_height_m, "mount_height_m", "rig centre above the ground")
      .range(0.1, 10)
      .unit("m");
  c.param(&Params::lag_s, "lag_s", "ideal tracker's lag when no servo input is wired")
      .range(0, 10)
      .unit("s");
  c.param(&Params::servo_speed_rad_s, "servo_speed_rad_s",
          "pan slew limit when driven by the servo input")
      .range(0.01, 100)
      .unit("rad/s");
  c.param(&Params::seed, "seed", "seeds the scene clutter and sensor noise").min(0);
  c.param(&Params::draw_tractor, "draw_tractor", "draw the tractor body under the ball");
}

Status StereoStationNode::open(Context&) {
  StationParams sp;
  sp.width = p_.width;
  sp.height = p_.height;
  sp.focal_px = p_.focal_px;
  sp.baseline_m = p_.baseline_m;
  sp.mount_height_m = p_.mount_height_m;
  sp.seed = static_cast<std::uint64_t>(p_.seed);
  sp.draw_tractor = p_.draw_tractor;
  station_.emplace(sp);
  tracker_ = LaggedPanTracker(p_.lag_s);
  commanded_.reset();
  applied_.reset();
  first_stamp_.reset();
  last_render_.reset();
  index_ = 0;
  return Status::ok();
}

Status StereoStationNode::process(const InputSet& in, OutputSet& out) {
  const Timestamp t = in.stamp();
  if (const auto* s = in.get(kServo)) {
    if (!std::isfinite(s->pan_angle))
      return Status::error("non-finite servo command at " + std::to_string(t) + " ns");
    commanded_ = s->pan_angle;
  }
  const auto* pose = in.get(kGroundtruth);
  if (!pose) return Status::ok();
  if (!std::isfinite(pose->x) || !std::isfinite(pose->y) || !std::isfinite(pose->theta)) {
    return Status::error("non-finite ground truth at " + std::to_string(t) + " ns");
  }
  tracker_.add(t, pose->x, pose->y);
  if (!first_stamp_) first_stamp_ = t;
  const auto due = *first_stamp_ + from_seconds(static_cast<double>(index_) / p_.rate_hz);
  if (t < due) return Status::ok();

  msg::ServoCommand servo;
  if (commanded_) {
    const double dt = last_render_ ? to_seconds(t - *last_render_) : 0.0;
    const double start = applied_ ? *applied_ : tracker_.applied_pan(t);
    const double step = p_.servo_speed_rad_s * dt;
    applied_ = start + std::clamp(wrap_angle(*commanded_ - start), -step, step);
    servo.pan_angle = *commanded_;
  } else {
    applied_ = tracker_.applied_pan(t);
    servo.pan_angle = tracker_.commanded_pan();
  }
  servo.applied_pan_angle = *applied_;
  StationFrame f;
  f.index = index_;
  f.time_s = to_seconds(t);
  f.pan_rad = *applied_;
  f.world_T_body = world_T_body_from_planar(pose->x, pose->y, pose->theta);
  StereoImages img = station_->render(f);
  msg::ImagePair pair;
  pair.left.camera = "stereo/left";
  pair.right.camera = "stereo/right";
  pair.left.index = pair.right.index = index_;
  pair.left.image = img.left;
  pair.right.image = img.right;
  out.emit(kStereo, t, std::move(pair));
  out.emit(kServoOut, t, servo);
  last_render_ = t;
  ++index_;
  return Status::ok();
}

}  // namespace furrow::sim

FURROW_REGISTER_NODE(furrow::sim::StereoStationNode, "sim.stereo_station")
