// SPDX-License-Identifier: Apache-2.0
#pragma once
// capture.stereo_camera: the two web cameras of the stereo station (thesis 5.2: 640x480, 40 cm
// baseline; 7.1: 5 Hz) as one source of ImagePair.
//
// Both devices are opened with CAP_V4L2 and the same settings. Each pair is taken with
// grab(left), grab(right) and only then retrieve() of both, so the two exposures are as close in
// time as the OpenCV API allows (decoding happens after both grabs). The pair is stamped with the
// CLOCK_MONOTONIC midpoint of the two grab returns; when the two grabs are more than half a frame
// period apart the pair is counted in `skewed_pairs` (cameras without hardware sync can drift).
// Lost frames on either camera are counted in `dropped_frames` (stamp gaps > 1.5 periods).
//
// Output pair: ImagePair (left/right camera ids "<camera>_left" / "<camera>_right").
//
//   - id: station
//     type: capture.stereo_camera
//     params: {left_device: /dev/video0, right_device: /dev/video1, fps: 5, camera: station}
#include <memory>
#include <string>

#include "capture/camera_node.hpp"

namespace furrow::capture {

class StereoCameraNode : public Node {
 public:
  struct Params {
    std::string left_device = "0";
    std::string right_device = "1";
    std::string camera = "stereo";
    int width = 640;
    int height = 480;
    double fps = 5.0;
    double exposure = 0.0;
    std::string fourcc;
    bool grey = false;
    std::int64_t max_frames = 0;
  };
  static constexpr Output<msg::ImagePair> kPair{"pair", "left and right frame grabbed together"};
  static void declare(Contract<Params>& c);

  explicit StereoCameraNode(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status produce(OutputSet& out) override;
  Status close(Context& ctx) override;

 private:
  Params p_;
  Context* ctx_ = nullptr;
  cv::VideoCapture left_, right_;
  std::string left_path_, right_path_;
  double period_ns_ = 0.0;
  std::unique_ptr<FrameGapDetector> left_gaps_, right_gaps_;
  std::int64_t index_ = 0;
};

}  // namespace furrow::capture
