// SPDX-License-Identifier: Apache-2.0
#pragma once
// capture.video: frames of a video file (the ground videos of thesis 4.3.3 and 7.1) through
// cv::VideoCapture with the FFmpeg backend.
//
// Stamps come from a timestamp file (`index,stamp_ns` per frame, row r = frame r) or, without
// one, from the frame rate: start + i / fps (fps param, else the container's). Every frame is
// read in order; nothing is skipped.
//
// Errors (open() or produce(), naming the file and the frame): missing file; a file FFmpeg cannot
// open or whose first frame does not decode; a video that ends before the number of frames the
// timestamp file (or the container header) announces, i.e. a truncated or corrupt file; more
// frames than timestamps. With allow_truncated a short video ends the stream instead and the
// frames missing are counted in `missing_frames`.
//
// Live mode paces frames to their stamps (times --realtime).
//
// Output image: ImageFrame (camera id, frame index from the timestamp file or 0, 1, ...).
//
//   - id: video
//     type: capture.video
//     params: {path: ${dataset}/down.mkv, timestamps: ${dataset}/down_stamps.csv, camera: down}
#include <opencv2/videoio.hpp>
#include <string>

#include "capture/capture_common.hpp"
#include "furrow/messages.hpp"
#include "furrow/node.hpp"

namespace furrow::capture {

class VideoNode : public Node {
 public:
  struct Params {
    std::string path;
    std::string timestamps;
    std::string camera = "video";
    double fps = 0.0;
    double start_s = 0.0;
    bool grey = false;
    bool allow_truncated = false;
    std::int64_t max_frames = 0;
  };
  static constexpr Output<msg::ImageFrame> kImage{"image", "one video frame"};
  static void declare(Contract<Params>& c);

  explicit VideoNode(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status produce(OutputSet& out) override;
  Status close(Context& ctx) override;

  // After open(): frames the container or timestamp file announces (0 = unknown).
  std::int64_t expected_frames() const { return expected_; }

 private:
  std::string frame_name(std::int64_t i) const;
  Params p_;
  Context* ctx_ = nullptr;
  std::string path_, stamps_path_;
  cv::VideoCapture cap_;
  std::optional<StampTable> stamps_;
  double fps_ = 0.0;
  std::int64_t expected_ = 0;
  bool expected_from_container_ = false;
  cv::Mat pending_;  // frame 0, read in open() to check that the file decodes
  std::int64_t i_ = 0;
  LivePacer pacer_;
};

}  // namespace furrow::capture
