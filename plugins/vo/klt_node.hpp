// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <string>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "vo/common_node.hpp"
#include "vo/klt_tracker.hpp"

namespace furrow::vo {

// vo.klt: Shi-Tomasi corners tracked with pyramidal Lucas-Kanade (thesis 4.2, 4.2.1), with
// forward-backward and residual outlier checks, as an image flow field.
//
// Input `image` (ImageFrame, grey or BGR, undistorted). Output `flow` (FlowField, pixels of that
// image, u right, v down): one track per feature followed from the previous frame, quality =
// (1 - fb_error / max_fb_error) * (1 - residual / max_residual) in 0..1; field confidence = the share
// of the features alive in the previous frame that survived (0 without tracks). The first frame,
// the first after a size change and uniform frames give a field with no tracks and confidence 0.
//
//   - id: klt
//     type: vo.klt
//     params: {max_features: 200, win_size: 21}
//     inputs: {image: undistort.image}
class KltNode : public Node {
 public:
  // The tracker's own options are the parameters: defaults and meanings live in KltParams only.
  // reset_on_size_change is not one: the node restarts tracking itself on a size change.
  using Params = KltParams;
  static constexpr Input<msg::ImageFrame> kImage{"image", "camera frames in stamp order"};
  static constexpr Output<msg::FlowField> kFlow{
      "flow", "image field (px): tracks previous -> current frame with quality 0..1"};
  static void declare(Contract<Params>& c);

  explicit KltNode(const Params& p);
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

 private:
  Params p_;
  KltTracker tracker_;
  FrameGate gate_;
  Context* ctx_ = nullptr;
};

}  // namespace furrow::vo
