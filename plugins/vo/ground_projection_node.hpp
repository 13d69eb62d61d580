// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <optional>
#include <string>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "vo/common_node.hpp"
#include "vo/ground_projection.hpp"

namespace furrow::vo {

// vo.ground_projection: image flow field (px) -> ground flow field (m, body frame), thesis 4.3.1
// (downward camera, constant metres per pixel), 4.4.3 and eq. 4.7-4.9 (pinhole camera at height h
// with its optical axis `tilt` below the horizontal; pi/2 = straight down).
//
// Input `flow` (FlowField, pixels of the undistorted image). Output `flow` (GroundFlow: prev/cur
// in metres in the body frame, x forward, y left, origin at the axle centre). Tracks whose ends are above the horizon, non-finite or below
// `min_quality` are dropped, and so are
// those farther than `max_range` from the camera's foot point (a tilted camera's far field);
// confidence, dt, camera, quality, id and age pass through.
// Intrinsics come from `calibration` (OpenCV FileStorage YAML, scaled to the flow's image size,
// so an undistort node that resizes needs no second file) or from fx/fy/cx/cy (px, at the flow's
// image size). The camera sits `ahead` m in front of the axle, `lateral` m to the left, `height`
// m above the ground. Eq. 4.7 in YAML: tilt = atan(H / D).
//
//   - id: project
//     type: vo.ground_projection
//     params: {model: pinhole, calibration: "${dataset}/calib/down.yaml", height: 0.6,
//              ahead: 0.75, tilt: 1.5707963267948966}
//     inputs: {flow: klt.flow}
class GroundProjectionNode : public Node {
 public:
  struct Params {
    std::string model = "pinhole";
    std::string calibration;
    double fx = 0.0, fy = 0.0, cx = -1.0, cy = -1.0;
    double metres_per_px_u = 0.0, metres_per_px_v = 0.0;
    double height = 0.5;
    double tilt = 1.5707963267948966;
    double ahead = 0.75;
    double lateral = 0.0;
    double yaw = 0.0;
    double min_quality = 0.0;
    double max_range = 0.0;
  };
  static constexpr Input<msg::FlowField> kFlowIn{"flow", "image field (px) from vo.klt or vo.phase_correlation"};
  static constexpr Output<msg::GroundFlow> kFlowOut{"flow",
                                                    "ground flow (m, body frame), same stamp"};
  static void declare(Contract<Params>& c);

  explicit GroundProjectionNode(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

  // The projector used for frames of this size (built on the first frame and on size changes).
  Status projector_for(cv::Size size, const GroundProjector** projector);

 private:
  Params p_;
  Context* ctx_ = nullptr;
  cv::Size calib_size_;        // image size of the calibration file, empty if none
  cv::Matx33d calib_k_;        // camera matrix of the calibration file
  cv::Size size_;              // size the projector was built for
  std::optional<GroundProjector> projector_;
};

}  // namespace furrow::vo
