// SPDX-License-Identifier: Apache-2.0
#pragma once
// Scenario files for `furrow sim` (docs/simulator.md, "Scenarios and furrow sim") and the
// generator that turns one into a dataset folder (docs/dataset.md).
//
// The generator runs the vehicle model and the renderers directly (no graph): an event loop over
// the union of every stream's stamps, the controller's ticks and the manoeuvre's switches, the
// model stepped exactly to each event with fixed-step RK4. Everything random is seeded from the
// scenario seed, so the same scenario and seed give bit-identical files.
//
// Vehicle motion is either open loop (a manoeuvre: inline segments, a manoeuvre file or the thesis
// validation manoeuvre) or closed loop on a planned path (straight, square loop, tilling pattern)
// followed by PathFollower, a pure-pursuit-like clutch/brake controller on ground truth.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "furrow/status.hpp"
#include "sim/manoeuvre.hpp"
#include "sensor_errors.hpp"
#include "sim/nodes/scene.hpp"
#include "sim/render/renderer.hpp"

namespace furrow::sim {

struct CameraSpec {
  bool enabled = false;
  std::string preset = "tractor";
  int width = 0, height = 0;  // 0 = preset
  double rate_hz = 30.0;
};

struct StationSpec {
  bool enabled = false;
  double rate_hz = 5.0;
  int width = 640, height = 480;
  double focal_px = 700.0;
  double baseline_m = 0.40;
  double mount_height_m = 1.0;
  double lag_s = 0.2;
};

struct ControllerSpec {
  int gear = 3;
  double throttle = 0.8;
  double lookahead_m = 1.0;
  double rate_hz = 50.0;
  double deadband_deg = 2.0;
  double sharp_turn_deg = 25.0;  // heading error beyond which the inner brake is applied (pivot)
  double stop_tolerance_m = 0.3;
  double settle_s = 1.0;  // simulated time after the stop, when duration_s is not given
};

struct Scenario {
  std::string file;  // where it was loaded from ("" when built in code)
  std::string name;
  std::uint64_t seed = 1;
  double duration_s = 0.0;  // 0 = automatic (manoeuvre end, or path done + settle)
  PlanarPose start;
  // Exactly one of these drives the vehicle.
  std::optional<Manoeuvre> manoeuvre;
  std::vector<Eigen::Vector2d> path;  // closed loop when non-empty
  std::string pattern;                // straight, square_loop, tilling or "" (manoeuvre)
  ControllerSpec controller;
  CameraSpec down, front;
  StationSpec station;
  double groundtruth_rate_hz = 0.0;    // 0 = fastest camera rate, or 30
  double actuators_rate_hz = 0.0;      // 0 = ground-truth rate
  std::string texture = "procedural";  // procedural | cut_grass | resolved image path
  double texel_size_m = 0.001;
  RealismParams realism;
  bool vibration = true;
  // The error budget of the thesis's hardware (sensor_errors.hpp); all off unless the scenario
  // says `realism: {preset: thesis}` or names a source.
  ErrorBudget errors;
  std::string preset = "clean";
};

struct ScenarioLoad {
  std::optional<Scenario> scenario;
  std::vector<std::string> errors;  // "file:line:column: message"
  bool ok() const { return errors.empty(); }
};
ScenarioLoad load_scenario(const std::string& path);
ScenarioLoad parse_scenario(const std::string& yaml_text, const std::string& source_name,
                            const std::string& base_dir);

// Pure-pursuit-like steering with the power tiller's actuators (thesis 3.1-3.2): aim at the path
// point `lookahead_m` ahead of the projection of the axle centre; release the inner steering
// clutch when the heading error exceeds the deadband (gentle turn), add the inner brake beyond
// `sharp_turn_deg` (pivot); hysteresis avoids chatter. Stops (main and steering clutches out,
// brake on) within `stop_tolerance_m` of the path end.
class PathFollower {
 public:
  PathFollower(std::vector<Eigen::Vector2d> path, ControllerSpec spec);
  ActuatorCommand update(const PlanarPose& pose);
  bool done() const { return done_; }
  double progress() const;  // 0..1 along the path
  double length() const { return total_; }

 private:
  std::vector<Eigen::Vector2d> path_;
  std::vector<double> cum_;  // arc length at each vertex
  ControllerSpec spec_;
  std::size_t seg_ = 0;
  double s_ = 0.0;   // arc length of the projection
  int turning_ = 0;  // -1 right, +1 left
  bool done_ = false;
  double total_ = 0.0;
};

struct GenerateOptions {
  bool force = false;
  bool progress = true;
};
struct GenerateResult {
  double simulated_s = 0;
  std::int64_t frames_down = 0, frames_front = 0, pairs = 0, poses = 0;
  double range_curve_r_squared = 0;  // of the simulated thesis range calibration (0: none)
};
// Writes the dataset to `out_dir` (via `<out_dir>.partial`, renamed at the end; nothing is left
// behind on error). Progress goes to `progress`.
Status generate_dataset(const Scenario& scenario, const std::string& out_dir,
                        const GenerateOptions& options, std::ostream& progress,
                        GenerateResult* result = nullptr);

}  // namespace furrow::sim
