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
  // Illumination-edge mask: pixels of pyramid level edge_mask_level whose smoothed brightness
  // (Gaussian of edge_mask_sigma px at that level) changes by more than edge_mask_threshold
  // (relative, per pixel of that level: |grad mean| / mean) mark an illumination edge, e.g. the
  // rim of the vehicle's shadow, which stays put in the image while the ground moves under it.
  // Features whose LK window reaches into it are not detected there and tracks ending in it are
  // dropped (they are dragged towards zero flow and bend the heading). The shadow rim of the
  // rendered tractor reaches 0.06-0.1; the rendered soil stays below 0.025, but real photos do
  // not (gravel, grass, brick: 10-16 % of pixels above 0.03, 0-2.7 % above 0.05).
  bool edge_mask = true;
  int edge_mask_level = 1;
  double edge_mask_sigma = 4.0;
  double edge_mask_threshold = 0.05;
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

 private:
  bool needs_replenish() const;
  void replenish(const cv::Mat& grey, FlowField& out);
  void estimate_prior();
  void build_edge_mask();
  bool in_edge_mask(const cv::Point2f& p) const;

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
  cv::Mat edge_mask_;  // CV_8U at edge_level_used_; empty: no edge in this frame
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
