// SPDX-License-Identifier: Apache-2.0
#pragma once
// undistort: removes lens distortion from every ImageFrame (thesis 4.4.5 step 1), optionally
// resizing to the working resolution (the thesis compares 640x480, 320x240, 160x120) in the same
// remap.
//
// The calibration file (OpenCV FileStorage YAML: image_width, image_height, camera_matrix,
// distortion_coefficients; `furrow calibrate mono` writes it) is read once in open(), and the
// remap tables are built once, in 16-bit fixed point (CV_16SC2) for speed. Each frame is one
// cv::remap straight to the output size. Output intrinsics are the calibrated camera matrix
// scaled to the output size (alpha < 0), or cv::getOptimalNewCameraMatrix (alpha 0..1); the output
// has no distortion. Downstream nodes read them from `write_calibration`, a camera file written
// in open() (zero distortion, output size).
//
// Input  in:  ImageFrame, raw camera image of the calibrated size (any depth / channels).
// Output out: ImageFrame, same camera id, index and stamp, undistorted, width x height.
//
//   - id: undistort
//     type: undistort
//     params: {calibration: calib/down.yaml, width: 320, height: 240,
//              write_calibration: ${out}/down_320.yaml}
//     inputs: {in: camera.image}
#include <filesystem>
#include <string>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "undistort/rectify_maps.hpp"

namespace furrow::undistort {

// "nearest" / "linear" / "cubic" -> cv::INTER_*; -1 for anything else.
int interpolation_from_name(const std::string& name);
// Output size from width/height params (0, 0 = calibration size); "" or why they are bad.
std::string output_size_from_params(int width, int height, cv::Size calibrated, cv::Size* out);

class UndistortNode : public Node {
 public:
  struct Params {
    std::string calibration;
    std::string camera = "auto";
    int width = 0;
    int height = 0;
    double alpha = -1.0;
    std::string interpolation = "linear";
    std::string write_calibration;
  };
  static constexpr Input<msg::ImageFrame> kIn{"in", "raw image of the calibrated size"};
  static constexpr Output<msg::ImageFrame> kOut{"out", "undistorted image, width x height"};
  static void declare(Contract<Params>& c);

  explicit UndistortNode(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

  // Valid after open(): the tables and the intrinsics of the output images.
  const RemapTable& table() const { return table_; }
  const CameraCalibration& calibration() const { return calib_; }

 private:
  Params p_;
  std::string path_;
  CameraCalibration calib_;
  RemapTable table_;
  int interpolation_ = 1;
};

}  // namespace furrow::undistort
