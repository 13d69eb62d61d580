// SPDX-License-Identifier: Apache-2.0
#pragma once
// sim.camera: synthetic downward or forward-tilted camera over a ground texture (thesis 4.3.1,
// 4.4.1, 7.1; renderer in sim/render/renderer.hpp, docs/sim_render.md).
//
// Input: the vehicle's ground truth, either `state` (VehicleState: also drives motion blur) or
// `pose` (Pose2D, no blur). Output `image` (ImageFrame, 8-bit grey, camera = `camera` param) at
// the input's stamp, for every input or decimated to `rate_hz`. Frames are a pure function of
// (seed, frame index, stamp, pose): bit-identical run to run.
//
//   - id: down_cam
//     type: sim.camera
//     params: {preset: tractor, width: 320, height: 240, texture: procedural, seed: 3}
//     inputs: {state: tiller.state}
#include <memory>
#include <optional>
#include <string>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "sim/render/renderer.hpp"

namespace furrow::sim {

class CameraNode : public Node {
 public:
  struct Params {
    std::string preset = "tractor";
    std::string camera;  // "" = down (tractor, rover) or front (forward)
    int width = 0;
    int height = 0;
    std::string texture = "procedural";
    double texel_size_m = 0.001;
    std::int64_t seed = 1;
    double rate_hz = 0.0;
    bool vibration = true;
    double exposure_time_s = 0.004;
    double read_noise_dn = 1.2;
    double gain_drift = 0.06;
    double vignetting = 0.25;
    double cloud_cover = 0.3;
    double shadow_strength = 1.0;
  };
  static constexpr Input<msg::VehicleState> kState{
      "state", "ground-truth state (pose + twist for motion blur)", true};
  static constexpr Input<msg::Pose2D> kPose{"pose", "ground-truth pose (no motion blur)", true};
  static constexpr Output<msg::ImageFrame> kImage{"image", "rendered 8-bit grey frame"};

  static void declare(Contract<Params>& c);
  explicit CameraNode(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

 private:
  Params p_;
  std::string name_;
  std::unique_ptr<GroundCameraRenderer> renderer_;
  std::optional<VibrationGenerator> vibration_;
  std::int64_t index_ = 0;
  std::optional<std::int64_t> first_stamp_;
};

}  // namespace furrow::sim
