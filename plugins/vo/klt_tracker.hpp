// SPDX-License-Identifier: Apache-2.0
#pragma once
// Shi-Tomasi corners tracked with pyramidal Lucas-Kanade (thesis 4.2, 4.2.1) -> sparse flow field.
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "vo/phase_correlation.hpp"

namespace furrow::vo {

struct KltParams {
  int max_features = 200;       // features kept alive
  double quality_level = 0.01;  // Shi-Tomasi: fraction of the best corner's min eigenvalue
  double min_distance = 8.0;    // px between features (detection and replenish mask)
  int block_size = 3;           // Shi-Tomasi covariance window
  cv::Size win_size{21, 21};    // LK window per pyramid level
  int max_level = 3;            // pyramid levels above the base
  int max_iterations = 30;      // LK termination
  double epsilon = 0.01;        // px, LK termination
  double min_eig_threshold = 1e-4;
  double max_fb_error = 0.5;   // px: forward-backward round trip must return within this
  double max_residual = 12.0;  // mean |I1 - I0| over the window (grey levels), cv err output
  int border = 4;              // px: tracks ending closer to the border are dropped
  // Replenish when the live count falls below replenish_fraction * max_features, or when fewer than
  // min_occupied_fraction of the grid cells hold a feature (features clustered in one area).
  double replenish_fraction = 0.7;
  int grid_cols = 8;
  int grid_rows = 6;
  double min_occupied_fraction = 0.6;
  // Backward (verification) pass starts at the original position and needs fewer levels.
  int fb_max_level = 0;
  // Window of the backward pass, px (0: win_size). It only verifies a track: it starts at the
  // feature's previous position, within a fraction of a pixel of its answer, so it needs less
  // support than the forward search. 11 (vs 21) cut the pass from 0.28 to 0.11 ms per frame with
  // the same surviving tracks (docs/vo.md).
  int fb_win_size = 11;
  // Carried features start LK at prev + their last flow (constant velocity), new features at
  // prev + the median flow; the residual motion is small, so LK runs on pyramid levels
  // 0..predicted_max_level only (0: the full-resolution level alone, 1 was 0.25 ms more per frame;
  // with the motion prior below the prediction lands within a pixel or two). Features that fail
  // are retried once over the full pyramid from the prior (or zero motion).
  bool predict_motion = true;
  int predicted_max_level = 0;
  // Global motion prior: the whole frame's translation by phase correlation (thesis 4.1) of pyramid
  // level prior_level (2: 80x60 at 320x240), after dividing each pixel by its local mean
  // (Gaussian, prior_normalize_sigma px at that level) so that illumination edges fixed in the
  // image (the vehicle's own shadow, vignetting) do not pull it to zero. Every LK search starts
  // from it: carried features at prior + (their last flow - last median flow), new ones at the
  // prior. Without it, coarse pyramid levels see mostly the shadow edge and large motions
  // (15 fps) lock onto zero; wrong tracks then corrupt the constant-velocity prediction. A
  // response below prior_min_response (no texture, unrelated frames) falls back to constant
  // velocity. The prior only has to land within LK's reach, so a coarse level is enough.
  bool motion_prior = true;
  int prior_level = 2;
  double prior_normalize_sigma = 2.0;
  double prior_min_response = 0.05;
  // Illumination-edge mask: no features where an illumination edge that stays put in the image
  // (the rim of the vehicle's own shadow, a glare spot) reaches into the LK window; tracks ending
  // there are dropped (they are dragged towards zero flow and bend the heading).
  //  - kStationary (default) measures that property over two frames. On pyramid level
  //    edge_mask_level, L = log(Gaussian(edge_mask_sigma) * I + 1). The previous frame's L is
  //    warped by the frame's own image motion (a robust affine fit of this frame's tracks), so the
  //    moving ground cancels in r = L_cur - warp(L_prev): what is left is illumination that did
  //    not move with the ground (a global gain change is a constant, taken out as r's median). A
  //    pixel is on a static edge where the current frame has an edge (|grad L| >
  //    edge_mask_threshold) and |r - median r| > edge_mask_change. High-contrast texture moves
  //    with the ground and leaves r near 0. Frames whose median flow is below
  //    edge_mask_min_motion px cannot tell static from moving: the last mask is kept where the
  //    current frame still has an edge at the same place, as a static rim does.
  //  - kGradient: the earlier rule, |grad Gaussian(I)| / Gaussian(I) > edge_mask_threshold on the
  //    current frame alone. It reads real high-contrast texture as shadow (a lab floor: 42 % of
  //    pixels above 0.05, 89 % of the frame masked); kept for A/B runs.
  enum class EdgeMaskMode { kStationary, kGradient };
  bool edge_mask = true;
  EdgeMaskMode edge_mask_mode = EdgeMaskMode::kStationary;
  int edge_mask_level = 1;
  double edge_mask_sigma = 4.0;
  double edge_mask_threshold = 0.05;
  double edge_mask_change = 0.08;     // |r - median r| (log brightness) the ground does not explain
  double edge_mask_min_motion = 2.0;  // px (full resolution), median flow needed to decide
  // Photometric check. kGainBias (default): a track whose mean |I1 - I0| over the window exceeds
  // max_residual is measured again with the window's gain and bias removed (I1 ~ a I0 + b by the
  // windows' means and standard deviations), and kept if that residual is within max_residual:
  // an auto-exposure step (11.7 % brighter) otherwise rejects every track of the frame.
  // kAbsolute: the raw LK residual only (the earlier rule).
  enum class ResidualMode { kGainBias, kAbsolute };
  ResidualMode residual_mode = ResidualMode::kGainBias;
  bool reset_on_size_change = true;  // false: a size change is a precondition violation (throws)
};

struct Track {
  cv::Point2f prev_pt;    // position in the previous frame, px
  cv::Point2f cur_pt;     // position in the current frame, px
  float fb_error = 0.0f;  // forward-backward round-trip error, px (quality: lower is better)
  float residual = 0.0f;  // LK photometric residual (cv::calcOpticalFlowPyrLK err)
  std::int64_t id = 0;    // stable across frames
  int age = 0;            // frames this feature has been tracked, 1 for a fresh track
};

struct FlowField {
  std::vector<Track> tracks;  // flow vectors previous -> current frame
  cv::Size image_size;
  int detected = 0;    // features added to the live set in this frame (tracked next frame)
  int lost = 0;        // live features rejected in this frame
  bool reset = false;  // this frame started a new sequence (first frame or size change)
  // Share of the frame where the illumination-edge mask keeps features out (0: mask off or empty);
  // the node names "masked" as the reason when a frame ends without tracks.
  double masked_fraction = 0.0;
};

// Tracks features from frame to frame. Each frame's pyramid (with derivatives) is built once and
// reused as "previous" for the next frame; detection only runs to replenish the live set, masked
// around the surviving features. Thread safety: one instance per stream; process() mutates state.
class KltTracker {
 public:
  explicit KltTracker(KltParams params = {});

  // frame: CV_8UC1 or CV_8UC3 (converted to grey). Empty frames return an empty field and keep the
  // state. The first frame (or the first after a size change) returns no tracks and reset = true.
  FlowField process(const cv::Mat& frame);
  void reset();

  const KltParams& params() const { return params_; }
  std::size_t live_features() const { return points_.size(); }
  // The last frame's motion prior (full-resolution px), valid when the correlation peak was strong.
  const PhaseShift& last_prior() const { return prior_shift_; }
  // Share of the frame inside the (grown) illumination-edge mask after the last process().
  double masked_fraction() const;
  // The grown mask (CV_8U, 255 = masked) on pyramid level edge_mask_level; empty when none.
  const cv::Mat& edge_mask() const { return edge_mask_; }

 private:
  bool needs_replenish() const;
  void replenish(const cv::Mat& grey, FlowField& out);
  void estimate_prior();
  void build_gradient_edge_mask();
  // Stationarity mask from this frame's accepted tracks (prev -> cur, full-resolution px).
  void build_stationary_edge_mask(const std::vector<cv::Point2f>& from,
                                  const std::vector<cv::Point2f>& to);
  void grow_edge_mask();
  bool in_edge_mask(const cv::Point2f& p) const;
  bool residual_ok(std::size_t i);

  KltParams params_;
  cv::Size size_;
  cv::Mat grey_;  // colour conversion buffer
  std::vector<cv::Mat> prev_pyr_, cur_pyr_;
  std::vector<cv::Point2f> points_;  // live features in the previous frame
  std::vector<std::int64_t> ids_;
  std::vector<int> ages_;
  std::vector<cv::Point2f> velocity_;  // last flow of each live feature, px/frame
  cv::Point2f median_flow_{0.0f, 0.0f};
  PhaseCorrelator prior_correlator_;
  PhaseShift prior_shift_;
  cv::Mat prior_f32_, prior_mean_, prior_norm_;
  int edge_level_used_ = 0;
  cv::Mat edge_f32_, edge_mean_, edge_gx_, edge_gy_, edge_mag_;
  cv::Mat edge_mask_;  // CV_8U at edge_level_used_, grown by the LK half window; empty: none
  cv::Mat edge_core_;  // the static-edge pixels before growing (kept across frames)
  cv::Mat log_cur_, log_prev_, log_warped_, edge_lx_, edge_ly_;
  cv::Mat edge_plx_, edge_ply_;  // the previous frame's gradient of L (swapped with edge_lx_/ly_)
  std::vector<float> sample_;
  std::vector<cv::Point2f> level_from_, level_to_;
  cv::Mat map_x_, map_y_;
  std::vector<double> map_u_, map_uu_;  // per-column terms of the flow model
  std::vector<float> gain_residual_;  // per live feature: -1 not computed yet
  cv::Mat patch0_, patch1_;
  std::vector<cv::Point2f> mask_from_, mask_to_;
  std::vector<unsigned char> accepted_;
  std::int64_t next_id_ = 0;
  bool has_prev_ = false;
  // Scratch buffers reused across frames.
  std::vector<cv::Point2f> fwd_, back_;
  std::vector<unsigned char> status_fwd_, status_back_;
  std::vector<float> err_fwd_, err_back_;
  std::vector<cv::Point2f> retry_prev_, retry_cur_;
  std::vector<unsigned char> retry_status_;
  std::vector<float> retry_err_;
};

}  // namespace furrow::vo
