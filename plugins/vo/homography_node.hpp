// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <string>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "vo/common_node.hpp"
#include "vo/plane_motion.hpp"

namespace furrow::vo {

// vo.homography: vehicle motion from an image flow field by the ground-plane homography of the
// frame pair (robust: RANSAC or LMedS), decomposed with the ground's normal into the camera's 3-D
// rotation and its translation over the height (plane_motion.hpp). The heading change is the
// rotation about the ground normal, so roll and pitch changes do not enter it; the height change
// comes from the translation along the normal and is tracked, not assumed. Use it in place of
// vo.ground_projection + vo.icr / vo.rigid_motion when the camera tilts (uneven soil, a flying
// camera) or its height changes.
//
// Input `flow` (image FlowField, px of the undistorted image, from vo.klt). Output
// `displacement` (GroundDisplacement): pose of body(k) in body(k-1), the body `ahead` m behind
// and `lateral` m right of the camera's foot point, as vo.ground_projection's mounting.
//
//   - id: motion
//     type: vo.homography
//     params: {calibration: "${dataset}/calib/down.yaml", height: 0.6, ahead: 0.75}
//     inputs: {flow: klt.flow}
class HomographyNode : public Node {
 public:
  // The plane-motion fit's options (min_points is the parameter min_tracks) + the node's own.
  struct Params : PlaneMotionParams {
    std::string calibration;
    double fx = 0.0, fy = 0.0, cx = -1.0, cy = -1.0;
    double height = 0.5;
    double tilt = 1.5707963267948966;
    double ahead = 0.75;
    double lateral = 0.0;
    double yaw = 0.0;
    std::string height_mode = "tracked";
    double height_time_constant = 2.0;
    double min_variance = 1e-10;
  };
  static constexpr Input<msg::FlowField> kFlow{"flow", "image field (px) from vo.klt"};
  static constexpr Output<msg::GroundDisplacement> kDisplacement{
      "displacement", "body(k) in body(k-1): dx, dy (m), dtheta (rad) with variances"};
  static void declare(Contract<Params>& c);

  explicit HomographyNode(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

  // The camera height the node uses now (tracked from `height` by the frames' height changes).
  double height() const { return height_; }

 private:
  cv::Matx33d camera_matrix(cv::Size size) const;

  Params p_;
  cv::Matx33d calib_k_ = cv::Matx33d::eye();
  cv::Size calib_size_;
  double height_ = 0.0;
  bool first_ = true;
  std::vector<cv::Point2f> prev_px_, cur_px_;
  Context* ctx_ = nullptr;
};

}  // namespace furrow::vo
