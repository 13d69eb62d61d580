// SPDX-License-Identifier: Apache-2.0
#include "capture/video_node.hpp"

#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "furrow/plugin.hpp"

namespace furrow::capture {

void VideoNode::declare(Contract<Params>& c) {
  c.summary("Video file source (cv::VideoCapture, FFmpeg), stamps from a CSV or the frame rate")
      .thesis("4.3.3, 7.1")
      .description(
          "Reads every frame in order. Stamps from `timestamps` (index,stamp_ns per frame) or "
          "start_s + i / fps. A missing, undecodable or truncated file is an error naming the "
          "file and frame (allow_truncated: end early and count missing_frames).")
      .example(
          "- id: video\n  type: capture.video\n  params: {path: \"${dataset}/down.mkv\", timestamps: "
          "\"${dataset}/down_stamps.csv\", camera: down}")
      .source();
  c.output(kImage);
  c.param(&Params::path, "path", "video file; relative: working dir, else graph folder").required();
  c.param(&Params::timestamps, "timestamps",
          "CSV 'index,stamp_ns' with one row per frame; empty = stamps from the frame rate");
  c.param(&Params::camera, "camera", "camera id put on every frame");
  c.param(&Params::fps, "fps", "frame rate for stamps without a CSV; 0 = the container's")
      .unit("Hz")
      .range(0, 10000);
  c.param(&Params::start_s, "start_s", "stamp of frame 0 without a CSV").unit("s");
  c.param(&Params::grey, "grey", "convert frames to 8-bit grey");
  c.param(&Params::allow_truncated, "allow_truncated",
          "a video shorter than announced ends the stream (counted in missing_frames) instead of "
          "failing");
  c.param(&Params::max_frames, "max_frames", "stop after this many frames; 0 = all").min(0);
}

std::string VideoNode::frame_name(std::int64_t i) const {
  return "frame " + std::to_string(i) + (expected_ > 0 ? " of " + std::to_string(expected_) : "");
}

Status VideoNode::open(Context& ctx) {
  ctx_ = &ctx;
  path_ = ctx.resolve_path(p_.path).string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path_, ec)) {
    return Status::error("video '" + path_ + "' does not exist");
  }
  bool opened = false;
  try {
    opened = cap_.open(path_, cv::CAP_FFMPEG);
  } catch (const std::exception& e) {
    return Status::error("video '" + path_ + "' cannot be opened: " + e.what());
  }
  if (!opened || !cap_.isOpened()) {
    return Status::error(
        "video '" + path_ +
        "' cannot be opened by FFmpeg (not a video, a truncated file, or a codec FFmpeg lacks)");
  }
  const double container_fps = cap_.get(cv::CAP_PROP_FPS);
  const double container_count = cap_.get(cv::CAP_PROP_FRAME_COUNT);
  if (!p_.timestamps.empty()) {
    stamps_path_ = ctx.resolve_path(p_.timestamps).string();
    std::string error;
    stamps_ = read_stamp_csv(stamps_path_, &error);
    if (!stamps_) return Status::error(error);
    if (stamps_->size() == 0)
      return Status::error("timestamp file '" + stamps_path_ + "' is empty");
    expected_ = static_cast<std::int64_t>(stamps_->size());
  } else {
    fps_ = p_.fps > 0 ? p_.fps : container_fps;
    if (!(fps_ > 0) || !std::isfinite(fps_)) {
      return Status::error("video '" + path_ +
                           "' has no frame rate in its container: set fps or timestamps");
    }
    if (container_count > 0 && std::isfinite(container_count)) {
      expected_ = std::llround(container_count);
      expected_from_container_ = true;
    }
  }
  bool read = false;
  try {
    read = cap_.read(pending_);
  } catch (const std::exception&) {
    read = false;
  }
  if (!read || pending_.empty()) {
    return Status::error("video '" + path_ + "': frame 0 cannot be decoded (corrupt file?)");
  }
  if (stamps_ && container_count > 0 && std::llround(container_count) != expected_) {
    ctx.warning("video '" + path_ + "' announces " + std::to_string(std::llround(container_count)) +
                " frames, timestamp file '" + stamps_path_ + "' has " + std::to_string(expected_));
  }
  ctx.info("video '" + path_ + "': " + std::to_string(pending_.cols) + "x" +
           std::to_string(pending_.rows) + ", " +
           (stamps_ ? std::to_string(expected_) + " stamped frames"
                    : std::to_string(fps_) + " fps, " + std::to_string(expected_) + " frames"));
  return Status::ok();
}

Status VideoNode::produce(OutputSet& out) {
  if (ctx_->stop_requested()) return Status::end_of_stream();
  if (p_.max_frames > 0 && i_ >= p_.max_frames) return Status::end_of_stream();
  msg::ImageFrame f;
  if (!pending_.empty()) {
    f.image = pending_;
    pending_.release();
  } else {
    bool read = false;
    try {
      read = cap_.read(f.image);
    } catch (const std::exception&) {
      read = false;
    }
    if (!read || f.image.empty()) {
      // Container counts are estimates for some formats: allow one frame of slack there.
      const std::int64_t need = expected_from_container_ ? expected_ - 1 : expected_;
      if (i_ < need) {
        if (p_.allow_truncated) {
          ctx_->count("missing_frames", expected_ - i_);
          ctx_->warning("video '" + path_ + "' ends at " + frame_name(i_) + " (truncated)");
          return Status::end_of_stream();
        }
        return Status::error("video '" + path_ + "': " + frame_name(i_) +
                             " cannot be read (truncated or corrupt file)" +
                             (stamps_ ? "; timestamp file '" + stamps_path_ + "' lists " +
                                            std::to_string(expected_) + " frames"
                                      : std::string()));
      }
      return Status::end_of_stream();
    }
  }
  std::int64_t stamp = 0;
  if (stamps_) {
    if (i_ >= static_cast<std::int64_t>(stamps_->size())) {
      return Status::error("video '" + path_ + "' has more frames than timestamp file '" +
                           stamps_path_ + "' (" + std::to_string(stamps_->size()) +
                           " rows): frame " + std::to_string(i_) + " has no stamp");
    }
    stamp = stamps_->stamp_ns[static_cast<std::size_t>(i_)];
    f.index = stamps_->index[static_cast<std::size_t>(i_)];
  } else {
    stamp = from_seconds(p_.start_s) + std::llround(static_cast<double>(i_) * 1e9 / fps_);
    f.index = i_;
  }
  f.camera = p_.camera;
  if (p_.grey && f.image.channels() == 3) cv::cvtColor(f.image, f.image, cv::COLOR_BGR2GRAY);
  if (ctx_->mode() == RunMode::kLive) pacer_.pace(stamp, ctx_->realtime_factor());
  ++i_;
  out.emit(kImage, stamp, std::move(f));
  return Status::ok();
}

Status VideoNode::close(Context&) {
  cap_.release();
  return Status::ok();
}

}  // namespace furrow::capture

FURROW_REGISTER_NODE(furrow::capture::VideoNode, "capture.video")
