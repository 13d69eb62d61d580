#include "vo/klt_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <stdexcept>
#include <string>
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

void KltTracker::build_edge_mask() {
  edge_mask_.release();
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
  cv::compare(edge_mag_, params_.edge_mask_threshold, edge_mask_, cv::CMP_GT);
  if (cv::countNonZero(edge_mask_) == 0) {
    edge_mask_.release();
    return;
  }
  // Grow by the LK half window (in this level's pixels) so no window overlaps the edge.
  const double half = 0.5 * std::max(params_.win_size.width, params_.win_size.height);
  const int r = static_cast<int>(std::ceil(half / static_cast<double>(1 << level))) + 1;
  cv::dilate(edge_mask_, edge_mask_,
             cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
}

bool KltTracker::in_edge_mask(const cv::Point2f& p) const {
  if (edge_mask_.empty()) return false;
  const float s = 1.0f / static_cast<float>(1 << edge_level_used_);
  const int x = static_cast<int>(p.x * s + 0.5f);
  const int y = static_cast<int>(p.y * s + 0.5f);
  if (x < 0 || y < 0 || x >= edge_mask_.cols || y >= edge_mask_.rows) return false;
  return edge_mask_.at<unsigned char>(y, x) != 0;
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
  build_edge_mask();
  if (!edge_mask_.empty()) {
    out.masked_fraction = static_cast<double>(cv::countNonZero(edge_mask_)) /
                          static_cast<double>(edge_mask_.total());
  }
  estimate_prior();
  const bool use_prior = has_prev_ && prior_shift_.valid;
  const cv::Point2f prior(static_cast<float>(prior_shift_.shift.x),
                          static_cast<float>(prior_shift_.shift.y));

  if (has_prev_ && !points_.empty()) {
    const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                params_.max_iterations, params_.epsilon);
    const float lo_in = static_cast<float>(params_.border);
    const float hx = static_cast<float>(size_.width - 1 - params_.border);
    const float hy = static_cast<float>(size_.height - 1 - params_.border);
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
            err_fwd_[i] > params_.max_residual) {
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
    std::size_t keep = 0;
    out.tracks.reserve(points_.size());
    for (std::size_t i = 0; i < points_.size(); ++i) {
      const cv::Point2f& c = fwd_[i];
      const float fb = static_cast<float>(cv::norm(back_[i] - points_[i]));
      const bool ok = status_fwd_[i] && status_back_[i] && std::isfinite(c.x) &&
                      std::isfinite(c.y) && c.x >= lo && c.y >= lo && c.x <= hi_x && c.y <= hi_y &&
                      fb <= params_.max_fb_error && err_fwd_[i] <= params_.max_residual &&
                      !in_edge_mask(c);
      if (!ok) continue;
      Track t;
      t.prev_pt = points_[i];
      t.cur_pt = c;
      t.fb_error = fb;
      t.residual = err_fwd_[i];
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

  if (needs_replenish()) replenish(grey, out);

  std::swap(prev_pyr_, cur_pyr_);
  has_prev_ = true;
  return out;
}

}  // namespace furrow::vo
