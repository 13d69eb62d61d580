// SPDX-License-Identifier: Apache-2.0
#include "sim/nodes/scene.hpp"

#include <cmath>

namespace furrow::sim {

PlanarPose axle_pose(const PowerTillerParams& params, const State& s) {
  const double lf = params.cg_ahead_of_axle;
  return {s.x - lf * std::cos(s.theta), s.y - lf * std::sin(s.theta), wrap_angle(s.theta)};
}

State state_at_axle_pose(const PowerTillerParams& params, const PlanarPose& p) {
  State s;
  const double lf = params.cg_ahead_of_axle;
  s.x = p.x + lf * std::cos(p.theta);
  s.y = p.y + lf * std::sin(p.theta);
  s.theta = p.theta;
  return s;
}

void axle_twist(const PowerTillerParams& params, const State& s, double& forward, double& lateral,
                double& yaw_rate) {
  // v_axle = v_P + r z x (axle - P), axle - P = (-Lf, 0) in the body frame.
  forward = s.u;
  lateral = s.v - s.r * params.cg_ahead_of_axle;
  yaw_rate = s.r;
}

std::string default_camera_name(const std::string& preset) {
  return preset == "forward" ? "front" : "down";
}

bool make_camera_setup(const std::string& preset, int width, int height, CameraSetup& setup,
                       std::string* error) {
  if (preset == "rover") {
    setup = rover_downward_setup(width > 0 ? width : 640, height > 0 ? height : 480);
    return true;
  }
  if (preset == "tractor") {
    setup = tractor_downward_setup();
  } else if (preset == "forward") {
    setup = forward_tilted_setup();
  } else {
    if (error)
      *error = "unknown camera preset '" + preset + "' (expected tractor, rover or forward)";
    return false;
  }
  if ((width > 0 && width != setup.camera.width()) ||
      (height > 0 && height != setup.camera.height())) {
    const CameraModel& c = setup.camera;
    const int w = width > 0 ? width : c.width();
    const int h = height > 0 ? height : c.height();
    // Same field of view: focal lengths scale with the width, principal point stays centred.
    const double s = static_cast<double>(w) / c.width();
    setup.camera =
        CameraModel(w, h, c.fx() * s, c.fy() * s, 0.5 * (w - 1), 0.5 * (h - 1), c.distortion());
  }
  return true;
}

std::shared_ptr<const GroundTexture> make_texture(const std::string& spec, std::uint64_t seed,
                                                  double texel_size_m, std::string* error) {
  const double texel = texel_size_m > 0 ? texel_size_m : 0.001;
  if (spec == "procedural" || spec == "soil" || spec == "cut_grass") {
    ProceduralTextureParams p;
    p.seed = seed;
    p.texel_size_m = texel;
    p.surface = spec == "cut_grass" ? SurfaceKind::kCutGrass : SurfaceKind::kSoil;
    return std::make_shared<ProceduralGroundTexture>(p);
  }
  ImageTextureParams p;
  p.seed = seed;
  p.texel_size_m = texel;
  std::string e;
  auto t = ImageGroundTexture::load(spec, p, &e);
  if (!t) {
    if (error) *error = e.empty() ? ("cannot read texture image '" + spec + "'") : e;
    return nullptr;
  }
  return t;
}

double pan_towards(double x, double y) { return wrap_angle(std::atan2(y, x) - M_PI / 2); }

void LaggedPanTracker::add(std::int64_t t_ns, double x, double y) {
  history_.push_back({t_ns, x, y});
  // Keep a second more than the lag.
  while (history_.size() > 2 && history_[1].t < t_ns - lag_ns_ - 1'000'000'000)
    history_.pop_front();
}

double LaggedPanTracker::commanded_pan() const {
  return pan_towards(history_.back().x, history_.back().y);
}

double LaggedPanTracker::applied_pan(std::int64_t t_ns) const {
  const std::int64_t t = t_ns - lag_ns_;
  if (t <= history_.front().t) return pan_towards(history_.front().x, history_.front().y);
  for (std::size_t i = 1; i < history_.size(); ++i) {
    if (history_[i].t >= t) {
      const Sample& a = history_[i - 1];
      const Sample& b = history_[i];
      const double w = static_cast<double>(t - a.t) / static_cast<double>(b.t - a.t);
      return pan_towards(a.x + w * (b.x - a.x), a.y + w * (b.y - a.y));
    }
  }
  return commanded_pan();
}

}  // namespace furrow::sim
