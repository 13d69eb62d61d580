// SPDX-License-Identifier: Apache-2.0
#pragma once
// FFT phase correlation of consecutive frames (thesis 4.1, eq. 4.1-4.5) and heading from the
// lateral shift of a camera mounted ahead of the axle (4.1.1), with the driving-intention filter
// of 4.1.1.
#include <opencv2/core.hpp>
#include <vector>

#include "vo/real_fft2d.hpp"

namespace furrow::vo {

enum class WindowType { kNone, kHanning };

enum class SubPixelMethod {
  kCentroid,  // weighted centroid around the peak, as cv::phaseCorrelate (biased towards integers)
  kSinc,      // Foroosh et al. 2002: the peak of a shifted impulse is a sampled Dirichlet kernel,
              // dx = r(1) / (r(1) + r(0)) towards the larger neighbour; far less bias
};

struct PhaseCorrelatorParams {
  WindowType window =
      WindowType::kHanning;  // taper against the wrap-around edge (cv::createHanningWindow)
  // Peak responses below this are rejected (valid = false, shift = 0). The response is the 5x5 peak
  // energy of the normalised correlation surface: 1.0 for identical frames, ~0 for unrelated ones.
  double min_response = 0.03;
  SubPixelMethod subpixel = SubPixelMethod::kCentroid;  // default matches cv::phaseCorrelate
  int centroid_radius = 2;  // weighted centroid over (2r+1)^2 samples; 2 = cv::phaseCorrelate
  bool reset_on_size_change = true;  // false: a size change is a precondition violation (throws)
  // A frame whose grey-level standard deviation is below this has no texture to correlate: the
  // result is invalid with response 0 (a uniform frame would otherwise "match" itself perfectly).
  double min_texture_stddev = 0.5;
};

struct PhaseShift {
  cv::Point2d shift{0.0, 0.0};  // pixels; same convention as cv::phaseCorrelate(previous, current)
  double response = 0.0;        // peak response (confidence), 0 when there is nothing to correlate
  bool valid = false;           // response >= min_response and the shift is finite
  bool reset = false;           // this frame started a new sequence (first frame or size change)
};

// Correlates each frame with the previous one. Every frame is windowed and transformed exactly
// once: its spectrum is kept and reused as "previous" for the next call. The window, the padded
// buffer and the DFT size are prepared when the frame size is first seen. Thread safety: one
// instance per stream; process() mutates state.
class PhaseCorrelator {
 public:
  explicit PhaseCorrelator(PhaseCorrelatorParams params = {});

  // frame: CV_8UC1, CV_8UC3 (converted to grey), CV_32FC1 or CV_64FC1. An empty frame returns an
  // invalid zero shift and keeps the previous spectrum. The first frame (and the first after a size
  // change) returns an invalid zero shift with reset = true.
  PhaseShift process(const cv::Mat& frame);

  void reset();
  const PhaseCorrelatorParams& params() const { return params_; }
  cv::Size dft_size() const { return dft_size_; }

 private:
  void prepare(cv::Size size);
  void transform(const cv::Mat& frame, int slot);
  PhaseShift peak();

  PhaseCorrelatorParams params_;
  cv::Size frame_size_;
  cv::Size dft_size_;
  cv::Mat window_;  // CV_32F, frame size
  RealFft2d fft_;    // its input() is the padded buffer: CV_32F, dft size, zero border
  int prev_slot_ = 0;  // fft_ spectrum slot of the previous frame
  cv::Mat grey_;    // conversion buffer
  bool has_prev_ = false;
  bool prev_textured_ = false;
};

// One-shot correlation of two equally sized frames with the same arithmetic as PhaseCorrelator.
PhaseShift phase_correlate(const cv::Mat& previous, const cv::Mat& current,
                           const PhaseCorrelatorParams& params = {});

// ---- rotation too: tiled phase correlation (issue 15 item 7) -----------------------------------
// The full-frame correlation gives one translation: the motion of the image centre. Heading then
// needs a model (the arc model of a camera ahead of the axle, 4.1.1), which fails with the camera
// at the rotation centre, on a vehicle that slides sideways, and under-reads turns by the peak's
// rotation blur. TiledPhaseRegistration measures the local translation at several points of the
// frame instead: the full-frame shift (one correlation, spectrum reused as in PhaseCorrelator) is
// the prior, then each tile of the current frame is correlated with the previous frame's crop
// displaced by that prior (rounded to whole pixels), so a tile only has to find the small residual
// the rotation leaves at its place. The tile vectors go through vo.ground_projection into a rigid
// fit (vo.rigid_motion), which recovers rotation and translation for any camera position. Why
// tiles and not Fourier-Mellin: per-frame rotations are milliradians, far below a log-polar
// spectrum's angular resolution at this frame size (docs/vo.md "Phase correlation with
// rotation" has the measurements); a rotation search needs a warp and a transform per candidate.
struct TiledRegistrationParams {
  int tiles_x = 3, tiles_y = 3;  // grid of tiles; their centres span the usable part of the frame
  int tile_size = 64;            // px, square, even
  double min_tile_response = 0.05;  // a tile whose peak is weaker gives no vector
  // Residuals beyond this fraction of the tile size are rejected: the Hanning-windowed tiles
  // overlap too little there for a trustworthy peak.
  double max_residual_fraction = 0.3;
  PhaseCorrelatorParams global;  // the full-frame correlation that gives the prior
};

struct TileShift {
  cv::Point2d centre;  // the tile's centre in the current frame, pixels (pixel-centre convention)
  cv::Point2d shift;   // motion of the image content there, previous -> current, pixels
  double response = 0.0;
  bool valid = false;
};

struct TiledShift {
  PhaseShift global;  // the full-frame correlation (the prior)
  std::vector<TileShift> tiles;
  int valid_tiles = 0;
  bool reset = false;
};

// One instance per stream (not thread-safe). The prior is the full-frame shift when its peak is
// valid, else each tile's own shift of the previous frame (constant velocity: a fast turn blurs
// the full-frame peak more than a tile's), else zero.
class TiledPhaseRegistration {
 public:
  explicit TiledPhaseRegistration(TiledRegistrationParams params = {});
  // Same frame types as PhaseCorrelator::process.
  TiledShift process(const cv::Mat& frame);
  void reset();
  const TiledRegistrationParams& params() const { return params_; }

 private:
  TiledRegistrationParams params_;
  PhaseCorrelator global_;
  RealFft2d tile_fft_;
  cv::Mat tile_window_;           // CV_32F, tile_size^2
  cv::Mat prev_, cur_;            // CV_32F grey frames
  std::vector<TileShift> last_;   // previous frame's tiles, for the constant-velocity prior
  bool has_prev_ = false;
};

// Heading change from the displacement of the camera's ground point (thesis 4.1.1, fig. 4.4).
// A differential-drive body moves along an arc: the axle centre travels ds with heading change
// dtheta; a camera L metres ahead of the axle then moves (in the previous body frame, x forward,
// y left) by  dx = ds*sinc(dtheta) + L*(cos(dtheta) - 1),  dy = ds*(1-cos(dtheta))/dtheta +
// L*sin(dtheta). The lateral component is dominated by L*dtheta, which is why the offset makes
// heading observable.
struct ArcIncrement {
  double ds = 0.0;      // axle-centre arc length, m
  double dtheta = 0.0;  // heading change, rad (counter-clockwise positive)
};
// Inverts the arc model above by Newton iteration from the small-angle solution
// dtheta ~ dy / (L + dx/2). Precondition: camera_offset_m > 0. Returns zero motion for non-finite
// input.
ArcIncrement heading_from_camera_displacement(double dx_m, double dy_m, double camera_offset_m);

// Driving intention reported by the vehicle controller (thesis 4.1.1): rotations that contradict it
// are improbable (vibration, pitching) and are dropped.
enum class DrivingIntention { kUnknown, kStopped, kStraight, kTurnLeft, kTurnRight };

struct IntentionFilterParams {
  double straight_max_dtheta = 0.004;  // rad per frame accepted while driving straight
  double turn_max_dtheta = 0.08;       // rad per frame accepted in the commanded direction
  double wrong_way_dtheta = 0.002;     // rad per frame accepted against the commanded direction
};

struct FilteredHeading {
  double dtheta = 0.0;
  bool rejected = false;  // the measured value was improbable and replaced by 0
};

FilteredHeading filter_heading(double dtheta, DrivingIntention intention,
                               const IntentionFilterParams& params = {});

}  // namespace furrow::vo
