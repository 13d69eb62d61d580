// SPDX-License-Identifier: Apache-2.0
#pragma once
// sim.stereo_station: synthetic views of the rotatable stereo station at the field corner (thesis
// 5.1-5.2, 7.1; renderer in sim/render/stereo_station.hpp).
//
// Input `groundtruth` (Pose2D) places the tractor with its red ball; a pair is rendered at
// `rate_hz` (stamps of the input). The pan angle comes from an ideal tracker with lag (the rig
// points where the vehicle was `lag_s` earlier) unless `servo` is wired: then the rig turns
// towards the newest commanded pan at up to `servo_speed_rad_s`. Outputs `stereo` (ImagePair,
// BGR, cameras stereo/left, stereo/right) and `servo` (ServoCommand: commanded and applied pan).
//
//   - id: station
//     type: sim.stereo_station
//     params: {rate_hz: 5}
//     inputs: {groundtruth: tiller.groundtruth}
#include <optional>
#include <string>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "sim/nodes/scene.hpp"
#include "sim/render/stereo_station.hpp"

namespace furrow::sim {

class StereoStationNode : public Node {
 public:
  struct Params {
    double rate_hz = 5.0;
    int width = 640;
    int height = 480;
    double focal_px = 700.0;
    double baseline_m = 0.40;
    double mount_height_m = 1.0;
    double lag_s = 0.2;
    double servo_speed_rad_s = 3.0;
    std::int64_t seed = 7;
    bool draw_tractor = true;
  };
  static constexpr Input<msg::Pose2D> kGroundtruth{"groundtruth",
                                                   "tractor world_T_body (axle centre)"};
  static constexpr Input<msg::ServoCommand> kServo{
      "servo", "pan command from a tracker (feedback edge)", true};
  static constexpr Output<msg::ImagePair> kStereo{"stereo", "left/right BGR pair (rectified)"};
  static constexpr Output<msg::ServoCommand> kServoOut{"servo",
                                                       "pan commanded and applied for the pair"};

  static void declare(Contract<Params>& c);
  explicit StereoStationNode(const Params& p) : p_(p), tracker_(p.lag_s) {}
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

 private:
  Params p_;
  std::optional<StereoStation> station_;
  LaggedPanTracker tracker_;
  std::optional<double> commanded_;  // from the servo input
  std::optional<double> applied_;
  std::optional<std::int64_t> first_stamp_, last_render_;
  std::int64_t index_ = 0;
};

}  // namespace furrow::sim
