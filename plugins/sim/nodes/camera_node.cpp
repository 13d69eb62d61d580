// SPDX-License-Identifier: Apache-2.0
#include "sim/nodes/camera_node.hpp"

#include <cmath>
#include <filesystem>

#include "furrow/plugin.hpp"
#include "sim/nodes/scene.hpp"

namespace furrow::sim {

void CameraNode::declare(Contract<Params>& c) {
  c.summary("Renders the downward or forward camera over a ground texture at the input's stamp")
      .thesis("4.3.1, 4.4.1, 7.1")
      .example(
          "- id: down_cam\n  type: sim.camera\n  params: {preset: tractor, width: 320, height: "
          "240}\n  inputs: {state: tiller.state}");
  c.input(kState).input(kPose);
  c.output(kImage);
  c.param(&Params::preset, "preset",
          "camera and mounting: tractor (down, 0.75 m ahead, 0.60 m high), rover (down, 0.50 m), "
          "forward (1.0 m high, tilted to meet the ground 3 m ahead)")
      .choices({"tractor", "rover", "forward"});
  c.param(&Params::camera, "camera",
          "stream name put on the frames; empty = down or front by preset");
  c.param(&Params::width, "width", "frame width; 0 = preset (640), intrinsics scaled")
      .range(0, 4096)
      .unit("px");
  c.param(&Params::height, "height", "frame height; 0 = preset (480)").range(0, 4096).unit("px");
  c.param(&Params::texture, "texture",
          "procedural (tilled soil), cut_grass (low texture) or a grey image path");
  c.param(&Params::texel_size_m, "texel_size_m", "ground size of one texture texel")
      .range(1e-4, 0.1)
      .unit("m");
  c.param(&Params::seed, "seed", "seeds texture, vibration and sensor noise").min(0);
  c.param(&Params::rate_hz, "rate_hz", "render rate; 0 = one frame per input packet")
      .range(0, 1000)
      .unit("Hz");
  c.param(&Params::vibration, "vibration",
          "engine/terrain vibration of the body (height, roll, pitch)");
  c.param(&Params::exposure_time_s, "exposure_time_s", "exposure (motion blur length)")
      .range(0, 0.1)
      .unit("s");
  c.param(&Params::read_noise_dn, "read_noise_dn", "sensor read noise std").range(0, 50).unit("DN");
  c.param(&Params::gain_drift, "gain_drift", "peak relative slow auto-exposure drift").range(0, 1);
  c.param(&Params::vignetting, "vignetting", "relative fall-off at the corners").range(0, 1);
  c.param(&Params::cloud_cover, "cloud_cover", "share of the ground under moving cloud shadow")
      .range(0, 1);
  c.param(&Params::shadow_strength, "shadow_strength", "the vehicle's own shadow (0 = none)")
      .range(0, 1);
}

Status CameraNode::open(Context& ctx) {
  CameraSetup setup;
  std::string err;
  if (!make_camera_setup(p_.preset, p_.width, p_.height, setup, &err)) return Status::error(err);
  std::string tex = p_.texture;
  if (tex != "procedural" && tex != "soil" && tex != "cut_grass") {
    std::error_code ec;
    if (std::filesystem::path(tex).is_relative() && !std::filesystem::exists(tex, ec) &&
        std::filesystem::exists(ctx.graph_dir() / tex, ec)) {
      tex = (ctx.graph_dir() / tex).string();
    }
  }
  const auto seed = static_cast<std::uint64_t>(p_.seed);
  auto texture = make_texture(tex, seed, p_.texel_size_m, &err);
  if (!texture) return Status::error("texture: " + err);
  RealismParams r;
  r.exposure_time_s = p_.exposure_time_s;
  r.read_noise_dn = p_.read_noise_dn;
  r.gain_drift = p_.gain_drift;
  r.vignetting = p_.vignetting;
  r.cloud_cover = p_.cloud_cover;
  r.shadow_strength = p_.shadow_strength;
  renderer_ = std::make_unique<GroundCameraRenderer>(setup, std::move(texture), r, seed);
  if (p_.vibration) vibration_.emplace(VibrationParams{}, seed + 1);
  name_ = p_.camera.empty() ? default_camera_name(p_.preset) : p_.camera;
  index_ = 0;
  first_stamp_.reset();
  return Status::ok();
}

Status CameraNode::process(const InputSet& in, OutputSet& out) {
  FrameState f;
  const Timestamp t = in.stamp();
  if (const auto* s = in.get(kState)) {
    if (!std::isfinite(s->x) || !std::isfinite(s->y) || !std::isfinite(s->theta)) {
      return Status::error("non-finite state at " + std::to_string(t) + " ns");
    }
    f.world_T_body = world_T_body_from_planar(s->x, s->y, s->theta);
    f.forward_speed_m_s = s->v_forward;
    f.lateral_speed_m_s = s->v_lateral;
    f.yaw_rate_rad_s = s->yaw_rate;
  } else if (const auto* p = in.get(kPose)) {
    if (!std::isfinite(p->x) || !std::isfinite(p->y) || !std::isfinite(p->theta)) {
      return Status::error("non-finite pose at " + std::to_string(t) + " ns");
    }
    f.world_T_body = world_T_body_from_planar(p->x, p->y, p->theta);
  } else {
    return Status::ok();
  }
  if (p_.rate_hz > 0) {
    if (!first_stamp_) first_stamp_ = t;
    const auto due = *first_stamp_ + from_seconds(static_cast<double>(index_) / p_.rate_hz);
    if (t < due) return Status::ok();
  }
  f.index = index_;
  f.time_s = to_seconds(t);
  if (vibration_) f.perturbation = vibration_->at(f.time_s);
  msg::ImageFrame frame;
  frame.camera = name_;
  frame.index = index_;
  frame.image = renderer_->render(f);
  out.emit(kImage, t, std::move(frame));
  ++index_;
  return Status::ok();
}

}  // namespace furrow::sim

FURROW_REGISTER_NODE(furrow::sim::CameraNode, "sim.camera")
