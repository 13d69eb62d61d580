#pragma once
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
  struct Params {
    int max_features = 200;
    double quality_level = 0.01;
    double min_distance = 8.0;
    int block_size = 3;
    int win_size = 21;
    int max_level = 3;
    int max_iterations = 30;
    double epsilon = 0.01;
    double min_eig_threshold = 1e-4;
    double max_fb_error = 0.5;
    double max_residual = 12.0;
    int border = 4;
    double replenish_fraction = 0.7;
    int grid_cols = 8;
    int grid_rows = 6;
    double min_occupied_fraction = 0.6;
    int fb_max_level = 0;
    bool predict_motion = true;
    int predicted_max_level = 1;
    bool motion_prior = true;
    int prior_level = 2;
    double prior_normalize_sigma = 2.0;
    double prior_min_response = 0.05;
    bool edge_mask = true;
    int edge_mask_level = 1;
    double edge_mask_sigma = 4.0;
    double edge_mask_threshold = 0.05;
  };
  static constexpr Input<msg::ImageFrame> kImage{"image", "camera frames in stamp order"};
  static constexpr Output<msg::FlowField> kFlow{
      "flow", "image field (px): tracks previous -> current frame with quality 0..1"};
  static void declare(Contract<Params>& c);

  explicit KltNode(const Params& p);
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

  static KltParams to_core(const Params& p);

 private:
  Params p_;
  KltTracker tracker_;
  FrameGate gate_;
  Context* ctx_ = nullptr;
};

}  // namespace furrow::vo
