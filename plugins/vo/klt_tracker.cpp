// SPDX-License-Identifier: Apache-2.0
#include "vo/klt_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <stdexcept>
#include <string>
#include <limits>
#include <utility>

namespace furrow::vo {

namespace {
PhaseCorrelatorParams prior_params(const KltParams& p) {
  PhaseCorrelatorParams c;
  c.min_response = p.prior_min_response;
  c.subpixel = SubPixelMethod::kSinc;
  return c;
}

// Level `level` of a pyramid built with derivatives (image, derivative per level), clamped.
int clamp_level(const std::vector<cv::Mat>& pyr, int level) {
  return std::min(level, static_cast<int>(pyr.size()) / 2 - 1);
}
}  // namespace

KltTracker::KltTracker(KltParams params)
    : params_(params), prior_correlator_(prior_params(params)) {
  const std::pair<bool, const char*> checks[] = {
      {params_.max_features > 0, "max_features must be > 0"},
      {params_.max_level >= 0, "max_level must be >= 0"},
      {params_.win_size.width >= 3 && params_.win_size.height >= 3, "win_size must be >= 3"},
      {params_.grid_cols > 0 && params_.grid_rows > 0, "grid_cols and grid_rows must be > 0"},
      {params_.prior_level >= 0, "prior_level must be >= 0"},
      {params_.prior_normalize_sigma >= 0.0, "prior_normalize_sigma must be >= 0"},
      {params_.edge_mask_level >= 0, "edge_mask_level must be >= 0"},
      {params_.edge_mask_sigma > 0.0, "edge_mask_sigma must be > 0"},
      {params_.fb_win_size == 0 || params_.fb_win_size >= 3,
       "fb_win_size must be 0 (win_size) or >= 3"},
  };
  for (const auto& [ok, why] : checks) {
    if (!ok) throw std::invalid_argument(std::string("KltParams: ") + why);
  }
}

void KltTracker::estimate_prior() {
  prior_shift_ = PhaseShift{};
  if (!params_.motion_prior || cur_pyr_.size() < 2) return;
  const int level = clamp_level(cur_pyr_, params_.prior_level);
  cur_pyr_[2 * level].convertTo(prior_f32_, CV_32F);
  if (params_.prior_normalize_sigma > 0.0) {
    cv::GaussianBlur(prior_f32_, prior_mean_, cv::Size(0, 0), params_.prior_normalize_sigma);
    prior_mean_ += 1.0;  // no division by zero in black areas
    cv::divide(prior_f32_, prior_mean_, prior_norm_, 128.0);  // grey-level scale for the texture test
  } else {
    prior_norm_ = prior_f32_;
  }
  PhaseShift s = prior_correlator_.process(prior_norm_);
  s.shift *= static_cast<double>(1 << level);
  prior_shift_ = s;
}

namespace {

// Image motion as a map from current-frame to previous-frame pixels, quadratic in the position
// (x, y normalised to about [-1, 1] by `centre` and `scale`): a frame pair's flow on a lens that
// was not undistorted, or under perspective, is not affine to the half pixel the static-edge test
// needs (the lab floor's recording: affine residual median 0.47 px, p90 0.88 px at 14 px/frame).
struct FlowModel {
  cv::Point2d centre{0.0, 0.0};
  double scale = 1.0;
  cv::Vec6d cx{0, 1, 0, 0, 0, 0}, cy{0, 0, 1, 0, 0, 0};  // terms 1, x, y, x^2, xy, y^2 (normalised)
  int terms = 3;
  double sigma = 0.0;  // robust residual scale of the fit (1.4826 MAD), px of the fitted points
  cv::Point2d operator()(double x, double y) const {
    const double u = (x - centre.x) * scale, v = (y - centre.y) * scale;
    const double t[6] = {1.0, u, v, u * u, u * v, v * v};
    double px = 0.0, py = 0.0;
    for (int k = 0; k < terms; ++k) {
      px += cx[k] * t[k];
      py += cy[k] * t[k];
    }
    return {centre.x + px / scale, centre.y + py / scale};
  }
};

// Least squares from -> to (quadratic with at least 24 points, affine with at least 6), then once
// more over the points within three robust sigmas (1.4826 MAD, at least 0.15 px) of the first fit.
bool fit_flow_model(const std::vector<cv::Point2f>& from, const std::vector<cv::Point2f>& to,
                    cv::Size size, FlowModel& model) {
  const std::size_t n = from.size();
  if (n < 6) return false;
  model.centre = cv::Point2d(0.5 * (size.width - 1), 0.5 * (size.height - 1));
  model.scale = 2.0 / std::max(size.width, size.height);
  model.terms = n >= 24 ? 6 : 3;
  const int m = model.terms;
  std::vector<unsigned char> use(n, 1);
  std::vector<double> res(n);
  for (int round = 0; round < 2; ++round) {
    cv::Mat ata = cv::Mat::zeros(m, m, CV_64F), atx = cv::Mat::zeros(m, 1, CV_64F),
            aty = cv::Mat::zeros(m, 1, CV_64F);
    int used = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!use[i]) continue;
      const double u = (from[i].x - model.centre.x) * model.scale;
      const double v = (from[i].y - model.centre.y) * model.scale;
      const double t[6] = {1.0, u, v, u * u, u * v, v * v};
      const double tx = (to[i].x - model.centre.x) * model.scale;
      const double ty = (to[i].y - model.centre.y) * model.scale;
      for (int r = 0; r < m; ++r) {
        double* row = ata.ptr<double>(r);
        for (int c = 0; c < m; ++c) row[c] += t[r] * t[c];
        atx.at<double>(r) += t[r] * tx;
        aty.at<double>(r) += t[r] * ty;
      }
      ++used;
    }
    if (used < 2 * m) return false;
    cv::Mat sx, sy;
    if (!cv::solve(ata, atx, sx, cv::DECOMP_CHOLESKY) ||
        !cv::solve(ata, aty, sy, cv::DECOMP_CHOLESKY)) {
      return false;
    }
    model.cx = cv::Vec6d::all(0.0);
    model.cy = cv::Vec6d::all(0.0);
    for (int k = 0; k < m; ++k) {
      model.cx[k] = sx.at<double>(k);
      model.cy[k] = sy.at<double>(k);
    }
    for (std::size_t i = 0; i < n; ++i) {
      const cv::Point2d p = model(from[i].x, from[i].y);
      res[i] = std::hypot(p.x - to[i].x, p.y - to[i].y);
    }
    std::vector<double> sorted = res;
    std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
    model.sigma = 1.4826 * sorted[n / 2];
    if (round == 1) break;
    const double limit = std::max(0.15, 3.0 * model.sigma);
    for (std::size_t i = 0; i < n; ++i) use[i] = res[i] <= limit;
  }
  for (int k = 0; k < 6; ++k) {
    if (!std::isfinite(model.cx[k]) || !std::isfinite(model.cy[k])) return false;
  }
  return true;
}

}  // namespace

void KltTracker::build_gradient_edge_mask() {
  edge_mask_.release();
  edge_core_.release();
  if (!params_.edge_mask || cur_pyr_.size() < 2) return;
  const int level = clamp_level(cur_pyr_, params_.edge_mask_level);
  edge_level_used_ = level;
  cur_pyr_[2 * level].convertTo(edge_f32_, CV_32F);
  cv::GaussianBlur(edge_f32_, edge_mean_, cv::Size(0, 0), params_.edge_mask_sigma);
  edge_mean_ += 1.0;
  cv::Sobel(edge_mean_, edge_gx_, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(edge_mean_, edge_gy_, CV_32F, 0, 1, 3, 1.0 / 8.0);
  cv::magnitude(edge_gx_, edge_gy_, edge_mag_);
  cv::divide(edge_mag_, edge_mean_, edge_mag_);
  cv::compare(edge_mag_, params_.edge_mask_threshold, edge_core_, cv::CMP_GT);
  grow_edge_mask();
}

void KltTracker::grow_edge_mask() {
  edge_mask_.release();
  if (edge_core_.empty() || cv::countNonZero(edge_core_) == 0) return;
  // Grow by the LK half window (in this level's pixels) so no window overlaps the edge.
  const double half = 0.5 * std::max(params_.win_size.width, params_.win_size.height);
  const int r = static_cast<int>(std::ceil(half / static_cast<double>(1 << edge_level_used_))) + 1;
  cv::dilate(edge_core_, edge_mask_,
             cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
}

void KltTracker::build_stationary_edge_mask(const std::vector<cv::Point2f>& from,
                                            const std::vector<cv::Point2f>& to) {
  if (log_prev_.empty() || log_prev_.size() != log_cur_.size() ||
      edge_plx_.size() != log_cur_.size()) {
    edge_core_.release();
    edge_mask_.release();
    return;
  }
  const float thr = static_cast<float>(params_.edge_mask_threshold);
  const cv::Size sz = log_cur_.size();

  // The frame's own image motion, from current-frame to previous-frame pixels of this level: a
  // fit of the tracks, or the prior's translation.
  const double s = 1.0 / static_cast<double>(1 << edge_level_used_);
  const double c = 0.5 * ((1 << edge_level_used_) - 1);
  FlowModel model;
  double motion = 0.0;
  bool have = false;
  if (from.size() >= 6) {
    level_from_.resize(from.size());
    level_to_.resize(from.size());
    std::vector<float> mag(from.size());
    for (std::size_t i = 0; i < from.size(); ++i) {
      level_from_[i] = cv::Point2f(static_cast<float>(s * (to[i].x - c)),
                                   static_cast<float>(s * (to[i].y - c)));
      level_to_[i] = cv::Point2f(static_cast<float>(s * (from[i].x - c)),
                                 static_cast<float>(s * (from[i].y - c)));
      mag[i] = static_cast<float>(cv::norm(to[i] - from[i]));
    }
    have = fit_flow_model(level_from_, level_to_, sz, model);
    std::nth_element(mag.begin(), mag.begin() + mag.size() / 2, mag.end());
    motion = mag[mag.size() / 2];
  }
  if (!have && prior_shift_.valid) {
    model = FlowModel{};
    model.cx[0] = -s * prior_shift_.shift.x;
    model.cy[0] = -s * prior_shift_.shift.y;
    motion = std::hypot(prior_shift_.shift.x, prior_shift_.shift.y);
    have = true;
  }
  if (!have || motion < params_.edge_mask_min_motion) {
    // Static and moving look alike: keep the last static edges where this frame still has an
    // edge at the same place (as a static rim does).
    if (!edge_core_.empty() && edge_core_.size() == sz) {
      for (int y = 0; y < sz.height; ++y) {
        unsigned char* core = edge_core_.ptr<unsigned char>(y);
        const float* lx = edge_lx_.ptr<float>(y);
        const float* ly = edge_ly_.ptr<float>(y);
        for (int x = 0; x < sz.width; ++x) {
          if (core[x] && lx[x] * lx[x] + ly[x] * ly[x] <= thr * thr) core[x] = 0;
        }
      }
    }
    grow_edge_mask();
    return;
  }
  // Warp the previous frame's L into this frame; where it came from outside itself, r is unknown.
  map_x_.create(sz, CV_32F);
  map_y_.create(sz, CV_32F);
  const double lo = 1.0, hx = sz.width - 2.0, hy = sz.height - 2.0;
  // model(x, y) per pixel, with the column terms (u, u^2) computed once per frame and the row
  // terms (v, v^2) once per row: the same operations in the same order as FlowModel::operator(),
  // so the same bits, without its term loop (this loop was ~80 % of the mask's time).
  map_u_.resize(sz.width);
  map_uu_.resize(sz.width);
  for (int x = 0; x < sz.width; ++x) {
    map_u_[x] = (x - model.centre.x) * model.scale;
    map_uu_[x] = map_u_[x] * map_u_[x];
  }
  const double* cxk = model.cx.val;
  const double* cyk = model.cy.val;
  for (int y = 0; y < sz.height; ++y) {
    float* mx = map_x_.ptr<float>(y);
    float* my = map_y_.ptr<float>(y);
    const double v = (y - model.centre.y) * model.scale;
    const double vv = v * v;
    const double* u = map_u_.data();
    const double* uu = map_uu_.data();
    for (int x = 0; x < sz.width; ++x) {
      double px = 0.0, py = 0.0;
      px += cxk[0] * 1.0;
      py += cyk[0] * 1.0;
      px += cxk[1] * u[x];
      py += cyk[1] * u[x];
      px += cxk[2] * v;
      py += cyk[2] * v;
      if (model.terms == 6) {
        const double uv = u[x] * v;
        px += cxk[3] * uu[x];
        py += cyk[3] * uu[x];
        px += cxk[4] * uv;
        py += cyk[4] * uv;
        px += cxk[5] * vv;
        py += cyk[5] * vv;
      }
      const double qx = model.centre.x + px / model.scale;
      const double qy = model.centre.y + py / model.scale;
      const bool inside = qx >= lo && qy >= lo && qx <= hx && qy <= hy;
      mx[x] = inside ? static_cast<float>(qx) : -1000.0f;
      my[x] = inside ? static_cast<float>(qy) : -1000.0f;
    }
  }
  cv::remap(log_prev_, log_warped_, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(std::nan("")));
  cv::Mat r = log_cur_ - log_warped_;
  edge_core_.create(sz, CV_8U);
  // A global gain change (auto exposure) shifts r by a constant: measure from its median.
  sample_.clear();
  for (int y = 0; y < sz.height; y += 2) {
    const float* rr = r.ptr<float>(y);
    for (int x = 0; x < sz.width; x += 2) {
      if (!std::isnan(rr[x])) sample_.push_back(rr[x]);
    }
  }
  if (sample_.empty()) {
    edge_core_.release();
    edge_mask_.release();
    return;
  }
  std::nth_element(sample_.begin(), sample_.begin() + sample_.size() / 2, sample_.end());
  const float offset = sample_[sample_.size() / 2];
  const float change = static_cast<float>(params_.edge_mask_change);
  // Where the motion model misses by sigma px, a texture edge of gradient g leaves |r| ~ g sigma:
  // the threshold grows with it (blurred, rolling-shutter frames), so only what the model cannot
  // explain at all is taken for a static edge.
  const float slack = static_cast<float>(2.0 * model.sigma);
  for (int y = 0; y < sz.height; ++y) {
    unsigned char* core = edge_core_.ptr<unsigned char>(y);
    const float* rr = r.ptr<float>(y);
    const float* lx = edge_lx_.ptr<float>(y);
    const float* ly = edge_ly_.ptr<float>(y);
    const float* px = edge_plx_.ptr<float>(y);
    const float* py = edge_ply_.ptr<float>(y);
    for (int x = 0; x < sz.width; ++x) {
      // An edge of this frame whose brightness the ground's motion does not explain, and that the
      // previous frame had at the same place (so it is not a texture edge whose blur changed).
      const bool edge = lx[x] * lx[x] + ly[x] * ly[x] > thr * thr;
      const bool was_here = px[x] * lx[x] + py[x] * ly[x] > 0.5f * thr * thr;
      const float g = std::sqrt(lx[x] * lx[x] + ly[x] * ly[x]);
      core[x] = (edge && was_here && std::fabs(rr[x] - offset) > change + slack * g) ? 255 : 0;
    }
  }
  grow_edge_mask();
}

bool KltTracker::in_edge_mask(const cv::Point2f& p) const {
  if (edge_mask_.empty()) return false;
  const float s = 1.0f / static_cast<float>(1 << edge_level_used_);
  const int x = static_cast<int>(p.x * s + 0.5f);
  const int y = static_cast<int>(p.y * s + 0.5f);
  if (x < 0 || y < 0 || x >= edge_mask_.cols || y >= edge_mask_.rows) return false;
  return edge_mask_.at<unsigned char>(y, x) != 0;
}

double KltTracker::masked_fraction() const {
  if (edge_mask_.empty()) return 0.0;
  return static_cast<double>(cv::countNonZero(edge_mask_)) /
         static_cast<double>(edge_mask_.total());
}

bool KltTracker::residual_ok(std::size_t i) {
  if (err_fwd_[i] <= params_.max_residual) return true;
  if (params_.residual_mode != KltParams::ResidualMode::kGainBias) return false;
  if (gain_residual_[i] < 0.0f) {
    // Gain and bias of the window removed: I1 ~ a I0 + b with a = std1 / std0.
    const cv::Size win = params_.win_size;
    cv::getRectSubPix(prev_pyr_[0], win, points_[i], patch0_, CV_32F);
    cv::getRectSubPix(cur_pyr_[0], win, fwd_[i], patch1_, CV_32F);
    cv::Scalar m0, s0, m1, s1;
    cv::meanStdDev(patch0_, m0, s0);
    cv::meanStdDev(patch1_, m1, s1);
    float res = std::numeric_limits<float>::max();
    if (s0[0] > 1e-3 && std::isfinite(s1[0])) {
      const double g = s1[0] / s0[0];
      double sum = 0.0;
      for (int y = 0; y < win.height; ++y) {
        const float* p0 = patch0_.ptr<float>(y);
        const float* p1 = patch1_.ptr<float>(y);
        for (int x = 0; x < win.width; ++x) {
          sum += std::fabs((p1[x] - m1[0]) - g * (p0[x] - m0[0]));
        }
      }
      res = static_cast<float>(sum / win.area());
    }
    gain_residual_[i] = res;
  }
  return gain_residual_[i] <= params_.max_residual;
}

void KltTracker::reset() {
  has_prev_ = false;
  points_.clear();
  ids_.clear();
  ages_.clear();
  velocity_.clear();
  median_flow_ = cv::Point2f(0.0f, 0.0f);
  prev_pyr_.clear();
  prior_correlator_.reset();
  prior_shift_ = PhaseShift{};
  log_prev_.release();
  edge_core_.release();
  edge_mask_.release();
}

bool KltTracker::needs_replenish() const {
  if (points_.size() < params_.replenish_fraction * params_.max_features) return true;
  std::vector<unsigned char> cells(params_.grid_cols * params_.grid_rows, 0);
  for (const auto& p : points_) {
    const int cx = std::clamp(static_cast<int>(p.x * params_.grid_cols / size_.width), 0,
                              params_.grid_cols - 1);
    const int cy = std::clamp(static_cast<int>(p.y * params_.grid_rows / size_.height), 0,
                              params_.grid_rows - 1);
    cells[cy * params_.grid_cols + cx] = 1;
  }
  const int occupied = static_cast<int>(std::count(cells.begin(), cells.end(), 1));
  return occupied < params_.min_occupied_fraction * static_cast<double>(cells.size());
}

void KltTracker::replenish(const cv::Mat& grey, FlowField& out) {
  const int wanted = params_.max_features - static_cast<int>(points_.size());
  if (wanted <= 0) return;
  cv::Mat mask(grey.size(), CV_8U, cv::Scalar(0));
  const int b = std::max(params_.border, 1);
  if (grey.cols <= 2 * b || grey.rows <= 2 * b) return;
  mask(cv::Rect(b, b, grey.cols - 2 * b, grey.rows - 2 * b)).setTo(255);
  const int radius = std::max(1, static_cast<int>(std::lround(params_.min_distance)));
  for (const auto& p : points_) cv::circle(mask, p, radius, cv::Scalar(0), cv::FILLED);
  if (!edge_mask_.empty()) {
    cv::Mat band;
    cv::resize(edge_mask_, band, grey.size(), 0, 0, cv::INTER_NEAREST);
    mask.setTo(cv::Scalar(0), band);
  }
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(grey, corners, wanted, params_.quality_level, params_.min_distance, mask,
                          params_.block_size);
  for (const auto& c : corners) {
    points_.push_back(c);
    ids_.push_back(next_id_++);
    ages_.push_back(0);
    velocity_.push_back(median_flow_);
  }
  out.detected = static_cast<int>(corners.size());
}

FlowField KltTracker::process(const cv::Mat& frame) {
  FlowField out;
  if (frame.empty()) return out;
  if (frame.depth() != CV_8U || (frame.channels() != 1 && frame.channels() != 3)) {
    throw std::invalid_argument("KltTracker: frame must be CV_8UC1 or CV_8UC3");
  }
  cv::Mat grey = frame;
  if (frame.channels() == 3) {
    cv::cvtColor(frame, grey_, cv::COLOR_BGR2GRAY);
    grey = grey_;
  }
  out.image_size = grey.size();
  if (has_prev_ && grey.size() != size_) {
    if (!params_.reset_on_size_change) {
      throw std::invalid_argument("KltTracker: frame size changed mid-stream");
    }
    reset();
  }
  size_ = grey.size();
  if (!has_prev_) out.reset = true;

  // tryReuseInputImage = false: the pyramid owns bordered copies, never the caller's pixels.
  cv::buildOpticalFlowPyramid(grey, cur_pyr_, params_.win_size, params_.max_level, true,
                              cv::BORDER_REFLECT_101, cv::BORDER_CONSTANT, false);
  const bool stationary_mask =
      params_.edge_mask && params_.edge_mask_mode == KltParams::EdgeMaskMode::kStationary;
  if (params_.edge_mask && !stationary_mask) {
    build_gradient_edge_mask();
  } else if (stationary_mask && cur_pyr_.size() >= 2) {
    const int level = clamp_level(cur_pyr_, params_.edge_mask_level);
    edge_level_used_ = level;
    cur_pyr_[2 * level].convertTo(edge_f32_, CV_32F);
    cv::GaussianBlur(edge_f32_, log_cur_, cv::Size(0, 0), params_.edge_mask_sigma);
    log_cur_ += 1.0;
    cv::log(log_cur_, log_cur_);
    cv::Sobel(log_cur_, edge_lx_, CV_32F, 1, 0, 3, 1.0 / 8.0);
    cv::Sobel(log_cur_, edge_ly_, CV_32F, 0, 1, 3, 1.0 / 8.0);
  } else {
    edge_mask_.release();
  }
  estimate_prior();
  const bool use_prior = has_prev_ && prior_shift_.valid;
  const cv::Point2f prior(static_cast<float>(prior_shift_.shift.x),
                          static_cast<float>(prior_shift_.shift.y));

  const bool tracking = has_prev_ && !points_.empty();
  if (tracking) {
    const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                params_.max_iterations, params_.epsilon);
    const float lo_in = static_cast<float>(params_.border);
    const float hx = static_cast<float>(size_.width - 1 - params_.border);
    const float hy = static_cast<float>(size_.height - 1 - params_.border);
    gain_residual_.assign(points_.size(), -1.0f);
    if (params_.predict_motion) {
      fwd_.resize(points_.size());
      for (std::size_t i = 0; i < points_.size(); ++i) {
        fwd_[i] = points_[i] + (use_prior ? prior + (velocity_[i] - median_flow_) : velocity_[i]);
      }
      cv::calcOpticalFlowPyrLK(prev_pyr_, cur_pyr_, points_, fwd_, status_fwd_, err_fwd_,
                               params_.win_size,
                               std::min(params_.predicted_max_level, params_.max_level), term,
                               cv::OPTFLOW_USE_INITIAL_FLOW, params_.min_eig_threshold);
      // Retry failures (or predictions that ran out of the image) over the full pyramid.
      std::vector<std::size_t> retry;
      for (std::size_t i = 0; i < points_.size(); ++i) {
        const cv::Point2f& c = fwd_[i];
        if (!status_fwd_[i] || !(c.x >= lo_in && c.y >= lo_in && c.x <= hx && c.y <= hy) ||
            !residual_ok(i)) {
          retry.push_back(i);
        }
      }
      if (!retry.empty() && params_.max_level > params_.predicted_max_level) {
        // From the prior when there is one (zero motion is what failed on the coarse levels),
        // otherwise from zero.
        retry_prev_.clear();
        retry_cur_.clear();
        for (std::size_t i : retry) {
          retry_prev_.push_back(points_[i]);
          retry_cur_.push_back(points_[i] + (use_prior ? prior : cv::Point2f(0.0f, 0.0f)));
        }
        cv::calcOpticalFlowPyrLK(prev_pyr_, cur_pyr_, retry_prev_, retry_cur_, retry_status_,
                                 retry_err_, params_.win_size, params_.max_level, term,
                                 cv::OPTFLOW_USE_INITIAL_FLOW, params_.min_eig_threshold);
        for (std::size_t k = 0; k < retry.size(); ++k) {
          fwd_[retry[k]] = retry_cur_[k];
          status_fwd_[retry[k]] = retry_status_[k];
          err_fwd_[retry[k]] = retry_err_[k];
          gain_residual_[retry[k]] = -1.0f;
        }
      }
    } else {
      fwd_.resize(points_.size());
      for (std::size_t i = 0; i < points_.size(); ++i) {
        fwd_[i] = points_[i] + (use_prior ? prior : cv::Point2f(0.0f, 0.0f));
      }
      cv::calcOpticalFlowPyrLK(prev_pyr_, cur_pyr_, points_, fwd_, status_fwd_, err_fwd_,
                               params_.win_size, params_.max_level, term,
                               cv::OPTFLOW_USE_INITIAL_FLOW, params_.min_eig_threshold);
    }
    back_ = points_;
    const cv::Size fb_win = params_.fb_win_size > 0
                                ? cv::Size(params_.fb_win_size, params_.fb_win_size)
                                : params_.win_size;
    cv::calcOpticalFlowPyrLK(cur_pyr_, prev_pyr_, fwd_, back_, status_back_, err_back_, fb_win,
                             std::min(params_.fb_max_level, params_.max_level),
                             term, cv::OPTFLOW_USE_INITIAL_FLOW, params_.min_eig_threshold);
    const float lo = static_cast<float>(params_.border);
    const float hi_x = static_cast<float>(size_.width - 1 - params_.border);
    const float hi_y = static_cast<float>(size_.height - 1 - params_.border);
    accepted_.assign(points_.size(), 0);
    mask_from_.clear();
    mask_to_.clear();
    for (std::size_t i = 0; i < points_.size(); ++i) {
      const cv::Point2f& c = fwd_[i];
      const float fb = static_cast<float>(cv::norm(back_[i] - points_[i]));
      accepted_[i] = status_fwd_[i] && status_back_[i] && std::isfinite(c.x) &&
                     std::isfinite(c.y) && c.x >= lo && c.y >= lo && c.x <= hi_x &&
                     c.y <= hi_y && fb <= params_.max_fb_error && residual_ok(i);
      if (accepted_[i]) {
        mask_from_.push_back(points_[i]);
        mask_to_.push_back(c);
      }
    }
    if (stationary_mask) build_stationary_edge_mask(mask_from_, mask_to_);
    std::size_t keep = 0;
    out.tracks.reserve(points_.size());
    for (std::size_t i = 0; i < points_.size(); ++i) {
      const cv::Point2f& c = fwd_[i];
      const float fb = static_cast<float>(cv::norm(back_[i] - points_[i]));
      const bool ok = accepted_[i] && !in_edge_mask(c);
      if (!ok) continue;
      Track t;
      t.prev_pt = points_[i];
      t.cur_pt = c;
      t.fb_error = fb;
      // The residual the track passed on (gain and bias removed when the raw one was too high).
      t.residual = err_fwd_[i] <= params_.max_residual ? err_fwd_[i] : gain_residual_[i];
      t.id = ids_[i];
      t.age = ages_[i] + 1;
      out.tracks.push_back(t);
      points_[keep] = c;
      ids_[keep] = ids_[i];
      ages_[keep] = t.age;
      velocity_[keep] = c - t.prev_pt;
      ++keep;
    }
    out.lost = static_cast<int>(points_.size() - keep);
    points_.resize(keep);
    ids_.resize(keep);
    ages_.resize(keep);
    velocity_.resize(keep);
    if (keep > 0) {
      std::vector<float> vx(keep), vy(keep);
      for (std::size_t i = 0; i < keep; ++i) {
        vx[i] = velocity_[i].x;
        vy[i] = velocity_[i].y;
      }
      std::nth_element(vx.begin(), vx.begin() + keep / 2, vx.end());
      std::nth_element(vy.begin(), vy.begin() + keep / 2, vy.end());
      median_flow_ = cv::Point2f(vx[keep / 2], vy[keep / 2]);
    }
  }

  if (stationary_mask && !tracking) {
    // No tracks to measure the motion with: the prior's translation, or the last mask.
    mask_from_.clear();
    mask_to_.clear();
    build_stationary_edge_mask(mask_from_, mask_to_);
  }
  out.masked_fraction = masked_fraction();
  if (needs_replenish()) replenish(grey, out);

  if (stationary_mask) {
    std::swap(log_prev_, log_cur_);
    std::swap(edge_plx_, edge_lx_);
    std::swap(edge_ply_, edge_ly_);
  }
  std::swap(prev_pyr_, cur_pyr_);
  has_prev_ = true;
  return out;
}

}  // namespace furrow::vo
