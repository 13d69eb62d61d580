// SPDX-License-Identifier: Apache-2.0
#pragma once
// stereo.rectify: undistorts and rectifies both images of an ImagePair from a stereo
// calibration (thesis 5.5), so corresponding points lie on the same image row (eq. 5.8) and
// disparity gives depth by eq. 5.12. Optionally resizes to the working resolution in the same
// remap (P1, P2 and Q scaled to match).
//
// The calibration file is what `furrow calibrate stereo` writes (image_width, image_height,
// camera_matrix_left/_right, distortion_coefficients_left/_right, R, T, R1, R2, P1, P2, Q,
// baseline). Remap tables are built once in open() (CV_16SC2). `write_calibration` writes the
// rectified geometry at the output size: camera_matrix (rectified left intrinsics, zero
// distortion), P1, P2, Q, baseline (m); stereo range nodes read f = P1(0,0), cx = P1(0,2) and the
// baseline from it.
//
// Input  in:  ImagePair, raw left/right images of the calibrated size.
// Output out: ImagePair, rectified, width x height, same ids, indices and stamp.
//
//   - id: rectify
//     type: stereo.rectify
//     params: {calibration: calib/station.yaml, write_calibration: ${out}/station_rect.yaml}
//     inputs: {in: station.pair}
#include <string>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "undistort/rectify_maps.hpp"

namespace furrow::undistort {

class StereoRectifyNode : public Node {
 public:
  struct Params {
    std::string calibration;
    int width = 0;
    int height = 0;
    std::string interpolation = "linear";
    std::string write_calibration;
  };
  static constexpr Input<msg::ImagePair> kIn{"in", "raw stereo pair of the calibrated size"};
  static constexpr Output<msg::ImagePair> kOut{"out", "rectified pair, width x height"};
  static void declare(Contract<Params>& c);

  explicit StereoRectifyNode(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

  const StereoMaps& maps() const { return maps_; }

 private:
  Params p_;
  std::string path_;
  StereoCalibrationFile calib_;
  StereoMaps maps_;
  int interpolation_ = 1;
};

}  // namespace furrow::undistort
