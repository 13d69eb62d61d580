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
  struct Params {  // defaults: KltParams'
    int max_features = KltParams{}.max_features;
    double quality_level = KltParams{}.quality_level;
    double min_distance = KltParams{}.min_distance;
    int block_size = KltParams{}.block_size;
    int win_size = KltParams{}.win_size.width;
    int max_level = KltParams{}.max_level;
    int max_iterations = KltParams{}.max_iterations;
    double epsilon = KltParams{}.epsilon;
    double min_eig_threshold = KltParams{}.min_eig_threshold;
    double max_fb_error = KltParams{}.max_fb_error;
    double max_residual = KltParams{}.max_residual;
    int border = KltParams{}.border;
    double replenish_fraction = KltParams{}.replenish_fraction;
    int grid_cols = KltParams{}.grid_cols;
    int grid_rows = KltParams{}.grid_rows;
    double min_occupied_fraction = KltParams{}.min_occupied_fraction;
    int fb_max_level = KltParams{}.fb_max_level;
    int fb_win_size = KltParams{}.fb_win_size;
    bool predict_motion = KltParams{}.predict_motion;
    int predicted_max_level = KltParams{}.predicted_max_level;
    bool motion_prior = KltParams{}.motion_prior;
    int prior_level = KltParams{}.prior_level;
    double prior_normalize_sigma = KltParams{}.prior_normalize_sigma;
    double prior_min_response = KltParams{}.prior_min_response;
    bool edge_mask = KltParams{}.edge_mask;
    std::string edge_mask_mode = "stationary";
    double edge_mask_change = KltParams{}.edge_mask_change;
    double edge_mask_min_motion = KltParams{}.edge_mask_min_motion;
    std::string residual = "gain_bias";
    int edge_mask_level = KltParams{}.edge_mask_level;
    double edge_mask_sigma = KltParams{}.edge_mask_sigma;
    double edge_mask_threshold = KltParams{}.edge_mask_threshold;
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
