// SPDX-License-Identifier: Apache-2.0
#include "vo/opencv_baseline.hpp"

#include <cmath>
#include <stdexcept>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace furrow::vo {

OpenCvBaseline::OpenCvBaseline(OpenCvBaselineParams params) : p_(params) {
  if (p_.max_corners < 2 || !(p_.quality_level > 0.0) || p_.win_size < 3 || p_.max_level < 0 ||
      !(p_.ransac_threshold > 0.0) || p_.min_inliers < 2 || p_.block_size < 1) {
    throw std::invalid_argument("OpenCvBaselineParams out of range");
  }
}

SimilarityMotion OpenCvBaseline::process(const cv::Mat& frame) {
  SimilarityMotion m;
  cv::Mat grey;
  if (frame.channels() == 3) {
    cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
  } else if (frame.channels() == 1) {
    grey = frame.clone();
  } else {
    throw std::invalid_argument("OpenCvBaseline: frame must have 1 or 3 channels");
  }
  if (prev_.empty() || prev_.size() != grey.size()) {
    prev_ = grey;
    m.reset = true;
    return m;
  }
  std::vector<cv::Point2f> p0, p1;
  cv::goodFeaturesToTrack(prev_, p0, p_.max_corners, p_.quality_level, p_.min_distance, cv::noArray(),
                          p_.block_size);
  m.corners = static_cast<int>(p0.size());
  if (p0.size() >= 2) {
    std::vector<unsigned char> status;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(prev_, grey, p0, p1, status, err,
                             cv::Size(p_.win_size, p_.win_size), p_.max_level);
    std::vector<cv::Point2f> a, b;
    for (std::size_t i = 0; i < p0.size(); ++i) {
      if (status[i] && std::isfinite(p1[i].x) && std::isfinite(p1[i].y)) {
        a.push_back(p0[i]);
        b.push_back(p1[i]);
      }
    }
    m.tracked = static_cast<int>(a.size());
    if (a.size() >= 2) {
      std::vector<unsigned char> inl;
      const cv::Mat A = cv::estimateAffinePartial2D(a, b, inl, cv::RANSAC, p_.ransac_threshold);
      if (!A.empty()) {
        int n = 0;
        for (unsigned char k : inl) n += k ? 1 : 0;
        m.inliers = n;
        cv::Mat A64;
        A.convertTo(A64, CV_64F);
        m.affine = cv::Matx23d(A64);
        m.angle = std::atan2(m.affine(1, 0), m.affine(0, 0));
        m.scale = std::hypot(m.affine(0, 0), m.affine(1, 0));
        m.translation = cv::Point2d(m.affine(0, 2), m.affine(1, 2));
        m.valid = n >= p_.min_inliers && std::isfinite(m.angle) && std::isfinite(m.scale);
      }
    }
  }
  prev_ = grey;
  return m;
}

}  // namespace furrow::vo
