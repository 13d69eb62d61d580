// SPDX-License-Identifier: Apache-2.0
#include "vo/phase_correlation_node.hpp"

#include <cmath>
#include <stdexcept>

#include "furrow/plugin.hpp"

namespace furrow::vo {
void PhaseCorrelationNode::declare(Contract<Params>& c) {
  c.summary("FFT phase correlation of consecutive frames -> one-vector image flow field (px)");
  c.description(
      "Each frame is windowed and transformed once; its spectrum is correlated with the previous "
      "frame's (eq. 4.3-4.5). The shift is emitted as one track ending at the image centre, so "
      "vo.ground_projection and the motion nodes are the same as after vo.klt. Frames whose stamp "
      "is not after the previous one are rejected (counter out_of_order); a frame size change "
      "restarts the correlation (counter size_changes).");
  c.thesis("4.1, eq. 4.1-4.5");
  c.example("- id: phase\n  type: vo.phase_correlation\n  params: {min_response: 0.05}\n"
            "  inputs: {image: undistort.image}");
  c.input(kImage);
  c.output(kFlow);
  // The node restarts on a size change itself (FrameGate), so global.reset_on_size_change is no
  // parameter (its default, true, is what the node needs).
  auto g = c.with(&Params::global);
  g.param(&PhaseCorrelatorParams::window, "window", "taper against the FFT wrap-around edge",
          {{"hanning", WindowType::kHanning}, {"none", WindowType::kNone}});
  g.param(&PhaseCorrelatorParams::subpixel, "subpixel",
          "peak interpolation: centroid (as cv::phaseCorrelate) or sinc (Foroosh 2002, less bias)",
          {{"centroid", SubPixelMethod::kCentroid}, {"sinc", SubPixelMethod::kSinc}});
  g.param(&PhaseCorrelatorParams::centroid_radius, "centroid_radius",
          "half size of the centroid window")
      .range(1, 10)
      .unit("px");
  g.param(&PhaseCorrelatorParams::min_response, "min_response",
          "peak responses below this are rejected (confidence 0, no vector)")
      .range(0.0, 1.0);
  g.param(&PhaseCorrelatorParams::min_texture_stddev, "min_texture_stddev",
          "frames with less grey-level spread have no texture to correlate")
      .range(0.0, 255.0)
      .unit("grey levels");
  c.param(&Params::tiles_x, "tiles_x",
          "tiles across: 1 x 1 = one full-frame vector (vo.arc_motion); more = one vector per tile "
          "(vo.rigid_motion: rotation for any camera position)")
      .range(1, 16);
  c.param(&Params::tiles_y, "tiles_y", "tiles down (see tiles_x)").range(1, 16);
  c.param(&Params::tile_size, "tile_size", "tile side, even; each tile is correlated with the "
          "previous frame displaced by the full-frame shift")
      .range(16, 512)
      .unit("px");
  c.param(&Params::min_tile_response, "min_tile_response",
          "a tile whose peak is weaker gives no vector")
      .range(0.0, 1.0);
  c.param(&Params::max_residual_fraction, "max_residual_fraction",
          "a tile whose shift differs from the prior by more than this share of tile_size gives "
          "no vector")
      .range(0.01, 0.5);
}

PhaseCorrelationNode::PhaseCorrelationNode(const Params& p) : p_(p), correlator_(p.global) {
  if (p.tiles_x * p.tiles_y > 1) {
    if (p.tile_size % 2 != 0) throw std::invalid_argument("tile_size must be even");
    tiled_ = std::make_unique<TiledPhaseRegistration>(p);
  }
}

Status PhaseCorrelationNode::open(Context& ctx) {
  ctx_ = &ctx;
  return Status::ok();
}

Status PhaseCorrelationNode::process(const InputSet& in, OutputSet& out) {
  const msg::ImageFrame& frame = *in.get(kImage);
  const FrameGate::Verdict v = gate_.check(*ctx_, in.stamp(), frame.image);
  if (v == FrameGate::Verdict::kReject) return Status::ok();
  if (v == FrameGate::Verdict::kSizeChanged) {
    correlator_.reset();
    if (tiled_) tiled_->reset();
  }

  msg::FlowField field;
  field.camera = frame.camera;
  field.image_size = frame.image.size();
  field.dt = gate_.dt();
  if (frame.image.empty()) {
    ctx_->degraded("empty_frame");
  } else if (tiled_) {
    const TiledShift s = tiled_->process(frame.image);
    double sum = 0.0;
    for (const TileShift& ts : s.tiles) {
      if (!ts.valid) continue;
      msg::Track t;
      t.cur = cv::Point2f(static_cast<float>(ts.centre.x), static_cast<float>(ts.centre.y));
      t.prev = cv::Point2f(static_cast<float>(ts.centre.x - ts.shift.x),
                           static_cast<float>(ts.centre.y - ts.shift.y));
      t.quality = static_cast<float>(std::min(1.0, std::max(0.0, ts.response)));
      t.age = 1;
      sum += t.quality;
      field.tracks.push_back(t);
    }
    const int n = p_.tiles_x * p_.tiles_y;
    field.confidence = sum / n;
    if (s.valid_tiles < 2 && !s.reset) {
      // Rotation needs two vectors; say why there are not.
      ctx_->degraded(s.global.response > 0.0 ? "weak_peak" : "no_texture");
      field.tracks.clear();
      field.confidence = 0.0;
    }
  } else {
    const PhaseShift s = correlator_.process(frame.image);
    if (s.valid && std::isfinite(s.shift.x) && std::isfinite(s.shift.y) &&
        std::isfinite(s.response)) {
      // The shift is the motion of the window's centre, pixel (w - 1) / 2, (h - 1) / 2 in the
      // pixel-centre convention of the calibrations (the simulator's principal point): placed
      // there, vo.ground_projection maps it to the camera's foot point exactly.
      const cv::Point2f centre(0.5f * static_cast<float>(field.image_size.width - 1),
                               0.5f * static_cast<float>(field.image_size.height - 1));
      msg::Track t;
      t.cur = centre;
      t.prev = centre - cv::Point2f(static_cast<float>(s.shift.x), static_cast<float>(s.shift.y));
      t.quality = static_cast<float>(std::min(1.0, std::max(0.0, s.response)));
      t.age = 1;
      field.tracks.push_back(t);
      field.confidence = t.quality;
    } else if (!s.reset) {
      // No texture in this or the previous frame gives response 0; a textured pair whose peak is
      // below min_response is a weak peak (blur, repeated texture, too large a shift).
      ctx_->degraded(s.response > 0.0 ? "weak_peak" : "no_texture");
    }
  }
  out.emit(kFlow, in.stamp(), std::move(field));
  return Status::ok();
}

}  // namespace furrow::vo

FURROW_REGISTER_NODE(furrow::vo::PhaseCorrelationNode, "vo.phase_correlation")
