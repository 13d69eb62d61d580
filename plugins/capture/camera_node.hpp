// SPDX-License-Identifier: Apache-2.0
#pragma once
// capture.camera: a V4L2 camera (USB web camera, thesis 4.3.1, 7.1: 640x480) through
// cv::VideoCapture with the CAP_V4L2 backend.
//
// Requests width x height at fps, a FOURCC and a fixed exposure where the driver allows, then
// reads back and reports (info line, and a warning when it differs) what the driver applied.
// Each frame is stamped with CLOCK_MONOTONIC right after grab() returns (the moment the driver
// handed over the newest buffer), so stamps of several cameras and the rest of the machine share
// one clock. Frames lost between grabs are counted in `dropped_frames` (a stamp gap longer than
// 1.5 frame periods; OpenCV does not expose the V4L2 buffer sequence number). Stops when the
// graph stops (ctx.stop_requested(), polled between grabs) or after max_frames.
//
// No camera: open() fails naming the device ("/dev/video0 does not exist ...").
//
// Output image: ImageFrame (camera id, frame index from 0, BGR or grey).
//
//   - id: down
//     type: capture.camera
//     params: {device: /dev/video0, width: 640, height: 480, fps: 30, camera: down}
#include <memory>
#include <opencv2/videoio.hpp>
#include <string>

#include "capture/capture_common.hpp"
#include "furrow/messages.hpp"
#include "furrow/node.hpp"

namespace furrow::capture {

// Camera settings shared by capture.camera and capture.stereo_camera.
struct CameraSettings {
  int width = 640;
  int height = 480;
  double fps = 30.0;
  double exposure_s = 0.0;  // 0 = automatic exposure
  std::string fourcc;       // "" = driver default, else e.g. "MJPG", "YUYV"
  bool grey = false;
};

// What the driver applied after the requests.
struct AppliedSettings {
  int width = 0, height = 0;
  double fps = 0.0;
  std::string fourcc;
  double exposure = 0.0;  // driver units (V4L2 exposure_time_absolute: 100 us)
  std::string describe() const;
};

// The settings parameters of a camera node whose Params has width, height, fps, exposure, fourcc
// and grey (capture.camera, capture.stereo_camera): declared once, read once, checked once.
template <class P>
void declare_camera_settings(Contract<P>& c) {
  c.param(&P::width, "width", "requested width; 0 = driver default").unit("px").range(0, 8192);
  c.param(&P::height, "height", "requested height; 0 = driver default").unit("px").range(0, 8192);
  c.param(&P::fps, "fps", "requested frame rate; 0 = driver default").unit("Hz").range(0, 1000);
  c.param(&P::exposure, "exposure", "fixed exposure time; 0 = automatic").unit("s").range(0, 1);
  c.param(&P::fourcc, "fourcc", "pixel format (MJPG, YUYV, ...); empty = driver default");
  c.param(&P::grey, "grey", "convert frames to 8-bit grey");
}
template <class P>
CameraSettings camera_settings_of(const P& p) {
  return CameraSettings{p.width, p.height, p.fps, p.exposure, p.fourcc, p.grey};
}
// "" when valid, else the message for the fourcc parameter.
inline std::string check_fourcc(const std::string& fourcc) {
  if (fourcc.empty() || fourcc.size() == 4) return "";
  return "fourcc must have 4 characters, got '" + fourcc + "'";
}

// "0" or "/dev/video0" -> device path; "" or a message when `device` is neither.
std::string device_path(const std::string& device, std::string* path);
// Opens and configures one V4L2 device; on failure a message naming the device.
std::string open_camera(const std::string& device, const CameraSettings& s, cv::VideoCapture* cap,
                        AppliedSettings* applied);

class CameraNode : public Node {
 public:
  struct Params {
    std::string device = "0";
    std::string camera = "camera";
    int width = 640;
    int height = 480;
    double fps = 30.0;
    double exposure = 0.0;
    std::string fourcc;
    bool grey = false;
    std::int64_t max_frames = 0;
  };
  static constexpr Output<msg::ImageFrame> kImage{"image", "one camera frame, stamped at grab"};
  static void declare(Contract<Params>& c);

  explicit CameraNode(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status produce(OutputSet& out) override;
  Status close(Context& ctx) override;

 private:
  Params p_;
  Context* ctx_ = nullptr;
  cv::VideoCapture cap_;
  AppliedSettings applied_;
  std::unique_ptr<FrameGapDetector> gaps_;
  std::string path_;
  std::int64_t index_ = 0;
};

}  // namespace furrow::capture
