// SPDX-License-Identifier: Apache-2.0
#include "vo/phase_correlation.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace furrow::vo {
namespace {

// Smallest DFT-friendly size that is also even, so the peak unwrapping is exact.
int even_optimal_dft_size(int n) {
  int m = cv::getOptimalDFTSize(n);
  while (m % 2 != 0) m = cv::getOptimalDFTSize(m + 1);
  return m;
}

// The peak of a correlation surface (eq. 4.5) with the chosen sub-pixel estimator.
PhaseShift peak_of(const cv::Mat& surface_, const PhaseCorrelatorParams& params_) {

  cv::Point peak_loc;
  cv::minMaxLoc(surface_, nullptr, nullptr, nullptr, &peak_loc);

  // Weighted centroid around the peak with circular indexing (the surface is periodic).
  const int rows = surface_.rows;
  const int cols = surface_.cols;
  const int r = params_.centroid_radius;
  double sum = 0.0, sx = 0.0, sy = 0.0;
  for (int dy = -r; dy <= r; ++dy) {
    const float* row = surface_.ptr<float>((peak_loc.y + dy + rows) % rows);
    for (int dx = -r; dx <= r; ++dx) {
      const double v = row[(peak_loc.x + dx + cols) % cols];
      sum += v;
      sx += dx * v;
      sy += dy * v;
    }
  }
  const double denom = sum + 2.220446049250313e-16;
  double tx = peak_loc.x + sx / denom;
  double ty = peak_loc.y + sy / denom;
  if (params_.subpixel == SubPixelMethod::kSinc) {
    auto at = [&](int y, int x) {
      return static_cast<double>(surface_.at<float>((y + rows) % rows, (x + cols) % cols));
    };
    auto offset = [](double c0, double cm, double cp) {
      const bool right = cp >= cm;
      // The larger neighbour less the smaller one's positive part: what the peak's blur (the
      // frame's rotation, motion blur) adds to both sides cancels, and for the sharp Dirichlet
      // peak of a pure shift (the other neighbour <= 0) this is Foroosh's r(1) / (r(1) + r(0)).
      const double n = (right ? cp : cm) - std::max(0.0, right ? cm : cp);
      if (!(c0 > 0.0) || !(n > 0.0)) return 0.0;
      const double d = n / (n + c0);  // in [0, 0.5] for a peak not exceeded by its neighbour
      return right ? d : -d;
    };
    const double c0 = at(peak_loc.y, peak_loc.x);
    tx = peak_loc.x + offset(c0, at(peak_loc.y, peak_loc.x - 1), at(peak_loc.y, peak_loc.x + 1));
    ty = peak_loc.y + offset(c0, at(peak_loc.y - 1, peak_loc.x), at(peak_loc.y + 1, peak_loc.x));
  }

  PhaseShift out;
  // The peak index p means the current frame moved by -p (mod size) relative to the previous one.
  out.shift.x = (peak_loc.x < cols / 2) ? -tx : cols - tx;
  out.shift.y = (peak_loc.y < rows / 2) ? -ty : rows - ty;
  out.response = sum / (static_cast<double>(rows) * cols);
  if (!std::isfinite(out.shift.x) || !std::isfinite(out.shift.y) || !std::isfinite(out.response)) {
    return PhaseShift{};
  }
  out.response = std::max(0.0, out.response);
  out.valid = out.response >= params_.min_response;
  if (!out.valid) out.shift = cv::Point2d(0.0, 0.0);
  return out;
}

}  // namespace

PhaseCorrelator::PhaseCorrelator(PhaseCorrelatorParams params) : params_(params) {
  if (params_.centroid_radius < 0) throw std::invalid_argument("centroid_radius must be >= 0");
}

void PhaseCorrelator::reset() {
  has_prev_ = false;
  prev_textured_ = false;
}

void PhaseCorrelator::prepare(cv::Size size) {
  frame_size_ = size;
  dft_size_ = cv::Size(even_optimal_dft_size(size.width), even_optimal_dft_size(size.height));
  fft_.prepare(dft_size_);
  if (params_.window == WindowType::kHanning) {
    cv::createHanningWindow(window_, size, CV_32F);
  } else {
    window_.release();
  }
  has_prev_ = false;
}

void PhaseCorrelator::transform(const cv::Mat& frame, int slot) {
  cv::Mat roi = fft_.input()(cv::Rect(0, 0, frame_size_.width, frame_size_.height));
  if (!window_.empty()) {
    cv::multiply(frame, window_, roi, 1.0, CV_32F);
  } else {
    frame.convertTo(roi, CV_32F);
  }
  // The padding rows are zero: tell the DFT so it skips them.
  fft_.forward(slot, frame_size_.height);
}

PhaseShift PhaseCorrelator::peak() {
  return peak_of(fft_.correlate(prev_slot_, 1 - prev_slot_), params_);
}

PhaseShift PhaseCorrelator::process(const cv::Mat& frame) {
  if (frame.empty()) return PhaseShift{};
  const cv::Mat* src = &frame;
  if (frame.channels() == 3) {
    cv::cvtColor(frame, grey_, cv::COLOR_BGR2GRAY);
    src = &grey_;
  } else if (frame.channels() != 1) {
    throw std::invalid_argument("PhaseCorrelator: frame must have 1 or 3 channels");
  }

  PhaseShift out;
  if (src->size() != frame_size_ || fft_.input().empty()) {
    if (!fft_.input().empty() && !params_.reset_on_size_change) {
      throw std::invalid_argument("PhaseCorrelator: frame size changed mid-stream");
    }
    prepare(src->size());
  }
  if (!has_prev_) out.reset = true;

  cv::Scalar mean, stddev;
  cv::meanStdDev(*src, mean, stddev);
  const bool textured = std::isfinite(stddev[0]) && stddev[0] >= params_.min_texture_stddev;

  transform(*src, 1 - prev_slot_);
  if (has_prev_ && textured && prev_textured_) {
    const PhaseShift p = peak();
    out.shift = p.shift;
    out.response = p.response;
    out.valid = p.valid;
  }
  prev_slot_ = 1 - prev_slot_;
  prev_textured_ = textured;
  has_prev_ = true;
  return out;
}

PhaseShift phase_correlate(const cv::Mat& previous, const cv::Mat& current,
                           const PhaseCorrelatorParams& params) {
  if (previous.size() != current.size()) return PhaseShift{};
  PhaseCorrelatorParams p = params;
  p.reset_on_size_change = true;
  PhaseCorrelator correlator(p);
  correlator.process(previous);
  PhaseShift out = correlator.process(current);
  out.reset = false;
  return out;
}

// ---- tiled registration ------------------------------------------------------------------------

TiledPhaseRegistration::TiledPhaseRegistration(TiledRegistrationParams params)
    : params_(params), global_(params.global) {
  if (params_.tiles_x < 1 || params_.tiles_y < 1) {
    throw std::invalid_argument("TiledPhaseRegistration: tiles_x and tiles_y must be >= 1");
  }
  if (params_.tile_size < 16 || params_.tile_size % 2 != 0) {
    throw std::invalid_argument("TiledPhaseRegistration: tile_size must be even and >= 16");
  }
  tile_fft_.prepare(cv::Size(params_.tile_size, params_.tile_size));
  cv::createHanningWindow(tile_window_, cv::Size(params_.tile_size, params_.tile_size), CV_32F);
}

void TiledPhaseRegistration::reset() {
  global_.reset();
  has_prev_ = false;
  last_.clear();
}

TiledShift TiledPhaseRegistration::process(const cv::Mat& frame) {
  TiledShift out;
  if (frame.empty()) return out;
  const cv::Size before = global_.dft_size();
  out.global = global_.process(frame);
  out.reset = out.global.reset;
  if (out.global.reset || global_.dft_size() != before) {
    has_prev_ = false;
    last_.clear();
  }
  // The grey frame as float, kept as the next call's previous frame.
  std::swap(prev_, cur_);
  if (frame.channels() == 3) {
    cv::Mat grey;
    cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
    grey.convertTo(cur_, CV_32F);
  } else {
    frame.convertTo(cur_, CV_32F);
  }
  const bool had_prev = has_prev_ && prev_.size() == cur_.size();
  has_prev_ = true;
  const int t = params_.tile_size;
  const int w = cur_.cols, h = cur_.rows;
  if (!had_prev || w < t || h < t) {
    last_.clear();
    return out;
  }

  const int n = params_.tiles_x * params_.tiles_y;
  const bool use_global = out.global.valid;
  const bool use_last = !use_global && static_cast<int>(last_.size()) == n;
  if (!use_global && !use_last && out.global.response <= 0.0) {
    last_.clear();  // no texture (or no previous frame): nothing to correlate
    return out;
  }
  const PhaseCorrelatorParams& pp = params_.global;
  std::vector<TileShift> tiles(static_cast<std::size_t>(n));
  for (int j = 0; j < params_.tiles_y; ++j) {
    for (int i = 0; i < params_.tiles_x; ++i) {
      const int k = j * params_.tiles_x + i;
      TileShift& ts = tiles[static_cast<std::size_t>(k)];
      cv::Point2d prior(0, 0);
      if (use_global) {
        prior = out.global.shift;
      } else if (use_last && last_[static_cast<std::size_t>(k)].valid) {
        prior = last_[static_cast<std::size_t>(k)].shift;
      }
      const int sx = static_cast<int>(std::lround(prior.x)), sy = static_cast<int>(std::lround(prior.y));
      // Top-left corners: the current tile at (x, y), the previous crop at (x - sx, y - sy); both
      // inside the frame. The tiles' corners spread evenly over the range where both fit.
      auto corner = [&](int idx, int count, int size, int s) {
        const int lo = std::max(0, s), hi = std::min(size - t, size - t + s);
        if (hi < lo) return -1;
        return count == 1 ? (lo + hi) / 2 : lo + (hi - lo) * idx / (count - 1);
      };
      const int x = corner(i, params_.tiles_x, w, sx), y = corner(j, params_.tiles_y, h, sy);
      ts.centre = cv::Point2d(x + 0.5 * (t - 1), y + 0.5 * (t - 1));
      if (x < 0 || y < 0) continue;
      const cv::Mat cur_crop = cur_(cv::Rect(x, y, t, t));
      const cv::Mat prev_crop = prev_(cv::Rect(x - sx, y - sy, t, t));
      cv::Scalar m0, s0, m1, s1;
      cv::meanStdDev(prev_crop, m0, s0);
      cv::meanStdDev(cur_crop, m1, s1);
      if (!(s0[0] >= pp.min_texture_stddev) || !(s1[0] >= pp.min_texture_stddev)) continue;
      cv::multiply(prev_crop, tile_window_, tile_fft_.input());
      tile_fft_.forward(0, t);
      cv::multiply(cur_crop, tile_window_, tile_fft_.input());
      tile_fft_.forward(1, t);
      PhaseCorrelatorParams tp = pp;
      tp.min_response = params_.min_tile_response;
      const PhaseShift r = peak_of(tile_fft_.correlate(0, 1), tp);
      const double lim = params_.max_residual_fraction * t;
      ts.response = r.response;
      if (!r.valid || std::fabs(r.shift.x) > lim || std::fabs(r.shift.y) > lim) continue;
      ts.shift = cv::Point2d(sx + r.shift.x, sy + r.shift.y);
      ts.valid = true;
      ++out.valid_tiles;
    }
  }
  out.tiles = tiles;
  last_ = std::move(tiles);
  return out;
}

// ---- heading (4.1.1) ----------------------------------------------------------------------------

namespace {

// sin(t)/t and (1-cos t)/t with their derivatives, stable at t -> 0.
void arc_terms(double t, double& s, double& c, double& ds, double& dc) {
  if (std::fabs(t) < 1e-4) {
    const double t2 = t * t;
    s = 1.0 - t2 / 6.0;
    c = t / 2.0 - t * t2 / 24.0;
    ds = -t / 3.0;
    dc = 0.5 - t2 / 8.0;
  } else {
    s = std::sin(t) / t;
    c = (1.0 - std::cos(t)) / t;
    ds = (t * std::cos(t) - std::sin(t)) / (t * t);
    dc = (t * std::sin(t) - (1.0 - std::cos(t))) / (t * t);
  }
}

}  // namespace

ArcIncrement heading_from_camera_displacement(double dx_m, double dy_m, double camera_offset_m) {
  if (!(camera_offset_m > 0.0)) {
    throw std::invalid_argument("heading_from_camera_displacement: camera offset must be > 0");
  }
  if (!std::isfinite(dx_m) || !std::isfinite(dy_m)) return ArcIncrement{};
  const double l = camera_offset_m;
  ArcIncrement inc;
  inc.ds = dx_m;
  inc.dtheta = dy_m / (l + 0.5 * dx_m);
  if (!std::isfinite(inc.dtheta)) inc.dtheta = dy_m / l;
  for (int iter = 0; iter < 20; ++iter) {
    double s, c, dsdt, dcdt;
    arc_terms(inc.dtheta, s, c, dsdt, dcdt);
    const double ct = std::cos(inc.dtheta), st = std::sin(inc.dtheta);
    const double fx = inc.ds * s + l * (ct - 1.0) - dx_m;
    const double fy = inc.ds * c + l * st - dy_m;
    // Jacobian d(fx, fy)/d(ds, dtheta).
    const double j11 = s, j12 = inc.ds * dsdt - l * st;
    const double j21 = c, j22 = inc.ds * dcdt + l * ct;
    const double det = j11 * j22 - j12 * j21;
    if (std::fabs(det) < 1e-15) break;
    const double step_ds = (j22 * fx - j12 * fy) / det;
    const double step_dt = (-j21 * fx + j11 * fy) / det;
    inc.ds -= step_ds;
    inc.dtheta -= step_dt;
    if (std::fabs(step_ds) < 1e-14 && std::fabs(step_dt) < 1e-14) break;
  }
  if (!std::isfinite(inc.ds) || !std::isfinite(inc.dtheta)) {
    return ArcIncrement{dx_m, dy_m / l};
  }
  return inc;
}

FilteredHeading filter_heading(double dtheta, DrivingIntention intention,
                               const IntentionFilterParams& params) {
  if (!std::isfinite(dtheta)) return FilteredHeading{0.0, true};
  double lo = -params.turn_max_dtheta, hi = params.turn_max_dtheta;
  switch (intention) {
    case DrivingIntention::kUnknown:
      break;
    case DrivingIntention::kStopped:
      lo = hi = 0.0;
      break;
    case DrivingIntention::kStraight:
      lo = -params.straight_max_dtheta;
      hi = params.straight_max_dtheta;
      break;
    case DrivingIntention::kTurnLeft:
      lo = -params.wrong_way_dtheta;
      break;
    case DrivingIntention::kTurnRight:
      hi = params.wrong_way_dtheta;
      break;
  }
  if (dtheta < lo || dtheta > hi) return FilteredHeading{0.0, dtheta != 0.0};
  return FilteredHeading{dtheta, false};
}

}  // namespace furrow::vo
