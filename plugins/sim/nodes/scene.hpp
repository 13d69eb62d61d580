// SPDX-License-Identifier: Apache-2.0
#pragma once
// Shared pieces of the simulator nodes and the `furrow sim` verb: conversions between the model
// and the message types, camera presets scaled to a frame size, ground textures by name, and the
// stereo station's ideal pan tracker. Plain functions, no framework types except message structs.
#include <cstdint>
#include <deque>
#include <memory>
#include <string>

#include "furrow/angle.hpp"  // furrow::wrap_angle
#include "sim/power_tiller_model.hpp"
#include "sim/render/camera_model.hpp"
#include "sim/render/ground_texture.hpp"
#include "sim/render/renderer.hpp"

namespace furrow::sim {

// Planar world_T_body of the body frame used by messages and datasets: origin at the axle
// centre (the model integrates the centre of gravity, Lf ahead of the axle). theta wrapped.
struct PlanarPose {
  double x = 0, y = 0, theta = 0;
};
PlanarPose axle_pose(const PowerTillerParams& params, const State& state);
// Model state parked at an axle-centre pose, engine at rated speed.
State state_at_axle_pose(const PowerTillerParams& params, const PlanarPose& pose);
// Body velocities at the axle centre: forward, lateral (left), yaw rate.
void axle_twist(const PowerTillerParams& params, const State& state, double& forward,
                double& lateral, double& yaw_rate);

// Camera presets (sim/render/renderer.hpp) at any frame size: width/height 0 keep the preset's;
// others scale the intrinsics so the field of view stays (tractor, forward) or follow the
// rover's fixed footprint. nullopt-like: returns false and sets `error` for an unknown preset.
bool make_camera_setup(const std::string& preset, int width, int height, CameraSetup& setup,
                       std::string* error);
// Default stream name of a preset: "front" for forward, "down" otherwise.
std::string default_camera_name(const std::string& preset);

// "procedural" / "soil" (tilled soil), "cut_grass" (low texture) or a path to a grey image.
// texel_size_m: ground metres per texel (<= 0: 1 mm). nullptr + error for an unreadable file.
std::shared_ptr<const GroundTexture> make_texture(const std::string& spec, std::uint64_t seed,
                                                  double texel_size_m, std::string* error);

// Pan angle (eq. 5.13 convention: 0 looks along world +y) that puts a world point on the optical
// axis of a station at the world origin.
double pan_towards(double x, double y);

// Ideal tracker with lag: the pan reached at time t points at where the vehicle was lag_s
// earlier (linear interpolation of the recorded positions; the first one before that).
class LaggedPanTracker {
 public:
  explicit LaggedPanTracker(double lag_s = 0.2) : lag_ns_(static_cast<std::int64_t>(lag_s * 1e9)) {}
  void add(std::int64_t t_ns, double x, double y);
  // Precondition: add() was called at least once.
  double applied_pan(std::int64_t t_ns) const;
  double commanded_pan() const;  // towards the newest position

 private:
  struct Sample {
    std::int64_t t;
    double x, y;
  };
  std::int64_t lag_ns_;
  std::deque<Sample> history_;
};

}  // namespace furrow::sim
