// SPDX-License-Identifier: Apache-2.0
#include "capture/camera_node.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "furrow/plugin.hpp"

namespace furrow::capture {

namespace {

std::string fourcc_text(double v) {
  const int c = static_cast<int>(v);
  std::string s;
  for (int i = 0; i < 4; ++i) {
    const char ch = static_cast<char>((c >> (8 * i)) & 0xff);
    s += std::isprint(static_cast<unsigned char>(ch)) ? ch : '?';
  }
  return s;
}

}  // namespace

std::string AppliedSettings::describe() const {
  std::ostringstream os;
  os << width << "x" << height << " @ " << fps << " fps, " << fourcc << ", exposure " << exposure;
  return os.str();
}

std::string device_path(const std::string& device, std::string* path) {
  if (device.empty()) return "device is empty: give an index (0) or a path (/dev/video0)";
  const bool digits = std::all_of(device.begin(), device.end(),
                                  [](unsigned char c) { return std::isdigit(c) != 0; });
  if (digits) {
    if (device.size() > 3) return "device index '" + device + "' is out of range";
    *path = "/dev/video" + device;
  } else {
    *path = device;
  }
  return "";
}

std::string open_camera(const std::string& device, const CameraSettings& s, cv::VideoCapture* cap,
                        AppliedSettings* applied) {
  std::string path;
  if (std::string e = device_path(device, &path); !e.empty()) return e;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return "camera device " + path +
           " does not exist (no camera connected? `v4l2-ctl "
           "--list-devices` lists them)";
  }
  bool opened = false;
  try {
    opened = cap->open(path, cv::CAP_V4L2);
  } catch (const std::exception& ex) {
    return "camera device " + path + " cannot be opened: " + ex.what();
  }
  if (!opened || !cap->isOpened()) {
    return "camera device " + path +
           " cannot be opened with V4L2 (busy, no permission, or not a "
           "capture device)";
  }
  if (s.fourcc.size() == 4) {
    cap->set(cv::CAP_PROP_FOURCC,
             cv::VideoWriter::fourcc(s.fourcc[0], s.fourcc[1], s.fourcc[2], s.fourcc[3]));
  }
  if (s.width > 0) cap->set(cv::CAP_PROP_FRAME_WIDTH, s.width);
  if (s.height > 0) cap->set(cv::CAP_PROP_FRAME_HEIGHT, s.height);
  if (s.fps > 0) cap->set(cv::CAP_PROP_FPS, s.fps);
  if (s.exposure_s > 0) {
    // V4L2: auto exposure 1 = manual; exposure_time_absolute in units of 100 us.
    cap->set(cv::CAP_PROP_AUTO_EXPOSURE, 1);
    cap->set(cv::CAP_PROP_EXPOSURE, s.exposure_s * 1e4);
  }
  applied->width = static_cast<int>(cap->get(cv::CAP_PROP_FRAME_WIDTH));
  applied->height = static_cast<int>(cap->get(cv::CAP_PROP_FRAME_HEIGHT));
  applied->fps = cap->get(cv::CAP_PROP_FPS);
  applied->fourcc = fourcc_text(cap->get(cv::CAP_PROP_FOURCC));
  applied->exposure = cap->get(cv::CAP_PROP_EXPOSURE);
  return "";
}

void CameraNode::declare(Contract<Params>& c) {
  c.summary("V4L2 camera source (cv::VideoCapture, CAP_V4L2), stamped at grab")
      .thesis("4.3.1, 7.1")
      .description(
          "Stamps each frame with CLOCK_MONOTONIC when grab() returns, reports the settings the "
          "driver applied, counts dropped frames (stamp gaps > 1.5 periods) and stops with the "
          "graph. Fails in open() naming the device when no camera is there.")
      .example(
          "- id: down\n  type: capture.camera\n  params: {device: /dev/video0, width: 640, height: "
          "480, fps: 30, camera: down}")
      .source();
  c.output(kImage);
  c.param(&Params::device, "device", "V4L2 device: index (\"0\") or path (/dev/video0)");
  c.param(&Params::camera, "camera", "camera id put on every frame (e.g. down, forward)");
  declare_camera_settings(c);
  c.param(&Params::max_frames, "max_frames", "stop after this many frames; 0 = until stopped")
      .min(0);
}

Status CameraNode::open(Context& ctx) {
  ctx_ = &ctx;
  if (const std::string e = check_fourcc(p_.fourcc); !e.empty()) return Status::error(e);
  device_path(p_.device, &path_);
  const CameraSettings s = camera_settings_of(p_);
  if (std::string e = open_camera(p_.device, s, &cap_, &applied_); !e.empty()) {
    return Status::error(e);
  }
  ctx.info(path_ + ": " + applied_.describe());
  if ((p_.width > 0 && applied_.width != p_.width) ||
      (p_.height > 0 && applied_.height != p_.height) ||
      (p_.fps > 0 && std::abs(applied_.fps - p_.fps) > 0.01 * p_.fps)) {
    ctx.warning(path_ + ": driver applied " + applied_.describe() + " instead of the requested " +
                std::to_string(p_.width) + "x" + std::to_string(p_.height) + " @ " +
                format_param_value(p_.fps) + " fps");
  }
  const double fps = applied_.fps > 0 ? applied_.fps : p_.fps;
  gaps_ = std::make_unique<FrameGapDetector>(fps > 0 ? 1.0 / fps : 0.0);
  return Status::ok();
}

Status CameraNode::produce(OutputSet& out) {
  if (ctx_->stop_requested()) return Status::end_of_stream();
  if (p_.max_frames > 0 && index_ >= p_.max_frames) return Status::end_of_stream();
  if (!cap_.grab()) {
    if (ctx_->stop_requested()) return Status::end_of_stream();
    return Status::error(path_ + ": grab of frame " + std::to_string(index_) +
                         " failed (camera unplugged or driver error)");
  }
  const std::int64_t stamp = monotonic_ns();
  msg::ImageFrame f;
  f.camera = p_.camera;
  f.index = index_;
  if (!cap_.retrieve(f.image) || f.image.empty()) {
    return Status::error(path_ + ": frame " + std::to_string(index_) + " could not be decoded");
  }
  if (p_.grey && f.image.channels() == 3) cv::cvtColor(f.image, f.image, cv::COLOR_BGR2GRAY);
  if (const std::int64_t dropped = gaps_->add(stamp); dropped > 0) {
    ctx_->count("dropped_frames", dropped);
  }
  ctx_->count("frames");
  ++index_;
  out.emit(kImage, stamp, std::move(f));
  return Status::ok();
}

Status CameraNode::close(Context&) {
  cap_.release();
  return Status::ok();
}

}  // namespace furrow::capture

FURROW_REGISTER_NODE(furrow::capture::CameraNode, "capture.camera")
