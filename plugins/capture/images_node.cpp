// SPDX-License-Identifier: Apache-2.0
#include "capture/images_node.hpp"

#include <cmath>
#include <exception>
#include <opencv2/imgcodecs.hpp>

#include "furrow/plugin.hpp"

namespace furrow::capture {

void ImagesNode::declare(Contract<Params>& c) {
  c.summary("Image-sequence source: folder or glob + timestamp file (index,stamp_ns)")
      .thesis("4.3.3, 7.1")
      .description(
          "Images sorted by name, one timestamp row per image. Errors name the file, frame or "
          "line: no images, fewer stamps than images, stamps not increasing, an image that does "
          "not decode or changes size (skip_corrupt: skip and count skipped_corrupt).")
      .example(
          "- id: down\n  type: capture.images\n  params: {path: \"${dataset}/down/*.png\", "
          "timestamps: \"${dataset}/down/stamps.csv\", camera: down}")
      .source();
  c.output(kImage);
  c.param(&Params::path, "path",
          "folder (every image in it) or glob ('frames/*.png'); relative: working dir, else graph "
          "folder")
      .required();
  c.param(&Params::timestamps, "timestamps",
          "CSV 'index,stamp_ns', one row per image in name order; empty = stamps from fps");
  c.param(&Params::camera, "camera", "camera id put on every frame");
  c.param(&Params::fps, "fps", "frame rate for stamps without a timestamp file")
      .unit("Hz")
      .range(0, 10000);
  c.param(&Params::start_s, "start_s", "stamp of image 0 without a timestamp file").unit("s");
  c.param(&Params::color, "color", "unchanged (as stored, 16-bit kept), grey (8-bit) or bgr")
      .choices({"unchanged", "grey", "bgr"});
  c.param(&Params::skip_corrupt, "skip_corrupt",
          "skip and count (skipped_corrupt) images that do not decode instead of failing");
}

Status ImagesNode::open(Context& ctx) {
  ctx_ = &ctx;
  imread_flags_ = p_.color == "grey"  ? cv::IMREAD_GRAYSCALE
                  : p_.color == "bgr" ? cv::IMREAD_COLOR
                                      : cv::IMREAD_UNCHANGED;
  pattern_ = ctx.resolve_path(p_.path).string();
  files_ = list_images(pattern_);
  if (files_.empty()) return Status::error("no images match '" + pattern_ + "'");
  if (!p_.timestamps.empty()) {
    stamps_path_ = ctx.resolve_path(p_.timestamps).string();
    std::string error;
    stamps_ = read_stamp_csv(stamps_path_, &error);
    if (!stamps_) return Status::error(error);
    if (stamps_->size() < files_.size()) {
      return Status::error("timestamp file '" + stamps_path_ + "' has " +
                           std::to_string(stamps_->size()) + " rows but " +
                           std::to_string(files_.size()) + " images match '" + pattern_ +
                           "': image '" + files_[stamps_->size()] + "' (frame " +
                           std::to_string(stamps_->size()) + ") has no stamp");
    }
    if (stamps_->size() > files_.size()) {
      ctx.warning("timestamp file '" + stamps_path_ + "' has " + std::to_string(stamps_->size()) +
                  " rows, only " + std::to_string(files_.size()) + " images match '" + pattern_ +
                  "' (extra rows ignored)");
    }
  } else if (!(p_.fps > 0)) {
    return Status::error("set timestamps (a CSV index,stamp_ns) or fps for '" + pattern_ + "'");
  }
  ctx.info(std::to_string(files_.size()) + " images from '" + pattern_ + "'");
  return Status::ok();
}

Status ImagesNode::produce(OutputSet& out) {
  while (i_ < files_.size()) {
    if (ctx_->stop_requested()) return Status::end_of_stream();
    const std::size_t i = i_++;
    const std::string& file = files_[i];
    cv::Mat image;
    try {
      image = cv::imread(file, imread_flags_);
    } catch (const std::exception&) {
      image.release();
    }
    std::string problem;
    if (image.empty()) {
      problem = "cannot be decoded (corrupt or not an image)";
    } else if (!size_.empty() && image.size() != size_) {
      problem = "is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                ", the sequence is " + std::to_string(size_.width) + "x" +
                std::to_string(size_.height);
    }
    if (!problem.empty()) {
      const std::string msg = "image '" + file + "' (frame " + std::to_string(i) + ") " + problem;
      if (!p_.skip_corrupt) return Status::error(msg);
      ctx_->count("skipped_corrupt");
      ctx_->warning(msg + ": skipped");
      continue;
    }
    if (size_.empty()) size_ = image.size();
    msg::ImageFrame f;
    f.camera = p_.camera;
    std::int64_t stamp = 0;
    if (stamps_) {
      f.index = stamps_->index[i];
      stamp = stamps_->stamp_ns[i];
    } else {
      f.index = static_cast<std::int64_t>(i);
      stamp = from_seconds(p_.start_s) + std::llround(static_cast<double>(i) * 1e9 / p_.fps);
    }
    f.image = std::move(image);
    if (ctx_->mode() == RunMode::kLive) pacer_.pace(stamp, ctx_->realtime_factor());
    out.emit(kImage, stamp, std::move(f));
    return Status::ok();
  }
  return Status::end_of_stream();
}

}  // namespace furrow::capture

FURROW_REGISTER_NODE(furrow::capture::ImagesNode, "capture.images")
