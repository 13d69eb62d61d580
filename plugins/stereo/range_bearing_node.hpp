// SPDX-License-Identifier: Apache-2.0
#pragma once
// stereo.range_bearing (thesis 5.1, 5.4, 5.5; eq. 5.12-5.13): turns the tag's disparity into
// the range and bearing of the vehicle from the station, with a 2x2 covariance, and the world
// position it implies.
//
// Depth: pinhole (eq. 5.12 with doffs) z = f B / (d + doffs) from a stereo calibration file or the
// focal_px / baseline_m / cx_px / doffs_px parameters, or a fitted range curve (5.5, YAML with
// model inverse|poly2, see stereo_geometry.hpp). Lateral x from the mean tag column; range =
// sqrt(x^2 + z^2); bearing = station_theta + pan + atan2(z, x) (world frame, rad); world (x, y)
// by eq. 5.13 plus the station position. The pan angle is the newest `servo` packet's
// applied_pan_angle (latest policy), else the tag's pan_angle.
//
// Covariance over (range, bearing): first-order propagation of sigma_disparity (divided by the
// NCC score, so weak matches count less) and sigma_u, plus sigma_pan on the bearing; for the
// pinhole law sigma_z = z^2 / (f B) * sigma_d. The defaults are the simulated station's
// sub-pixel errors measured against ground truth (0.15 px disparity, 0.18 px column; its recorded
// pan angle is exact, so sigma_pan 0); a live rig pins its own (graphs/station_live.yaml,
// docs/fusion.md "Noise model"). Disparity <= 0, non-finite input, a tag not found,
// confidence below min_confidence or a range outside [min_range, max_range] give valid = false
// (zero covariance, zero confidence), never a made-up measurement.
//
//   - id: range
//     type: stereo.range_bearing
//     params: {calibration: calib/stereo.yaml, sigma_disparity: 0.3}
//     inputs: {tag: match.tag, servo: camera.servo}
#include <optional>
#include <string>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "stereo/stereo_geometry.hpp"

namespace furrow::stereo {

class RangeBearingNode : public Node {
 public:
  struct Params {
    std::string calibration;
    double focal_px = 700.0;
    double cx_px = 319.5;
    double baseline_m = 0.40;
    double doffs_px = 0.0;
    std::string range_curve;
    double sigma_disparity = 0.15;
    double sigma_u = 0.18;
    double sigma_pan = 0.0;
    double min_confidence = 0.1;
    double min_range = 0.5;
    double max_range = 40.0;
    double station_x = 0.0;
    double station_y = 0.0;
    double station_theta = 0.0;
    std::string pan = "applied";
  };
  static constexpr Input<msg::TagObservation> kTag{"tag", "matched tag (disparity, left_px, right_px)"};
  static constexpr Input<msg::ServoCommand> kServo{
      "servo", "pan servo state; its applied_pan_angle is the pan of the pair", true};
  static constexpr Output<msg::RangeBearing> kRange{
      "range", "range (m), bearing (rad, world), 2x2 covariance, world x/y; valid = false if none"};

  static void declare(Contract<Params>& c);
  explicit RangeBearingNode(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

  // One measurement from a tag (also used by the benchmark and the tests).
  msg::RangeBearing measure(const msg::TagObservation& tag, double pan_rad, std::string* reason) const;
  const StereoCalibration& calibration() const { return calib_; }

 private:
  Params p_;
  StereoCalibration calib_;
  std::optional<RangeCurve> curve_;
  Context* ctx_ = nullptr;
};

}  // namespace furrow::stereo
