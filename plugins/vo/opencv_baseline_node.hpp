// SPDX-License-Identifier: Apache-2.0
#pragma once
#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "vo/common_node.hpp"
#include "vo/opencv_baseline.hpp"

namespace furrow::vo {

// vo.opencv_baseline: the plain OpenCV visual odometry (vo/opencv_baseline.hpp) as a node, so a
// graph runs it on the same frames as the Furrow chains: goodFeaturesToTrack + calcOpticalFlowPyrLK
// + estimateAffinePartial2D per frame pair.
//
// Input `image` (ImageFrame, undistorted). Output `flow` (FlowField, pixels): the fitted
// similarity sampled as a `grid` x `grid` lattice of vectors over the image (cur = lattice point,
// prev = where the similarity says it came from), so that vo.ground_projection and a rigid fit
// (vo.rigid_motion) turn it into metres and a heading change equal to the similarity's rotation,
// with the geometry every other chain uses. Track quality and field confidence are the share of
// tracked corners that were RANSAC inliers. A frame without a fit gives an empty field
// (degraded: no_fit).
//
//   - id: flow
//     type: vo.opencv_baseline
//     inputs: {image: undistort.out}
class OpenCvBaselineNode : public Node {
 public:
  struct Params : OpenCvBaselineParams {  // the baseline's options + the node's own
    int grid = 5;
  };
  static constexpr Input<msg::ImageFrame> kImage{"image", "camera frames in stamp order"};
  static constexpr Output<msg::FlowField> kFlow{
      "flow", "image field (px): the frame pair's similarity sampled on a grid"};
  static void declare(Contract<Params>& c);

  explicit OpenCvBaselineNode(const Params& p);
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

 private:
  Params p_;
  OpenCvBaseline core_;
  FrameGate gate_;
  Context* ctx_ = nullptr;
};

}  // namespace furrow::vo
