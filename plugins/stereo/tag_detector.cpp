// SPDX-License-Identifier: Apache-2.0
#include "stereo/tag_detector.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace furrow::stereo {

cv::Mat colour_mask(const cv::Mat& bgr, const HsvRange& range) {
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);  // 8U: H in [0, 180) = degrees / 2, S, V in [0, 255]
  const auto h = [](double deg) { return std::clamp(deg / 2.0, 0.0, 180.0); };
  const double s_lo = std::clamp(range.sat_min, 0.0, 1.0) * 255.0;
  const double v_lo = std::clamp(range.val_min, 0.0, 1.0) * 255.0;
  const double v_hi = std::clamp(range.val_max, 0.0, 1.0) * 255.0;
  cv::Mat mask;
  if (range.wraps()) {
    cv::Mat upper;
    cv::inRange(hsv, cv::Scalar(h(range.hue_min_deg), s_lo, v_lo), cv::Scalar(180, 255, v_hi), upper);
    cv::inRange(hsv, cv::Scalar(0, s_lo, v_lo), cv::Scalar(h(range.hue_max_deg), 255, v_hi), mask);
    mask |= upper;
  } else {
    cv::inRange(hsv, cv::Scalar(h(range.hue_min_deg), s_lo, v_lo),
                cv::Scalar(h(range.hue_max_deg), 255, v_hi), mask);
  }
  return mask;
}

cv::Rect template_window(cv::Size image, cv::Point2d center, int size) {
  if (size <= 0 || !std::isfinite(center.x) || !std::isfinite(center.y)) return {};
  const int x0 = static_cast<int>(std::lround(center.x)) - size / 2;
  const int y0 = static_cast<int>(std::lround(center.y)) - size / 2;
  const cv::Rect r(x0, y0, size, size);
  if (x0 < 0 || y0 < 0 || x0 + size > image.width || y0 + size > image.height) return {};
  return r;
}

TagDetector::TagDetector(TagDetectorParams params) : params_(params) {}

std::vector<Blob> TagDetector::blobs(const cv::Mat& bgr, const cv::Rect& roi_in,
                                     bool* region_edge_contact) const {
  std::vector<Blob> out;
  if (region_edge_contact) *region_edge_contact = false;
  if (bgr.empty() || bgr.type() != CV_8UC3) return out;
  const cv::Rect full(0, 0, bgr.cols, bgr.rows);
  const cv::Rect roi = roi_in.area() > 0 ? (roi_in & full) : full;
  if (roi.area() <= 0) return out;
  // detect_in sums image coordinates, so that a region search gives the whole-image search's
  // centroid bit for bit; blob_in (stereo.match's refinement) keeps mean + roi offset, the
  // arithmetic its outputs were always computed with.
  const cv::Point sum_offset = region_edge_contact ? roi.tl() : cv::Point(0, 0);
  const cv::Point2d mean_offset = region_edge_contact ? cv::Point2d(0, 0) : cv::Point2d(roi.tl());
  const cv::Mat mask = colour_mask(bgr(roi), params_.colour);
  // Smoothing (thesis 5.3): a box filter on the mask; a pixel stays if enough of its window is
  // tag-coloured. This removes single noisy pixels and thin clutter without moving blob centres.
  cv::Mat smooth = mask;
  const int k = std::max(1, params_.smooth_size | 1);
  if (k > 1) cv::blur(mask, smooth, cv::Size(k, k), cv::Point(-1, -1), cv::BORDER_CONSTANT);
  cv::Mat binary;
  cv::threshold(smooth, binary, std::clamp(params_.smooth_threshold, 0.0, 1.0) * 255.0 - 0.5, 255,
                cv::THRESH_BINARY);
  if (region_edge_contact && roi != full) {
    // Only pixels more than k/2 inside a side of the region have the same smoothed value as in a
    // whole-image search. If the band of the k/2 + 1 outer pixels along every side that is not
    // the image's own edge is empty, it separates (8-connectivity cannot cross a 1 px empty line)
    // every blob of the region from the rest of the image, so each is exactly the whole-image
    // search's blob; otherwise a blob may be cut or joined outside and the caller must not trust
    // the region.
    const int reach = std::min(k / 2 + 1, std::min(binary.cols, binary.rows));
    const auto any = [&](const cv::Rect& band) { return cv::countNonZero(binary(band)) > 0; };
    bool contact = false;
    if (roi.x > 0) contact = contact || any(cv::Rect(0, 0, reach, binary.rows));
    if (roi.y > 0) contact = contact || any(cv::Rect(0, 0, binary.cols, reach));
    if (roi.br().x < full.width)
      contact = contact || any(cv::Rect(binary.cols - reach, 0, reach, binary.rows));
    if (roi.br().y < full.height)
      contact = contact || any(cv::Rect(0, binary.rows - reach, binary.cols, reach));
    *region_edge_contact = contact;
  }
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(binary, labels, stats, centroids, 8, CV_32S);
  const double max_area = params_.max_blob_fraction * static_cast<double>(full.area());
  for (int i = 1; i < n; ++i) {
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (area < params_.min_blob_area || area > max_area) continue;
    Blob b;
    b.area = area;
    b.box = cv::Rect(stats.at<int>(i, cv::CC_STAT_LEFT), stats.at<int>(i, cv::CC_STAT_TOP),
                     stats.at<int>(i, cv::CC_STAT_WIDTH), stats.at<int>(i, cv::CC_STAT_HEIGHT));
    // Centroid of the unsmoothed colour pixels inside the blob: the box filter is symmetric, but
    // the raw pixels keep the shape at the rim where the smoothed mask is cut by the threshold.
    double sx = 0, sy = 0, sw = 0;
    int best = -1;
    for (int y = b.box.y; y < b.box.y + b.box.height; ++y) {
      const int* lab = labels.ptr<int>(y);
      const unsigned char* m = mask.ptr<unsigned char>(y);
      const unsigned char* s = smooth.ptr<unsigned char>(y);
      for (int x = b.box.x; x < b.box.x + b.box.width; ++x) {
        if (lab[x] != i) continue;
        if (m[x]) {
          sx += x + sum_offset.x;
          sy += y + sum_offset.y;
          sw += 1;
        }
        if (s[x] > best) {
          best = s[x];
          b.peak = cv::Point(x + roi.x, y + roi.y);
        }
      }
    }
    if (sw <= 0) continue;
    b.centroid = cv::Point2d(sx / sw + mean_offset.x, sy / sw + mean_offset.y);
    b.box.x += roi.x;
    b.box.y += roi.y;
    out.push_back(b);
  }
  std::sort(out.begin(), out.end(), [](const Blob& a, const Blob& b) { return a.area > b.area; });
  return out;
}

TagDetection TagDetector::detect(const cv::Mat& bgr, std::optional<cv::Point2d> previous) const {
  return detect_in(bgr, cv::Rect(), previous);
}

TagDetection TagDetector::detect_in(const cv::Mat& bgr, const cv::Rect& region,
                                    std::optional<cv::Point2d> previous) const {
  TagDetection d;
  if (bgr.empty()) {
    d.reason = "empty image";
    return d;
  }
  if (bgr.type() != CV_8UC3) {
    d.reason = "image is not 8-bit BGR (a colour tag needs colour)";
    return d;
  }
  const cv::Rect full(0, 0, bgr.cols, bgr.rows);
  const cv::Rect roi = region.area() > 0 ? (region & full) : full;
  if (roi.area() <= 0) {
    d.reason = "search region outside the image";
    d.region_edge_contact = true;
    return d;
  }
  const std::vector<Blob> found = blobs(bgr, roi, &d.region_edge_contact);
  d.candidates = static_cast<int>(found.size());
  if (found.empty()) {
    d.reason = "no tag-coloured blob";
    return d;
  }
  if (d.candidates > params_.max_blob_count) {
    d.reason = "too many tag-coloured blobs (" + std::to_string(d.candidates) + ")";
    return d;
  }
  std::size_t pick = 0;
  if (params_.selection == BlobSelection::kNearest && previous && std::isfinite(previous->x) &&
      std::isfinite(previous->y)) {
    double best = 1e300;
    for (std::size_t i = 0; i < found.size(); ++i) {
      const cv::Point2d e = found[i].centroid - *previous;
      const double d2 = e.dot(e);
      if (d2 < best) {
        best = d2;
        pick = i;
      }
    }
  }
  const Blob& b = found[pick];
  d.found = true;
  d.center = b.centroid;
  d.peak = b.peak;
  d.area = b.area;
  d.box = b.box;
  // Size term: a blob at the minimum area is barely a tag, four times that is fully credible.
  const double size_term = std::clamp(static_cast<double>(b.area) / (4.0 * std::max(1, params_.min_blob_area)), 0.25, 1.0);
  // Ambiguity term: the largest other blob relative to the chosen one.
  double rival = 0.0;
  for (std::size_t i = 0; i < found.size(); ++i) {
    if (i != pick) rival = std::max(rival, static_cast<double>(found[i].area) / b.area);
  }
  const double ambiguity = 1.0 - std::clamp(params_.ambiguity_penalty, 0.0, 1.0) * std::min(1.0, rival);
  d.confidence = std::clamp(size_term * ambiguity, 0.0, 1.0);
  return d;
}

std::optional<TagDetector::RoiBlob> TagDetector::blob_in(const cv::Mat& bgr, const cv::Rect& roi) const {
  if (bgr.empty()) return std::nullopt;
  const cv::Rect r = roi & cv::Rect(0, 0, bgr.cols, bgr.rows);
  if (r.area() <= 0) return std::nullopt;
  const std::vector<Blob> found = blobs(bgr, r);
  if (found.empty()) return std::nullopt;
  const Blob& b = found.front();
  RoiBlob out;
  out.centroid = b.centroid;
  out.area = b.area;
  out.extent = std::max(b.box.width, b.box.height);
  out.touches_border = b.box.x <= r.x || b.box.y <= r.y || b.box.br().x >= r.br().x ||
                       b.box.br().y >= r.br().y;
  return out;
}

}  // namespace furrow::stereo
