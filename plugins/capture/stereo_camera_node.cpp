// SPDX-License-Identifier: Apache-2.0
#include "capture/stereo_camera_node.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "furrow/plugin.hpp"

namespace furrow::capture {

void StereoCameraNode::declare(Contract<Params>& c) {
  c.summary("Stereo pair of V4L2 cameras: grab both, then retrieve; stamped pair")
      .thesis("5.2, 7.1")
      .description(
          "grab() on both devices before retrieve() on either, stamp = CLOCK_MONOTONIC midpoint "
          "of the two grabs; counts skewed_pairs (grabs more than half a period apart) and "
          "dropped_frames. Fails in open() naming the device that is missing.")
      .example(
          "- id: station\n  type: capture.stereo_camera\n  params: {left_device: /dev/video0, "
          "right_device: /dev/video1, fps: 5}")
      .source();
  c.output(kPair);
  c.param(&Params::left_device, "left_device", "left camera: index (\"0\") or /dev/videoN");
  c.param(&Params::right_device, "right_device", "right camera: index (\"1\") or /dev/videoN");
  c.param(&Params::camera, "camera", "id prefix: frames are <camera>_left and <camera>_right");
  declare_camera_settings(c);
  c.param(&Params::max_frames, "max_frames", "stop after this many pairs; 0 = until stopped")
      .min(0);
}

Status StereoCameraNode::open(Context& ctx) {
  ctx_ = &ctx;
  if (const std::string e = check_fourcc(p_.fourcc); !e.empty()) return Status::error(e);
  device_path(p_.left_device, &left_path_);
  device_path(p_.right_device, &right_path_);
  if (left_path_ == right_path_) {
    return Status::error("left_device and right_device are both " + left_path_);
  }
  const CameraSettings s = camera_settings_of(p_);
  AppliedSettings al, ar;
  if (std::string e = open_camera(p_.left_device, s, &left_, &al); !e.empty()) {
    return Status::error("left: " + e);
  }
  if (std::string e = open_camera(p_.right_device, s, &right_, &ar); !e.empty()) {
    left_.release();
    return Status::error("right: " + e);
  }
  ctx.info("left " + left_path_ + ": " + al.describe() + "; right " + right_path_ + ": " +
           ar.describe());
  if (al.width != ar.width || al.height != ar.height) {
    ctx.warning("the two cameras deliver different sizes (" + al.describe() + " / " +
                ar.describe() + ")");
  }
  const double fps = al.fps > 0 ? al.fps : p_.fps;
  period_ns_ = fps > 0 ? 1e9 / fps : 0.0;
  left_gaps_ = std::make_unique<FrameGapDetector>(period_ns_ * 1e-9);
  right_gaps_ = std::make_unique<FrameGapDetector>(period_ns_ * 1e-9);
  return Status::ok();
}

Status StereoCameraNode::produce(OutputSet& out) {
  if (ctx_->stop_requested()) return Status::end_of_stream();
  if (p_.max_frames > 0 && index_ >= p_.max_frames) return Status::end_of_stream();
  const bool gl = left_.grab();
  const std::int64_t tl = monotonic_ns();
  const bool gr = right_.grab();
  const std::int64_t tr = monotonic_ns();
  if (!gl || !gr) {
    if (ctx_->stop_requested()) return Status::end_of_stream();
    return Status::error((gl ? right_path_ : left_path_) + ": grab of pair " +
                         std::to_string(index_) + " failed (camera unplugged or driver error)");
  }
  msg::ImagePair pair;
  pair.left.camera = p_.camera + "_left";
  pair.right.camera = p_.camera + "_right";
  pair.left.index = pair.right.index = index_;
  if (!left_.retrieve(pair.left.image) || pair.left.image.empty()) {
    return Status::error(left_path_ + ": frame " + std::to_string(index_) +
                         " could not be decoded");
  }
  if (!right_.retrieve(pair.right.image) || pair.right.image.empty()) {
    return Status::error(right_path_ + ": frame " + std::to_string(index_) +
                         " could not be decoded");
  }
  if (p_.grey) {
    for (cv::Mat* m : {&pair.left.image, &pair.right.image}) {
      if (m->channels() == 3) cv::cvtColor(*m, *m, cv::COLOR_BGR2GRAY);
    }
  }
  if (period_ns_ > 0 && static_cast<double>(tr - tl) > 0.5 * period_ns_)
    ctx_->count("skewed_pairs");
  const std::int64_t dropped = std::max(left_gaps_->add(tl), right_gaps_->add(tr));
  if (dropped > 0) ctx_->count("dropped_frames", dropped);
  ctx_->count("pairs");
  ++index_;
  out.emit(kPair, tl + (tr - tl) / 2, std::move(pair));
  return Status::ok();
}

Status StereoCameraNode::close(Context&) {
  left_.release();
  right_.release();
  return Status::ok();
}

}  // namespace furrow::capture

FURROW_REGISTER_NODE(furrow::capture::StereoCameraNode, "capture.stereo_camera")
