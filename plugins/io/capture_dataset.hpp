// SPDX-License-Identifier: Apache-2.0
#pragma once
// capture.dataset: replays a Furrow dataset folder (docs/dataset.md) as a source.
//
// Every stream the dataset holds is read lazily (one CSV line and one PNG at a time) and the
// streams are merged by their recorded stamps: each produce() emits all packets of the next stamp.
// Replay mode: as fast as the graph consumes. Live mode: paced at the recorded stamps scaled by
// ctx.realtime_factor() (0 = as fast as possible); with `restamp: monotonic` live mode stamps the
// packets with CLOCK_MONOTONIC at emission instead, as a live camera would.
//
// Outputs: down, front (ImageFrame, camera = stream name), stereo (ImagePair, as recorded),
// groundtruth (Pose2D world_T_body, axle centre), servo (ServoCommand with the applied pan angle
// of each stereo pair), actuators (ActuatorCommand). A port whose stream is absent never emits.
//
//   - id: data
//     type: capture.dataset
//     params: {path: "${dataset}", require: [down, groundtruth]}
#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "io/dataset.hpp"

namespace furrow::io {

class CaptureDataset : public Node {
 public:
  struct Params {
    std::string path;
    std::vector<std::string> require;
    std::vector<std::string> streams;  // empty = every stream present
    bool skip_corrupt = false;
    std::string restamp = "none";
    int prefetch = 4;
  };
  static constexpr Output<msg::ImageFrame> kDown{"down", "downward camera frames"};
  static constexpr Output<msg::ImageFrame> kFront{"front", "forward tilted camera frames"};
  static constexpr Output<msg::ImagePair> kStereo{"stereo",
                                                  "stereo station left/right pair, as recorded"};
  static constexpr Output<msg::Pose2D> kGroundtruth{"groundtruth",
                                                    "ground-truth world_T_body (axle centre)"};
  static constexpr Output<msg::ServoCommand> kServo{"servo",
                                                    "pan angle applied with each stereo pair"};
  static constexpr Output<msg::ActuatorCommand> kActuators{"actuators",
                                                           "actuator commands applied"};

  static void declare(Contract<Params>& c);
  explicit CaptureDataset(const Params& p) : p_(p) {}

  Status open(Context& ctx) override;
  Status produce(OutputSet& out) override;
  Status close(Context& ctx) override;

 private:
  struct Source {
    std::string name;
    std::optional<ImageStreamReader> image;    // down, front, stereo (left)
    std::optional<ImageStreamReader> right;    // stereo right
    std::optional<RecordStreamReader> record;  // groundtruth, servo, actuators
    std::int64_t reported_skipped = 0;
    std::optional<std::int64_t> peek();
  };
  Status emit_one(Source& s, OutputSet& out);

  Params p_;
  Context* ctx_ = nullptr;
  std::vector<Source> sources_;
  std::optional<std::int64_t> first_stamp_;
  std::chrono::steady_clock::time_point wall0_;
  std::int64_t emitted_ = 0;
  bool restamp_monotonic_ = false;
  std::optional<std::int64_t> restamp_;  // the stamp of this produce() call's packets
};

}  // namespace furrow::io
