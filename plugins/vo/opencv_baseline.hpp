// SPDX-License-Identifier: Apache-2.0
#pragma once
// The plain OpenCV visual odometry a newcomer writes first, kept as the measuring stick for the
// Furrow VO chains (docs/vo.md "Real recording"): per frame pair, Shi-Tomasi corners in the
// previous frame (cv::goodFeaturesToTrack), pyramidal Lucas-Kanade into the current one
// (cv::calcOpticalFlowPyrLK), and a RANSAC similarity fit (cv::estimateAffinePartial2D); the
// heading is the accumulated rotation of the fits. No state is carried but the previous frame.
#include <opencv2/core.hpp>

namespace furrow::vo {

struct OpenCvBaselineParams {
  int max_corners = 200;
  double quality_level = 0.01;
  double min_distance = 10.0;  // px
  int block_size = 3;
  int win_size = 21;           // LK window side, px
  int max_level = 3;
  double ransac_threshold = 3.0;  // px
  int min_inliers = 6;
};

// cur ~ scale * R(angle) * prev + translation, in pixels (u right, v down). For a downward camera
// with the image top forward, `angle` is the vehicle's heading change (docs/vo.md).
struct SimilarityMotion {
  bool valid = false;
  bool reset = false;  // first frame, or the size changed: nothing to compare with
  double angle = 0.0;  // rad
  double scale = 1.0;
  cv::Point2d translation{0.0, 0.0};
  cv::Matx23d affine = cv::Matx23d(1, 0, 0, 0, 1, 0);
  int corners = 0, tracked = 0, inliers = 0;
};

class OpenCvBaseline {
 public:
  explicit OpenCvBaseline(OpenCvBaselineParams params = {});
  // frame: CV_8UC1 or CV_8UC3. Compares it with the previous frame and keeps it.
  SimilarityMotion process(const cv::Mat& frame);
  void reset() { prev_.release(); }
  const OpenCvBaselineParams& params() const { return p_; }

 private:
  OpenCvBaselineParams p_;
  cv::Mat prev_;
};

}  // namespace furrow::vo
