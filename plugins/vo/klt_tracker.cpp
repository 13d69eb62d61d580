#include "vo/klt_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <stdexcept>

namespace furrow::vo {

KltTracker::KltTracker(KltParams params) : params_(params) {
  if (params_.max_features <= 0 || params_.max_level < 0 || params_.win_size.width < 3 ||
      params_.win_size.height < 3 || params_.grid_cols <= 0 || params_.grid_rows <= 0) {
    throw std::invalid_argument("KltParams out of range");
  }
}

void KltTracker::reset() {
  has_prev_ = false;
  points_.clear();
  ids_.clear();
  ages_.clear();
  velocity_.clear();
  median_flow_ = cv::Point2f(0.0f, 0.0f);
  prev_pyr_.clear();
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

  if (has_prev_ && !points_.empty()) {
    const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                params_.max_iterations, params_.epsilon);
    const float lo_in = static_cast<float>(params_.border);
    const float hx = static_cast<float>(size_.width - 1 - params_.border);
    const float hy = static_cast<float>(size_.height - 1 - params_.border);
    if (params_.predict_motion) {
      fwd_.resize(points_.size());
      for (std::size_t i = 0; i < points_.size(); ++i) fwd_[i] = points_[i] + velocity_[i];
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
        retry_prev_.clear();
        for (std::size_t i : retry) retry_prev_.push_back(points_[i]);
        cv::calcOpticalFlowPyrLK(prev_pyr_, cur_pyr_, retry_prev_, retry_cur_, retry_status_,
                                 retry_err_, params_.win_size, params_.max_level, term, 0,
                                 params_.min_eig_threshold);
        for (std::size_t k = 0; k < retry.size(); ++k) {
          fwd_[retry[k]] = retry_cur_[k];
          status_fwd_[retry[k]] = retry_status_[k];
          err_fwd_[retry[k]] = retry_err_[k];
        }
      }
    } else {
      cv::calcOpticalFlowPyrLK(prev_pyr_, cur_pyr_, points_, fwd_, status_fwd_, err_fwd_,
                               params_.win_size, params_.max_level, term, 0,
                               params_.min_eig_threshold);
    }
    back_ = points_;
    cv::calcOpticalFlowPyrLK(cur_pyr_, prev_pyr_, fwd_, back_, status_back_, err_back_,
                             params_.win_size, std::min(params_.fb_max_level, params_.max_level),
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
                      fb <= params_.max_fb_error && err_fwd_[i] <= params_.max_residual;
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
