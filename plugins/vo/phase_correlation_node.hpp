// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <memory>
#include <string>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "vo/common_node.hpp"
#include "vo/phase_correlation.hpp"

namespace furrow::vo {

// vo.phase_correlation: FFT phase correlation of consecutive frames of one camera (thesis 4.1,
// eq. 4.1-4.5), as a one-vector image flow field so the rest of the chain is the KLT chain's.
//
// Input `image` (ImageFrame, grey or BGR, undistorted). Output `flow` (FlowField, pixels): one
// track whose `cur` is the image centre ((w-1)/2, (h-1)/2) and whose `prev` is where that ground point was
// in the previous frame, centre - shift; track quality and field confidence are the peak response
// (1 = identical frames). A response below `min_response`, a textureless frame, the first frame and
// the first frame after a size change give a field with no tracks and confidence 0. The heading
// of thesis 4.1.1 (lateral shift of a camera ahead of the axle) is vo.arc_motion's job, after
// vo.ground_projection has turned the vector into metres.
//
// With `tiles_x` x `tiles_y` > 1 the field has one vector per tile instead (TiledPhaseRegistration:
// the local shift at each tile's centre, prior = the full-frame shift), so vo.rigid_motion measures
// rotation and translation for any camera position (at the rotation centre, sliding sideways).
//
//   - id: phase
//     type: vo.phase_correlation
//     params: {min_response: 0.05, subpixel: sinc}
//     inputs: {image: undistort.image}
class PhaseCorrelationNode : public Node {
 public:
  // The tiled registration's options (the full-frame correlator's in `global`). Only the tile
  // grid's default differs: 1 x 1 is the thesis' one full-frame vector for vo.arc_motion; more
  // tiles give one vector per tile, for vo.rigid_motion (rotation too).
  struct Params : TiledRegistrationParams {
    Params() { tiles_x = tiles_y = 1; }
  };
  static constexpr Input<msg::ImageFrame> kImage{"image", "camera frames in stamp order"};
  static constexpr Output<msg::FlowField> kFlow{
      "flow", "image field (px): one vector centre - shift -> centre, confidence = peak response"};
  static void declare(Contract<Params>& c);

  explicit PhaseCorrelationNode(const Params& p);
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

 private:
  Params p_;
  PhaseCorrelator correlator_;
  std::unique_ptr<TiledPhaseRegistration> tiled_;  // when tiles_x * tiles_y > 1
  FrameGate gate_;
  Context* ctx_ = nullptr;
};

}  // namespace furrow::vo
