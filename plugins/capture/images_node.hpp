// SPDX-License-Identifier: Apache-2.0
#pragma once
// capture.images: an image sequence (a folder or a glob, sorted by name) with a timestamp file,
// the lossless recording format of the datasets.
//
// Stamps come from `timestamps` (`index,stamp_ns`, row r = image r in name order), or, without
// one, from fps: start + i / fps. Checked in open(): the list is not empty, the timestamp file
// has at least one row per image, stamps and indices strictly increase (errors name the file and
// line). While running, an image that does not decode or whose size differs from the first is an
// error naming the file and frame; with skip_corrupt it is skipped, counted in `skipped_corrupt`
// and warned about.
//
// Live mode paces frames to their stamps (times --realtime).
//
// Output image: ImageFrame (camera id, frame index from the timestamp file or 0, 1, ...).
//
//   - id: down
//     type: capture.images
//     params: {path: "${dataset}/down/*.png", timestamps: ${dataset}/down/stamps.csv, camera: down}
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "capture/capture_common.hpp"
#include "furrow/messages.hpp"
#include "furrow/node.hpp"

namespace furrow::capture {

class ImagesNode : public Node {
 public:
  struct Params {
    std::string path;
    std::string timestamps;
    std::string camera = "images";
    double fps = 0.0;
    double start_s = 0.0;
    std::string color = "unchanged";
    bool skip_corrupt = false;
  };
  static constexpr Output<msg::ImageFrame> kImage{"image", "one image of the sequence"};
  static void declare(Contract<Params>& c);

  explicit ImagesNode(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status produce(OutputSet& out) override;

  const std::vector<std::string>& files() const { return files_; }

 private:
  Params p_;
  Context* ctx_ = nullptr;
  std::string pattern_, stamps_path_;
  std::vector<std::string> files_;
  std::optional<StampTable> stamps_;
  int imread_flags_ = -1;
  cv::Size size_;
  std::size_t i_ = 0;
  LivePacer pacer_;
};

}  // namespace furrow::capture
