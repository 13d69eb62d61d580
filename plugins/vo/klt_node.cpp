// SPDX-License-Identifier: Apache-2.0
#include "vo/klt_node.hpp"

#include <algorithm>
#include <cmath>

#include "furrow/plugin.hpp"

namespace furrow::vo {
namespace {

// A frame whose edge mask covers at least this share: "masked" is the reason when it ends without
// tracks, and it is counted (mostly_masked) when some tracks survived.
constexpr double kMostlyMasked = 0.5;

}  // namespace

void KltNode::declare(Contract<Params>& c) {
  c.summary("Shi-Tomasi + pyramidal Lucas-Kanade feature tracking -> image flow field (px)");
  c.description(
      "Features are carried from frame to frame and replenished when too few survive or they "
      "cluster; each track passed a forward-backward round trip and a photometric residual check. "
      "Frames whose stamp is not after the previous one are rejected (counter out_of_order); a "
      "frame size change restarts tracking (counter size_changes).");
  c.thesis("4.2, 4.2.1");
  c.example("- id: klt\n  type: vo.klt\n  params: {max_features: 200}\n"
            "  inputs: {image: undistort.image}");
  c.input(kImage);
  c.output(kFlow);
  c.param(&Params::max_features, "max_features", "features kept alive").range(2, 10000);
  c.param(&Params::quality_level, "quality_level",
          "Shi-Tomasi: fraction of the best corner's minimum eigenvalue")
      .range(1e-6, 1.0);
  c.param(&Params::min_distance, "min_distance", "distance between features").range(0, 200).unit("px");
  c.param(&Params::block_size, "block_size", "Shi-Tomasi covariance window").range(2, 31).unit("px");
  c.param(&Params::win_size, "win_size", "Lucas-Kanade window side per pyramid level (square)",
          kSquareSize)
      .range(5, 101)
      .unit("px");
  c.param(&Params::max_level, "max_level", "pyramid levels above the base").range(0, 8);
  c.param(&Params::max_iterations, "max_iterations", "Lucas-Kanade iterations").range(1, 1000);
  c.param(&Params::epsilon, "epsilon", "Lucas-Kanade termination step").range(1e-6, 10).unit("px");
  c.param(&Params::min_eig_threshold, "min_eig_threshold",
          "Lucas-Kanade: drop features whose gradient matrix is weaker than this")
      .range(0, 1);
  c.param(&Params::max_fb_error, "max_fb_error", "forward-backward round-trip error allowed")
      .range(1e-3, 100)
      .unit("px");
  c.param(&Params::max_residual, "max_residual",
          "mean absolute grey-level difference over the window allowed (residual gain_bias: "
          "after removing the window's gain and bias when the raw one is larger)")
      .range(1e-3, 255)
      .unit("grey levels");
  c.param(&Params::border, "border", "tracks ending closer to the image border are dropped")
      .range(0, 100)
      .unit("px");
  c.param(&Params::replenish_fraction, "replenish_fraction",
          "detect new features when fewer than this share of max_features are alive")
      .range(0, 1);
  c.param(&Params::grid_cols, "grid_cols", "occupancy grid columns (clustering check)").range(1, 64);
  c.param(&Params::grid_rows, "grid_rows", "occupancy grid rows (clustering check)").range(1, 64);
  c.param(&Params::min_occupied_fraction, "min_occupied_fraction",
          "detect new features when fewer grid cells than this share hold one")
      .range(0, 1);
  c.param(&Params::fb_max_level, "fb_max_level", "pyramid levels of the backward check").range(0, 8);
  c.param(&Params::fb_win_size, "fb_win_size",
          "LK window of the backward check (0: win_size); it starts next to its answer")
      .range(0, 101)
      .unit("px");
  c.param(&Params::predict_motion, "predict_motion",
          "start each feature at its last flow (constant velocity) and search fewer levels");
  c.param(&Params::predicted_max_level, "predicted_max_level",
          "pyramid levels searched from the predicted position")
      .range(0, 8);
  c.param(&Params::motion_prior, "motion_prior",
          "start every search from the frame's translation by phase correlation of an "
          "illumination-normalised pyramid level (robust to large motion and the vehicle's shadow)");
  c.param(&Params::prior_level, "prior_level", "pyramid level the motion prior correlates")
      .range(0, 8);
  c.param(&Params::prior_normalize_sigma, "prior_normalize_sigma",
          "local-mean (Gaussian sigma) each pixel is divided by before correlating; 0 = off")
      .range(0, 100)
      .unit("px");
  c.param(&Params::prior_min_response, "prior_min_response",
          "correlation peak below which the prior is not used (constant velocity instead)")
      .range(0, 1);
  c.param(&Params::residual_mode, "residual",
          "gain_bias: a track over max_residual is measured again with the window's gain and "
          "bias removed (survives auto-exposure steps); absolute: the raw LK residual only",
          {{"gain_bias", Params::ResidualMode::kGainBias},
           {"absolute", Params::ResidualMode::kAbsolute}});
  c.param(&Params::edge_mask, "edge_mask",
          "no features where an illumination edge fixed in the image (the vehicle's shadow rim) "
          "would reach into the LK window");
  c.param(&Params::edge_mask_mode, "edge_mask_mode",
          "stationary: edges whose brightness the ground's motion does not explain, measured "
          "over two frames (leaves high-contrast texture alone); gradient: the earlier "
          "single-frame relative-gradient rule (masks real high-contrast floors)",
          {{"stationary", Params::EdgeMaskMode::kStationary},
           {"gradient", Params::EdgeMaskMode::kGradient}});
  c.param(&Params::edge_mask_change, "edge_mask_change",
          "stationary: log-brightness change the ground's motion does not explain that marks a "
          "static edge")
      .range(0.001, 10);
  c.param(&Params::edge_mask_min_motion, "edge_mask_min_motion",
          "stationary: median flow below which static and moving cannot be told apart (the last "
          "mask is kept)")
      .range(0, 1000)
      .unit("px");
  c.param(&Params::edge_mask_level, "edge_mask_level", "pyramid level the edge mask is computed on")
      .range(0, 8);
  c.param(&Params::edge_mask_sigma, "edge_mask_sigma",
          "Gaussian smoothing before the edge gradient, at that level")
      .range(0.1, 100)
      .unit("px");
  c.param(&Params::edge_mask_threshold, "edge_mask_threshold",
          "relative brightness gradient (|grad log|) of the smoothed level that an edge must have, "
          "per pixel of that level")
      .range(0, 10);
}

KltNode::KltNode(const Params& p) : p_(p), tracker_(p) {}

Status KltNode::open(Context& ctx) {
  ctx_ = &ctx;
  return Status::ok();
}

Status KltNode::process(const InputSet& in, OutputSet& out) {
  const msg::ImageFrame& frame = *in.get(kImage);
  const FrameGate::Verdict v = gate_.check(*ctx_, in.stamp(), frame.image);
  if (v == FrameGate::Verdict::kReject) return Status::ok();
  if (v == FrameGate::Verdict::kSizeChanged) tracker_.reset();

  msg::FlowField field;
  field.camera = frame.camera;
  field.image_size = frame.image.size();
  field.dt = gate_.dt();
  if (frame.image.empty()) {
    ctx_->degraded("empty_frame");
    out.emit(kFlow, in.stamp(), std::move(field));
    return Status::ok();
  }
  const FlowField f = tracker_.process(frame.image);
  // Feature detection is the tracker's costliest step after LK (goodFeaturesToTrack on the whole
  // frame): how often it runs says what a dataset costs (docs/performance.md).
  if (f.detected > 0) ctx_->count("replenished");
  field.tracks.reserve(f.tracks.size());
  for (const Track& t : f.tracks) {
    if (!std::isfinite(t.cur_pt.x) || !std::isfinite(t.cur_pt.y) || !std::isfinite(t.prev_pt.x) ||
        !std::isfinite(t.prev_pt.y)) {
      continue;
    }
    msg::Track m;
    m.prev = t.prev_pt;
    m.cur = t.cur_pt;
    const double qf = 1.0 - static_cast<double>(t.fb_error) / p_.max_fb_error;
    const double qr = 1.0 - static_cast<double>(t.residual) / p_.max_residual;
    const double q = std::clamp(qf, 0.0, 1.0) * std::clamp(qr, 0.0, 1.0);
    m.quality = std::isfinite(q) ? static_cast<float>(q) : 0.f;
    m.id = t.id;
    m.age = t.age;
    field.tracks.push_back(m);
  }
  const double alive = static_cast<double>(field.tracks.size() + f.lost);
  field.confidence = field.tracks.empty() ? 0.0 : static_cast<double>(field.tracks.size()) / alive;
  // The first frame of a sequence has nothing to track from: not a degradation.
  if (field.tracks.empty() && !f.reset) {
    ctx_->degraded(f.masked_fraction >= kMostlyMasked ? "masked" : "no_tracks");
  } else if (f.masked_fraction >= kMostlyMasked) {
    ctx_->count("mostly_masked");
  }
  out.emit(kFlow, in.stamp(), std::move(field));
  return Status::ok();
}

}  // namespace furrow::vo

FURROW_REGISTER_NODE(furrow::vo::KltNode, "vo.klt")
