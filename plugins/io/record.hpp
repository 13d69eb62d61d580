// SPDX-License-Identifier: Apache-2.0
#pragma once
// io.record: writes whichever streams are connected to a dataset folder (docs/dataset.md).
//
// Inputs (all optional): down, front (ImageFrame), stereo (ImagePair), groundtruth (Pose2D),
// servo (ServoCommand), actuators (ActuatorCommand). Images go out as lossless PNG (8-bit grey or
// BGR). The folder is written as `<path>.partial` and renamed to `<path>` at close, with
// dataset.yaml written last: a crash leaves only `<path>.partial`, never a half dataset under the
// final name. If this node itself failed (bad packet, disk full), the partial folder is removed.
// The cameras' mountings on the body and the station pose go into dataset.yaml, as furrow sim
// writes them: copied from another dataset (`info_from: ${dataset}`, for re-recording a replay)
// and/or given as parameters (`down_mount`, `front_mount`, `station`; these win), so a recording
// from the tractor carries the geometry its graphs need.
//
//   - id: rec
//     type: io.record
//     params: {path: "${out}/recording", calibration_dir: "${dataset}/calib"}
//     inputs: {down: data.down, groundtruth: data.groundtruth}
#include <string>
#include <vector>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "io/dataset.hpp"

namespace furrow::io {

class Record : public Node {
 public:
  struct Params {
    std::string path;
    bool overwrite = false;
    std::string calibration_dir;  // copied into calib/ when set
    std::string name;
    std::string info_from;            // dataset folder whose camera mountings and station to copy
    std::vector<double> down_mount;   // [x, y, z, pitch_down, yaw] in the body frame; empty: none
    std::vector<double> front_mount;  // same for the forward camera
    std::vector<double> station;      // [x, y, theta, mount_height, baseline]; empty: none
  };
  static constexpr Input<msg::ImageFrame> kDown{"down", "downward camera frames", true};
  static constexpr Input<msg::ImageFrame> kFront{"front", "forward camera frames", true};
  static constexpr Input<msg::ImagePair> kStereo{"stereo", "stereo station pairs", true};
  static constexpr Input<msg::Pose2D> kGroundtruth{"groundtruth", "ground-truth poses", true};
  static constexpr Input<msg::ServoCommand> kServo{"servo", "applied servo angles", true};
  static constexpr Input<msg::ActuatorCommand> kActuators{"actuators", "actuator commands", true};

  static void declare(Contract<Params>& c);
  explicit Record(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;
  Status close(Context& ctx) override;

 private:
  Params p_;
  DatasetInfo info_;  // what dataset.yaml will say besides the streams
  DatasetWriter writer_;
  bool failed_ = false;
};

}  // namespace furrow::io
