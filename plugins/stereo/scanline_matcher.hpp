// SPDX-License-Identifier: Apache-2.0
#pragma once
// Template matching along the scan line of a rectified stereo pair (thesis 5.3, eq. 5.7-5.12).
//
// A template (20 x 20 px in the thesis) is cut around a point of one image and searched in the
// other image along the same scan line, over a disparity interval, with normalized
// cross-correlation (zero-mean, cv::TM_CCOEFF_NORMED). The thesis' scan-line check (eq. 5.8,
// y_l = y_r for aligned cameras) is applied by searching a few rows more than the accepted
// tolerance: a best match outside +-row_tolerance rows means the pair is not rectified well enough
// (or the match is wrong) and is rejected. The integer peak is refined to sub-pixel by a parabola
// through the peak and its two neighbours along the scan line (and across rows for the row
// offset).
//
// Disparity is always d = x_left - x_right (>= 0 for points in front of a rectified pair): with
// the template in the right image (the thesis' choice) the search runs to the right in the left
// image; with the template in the left image (Middlebury ground truth is for the left image) it
// runs to the left in the right image.
//
// No framework types. Thread safety: match_along_scanline() is a pure function.
#include <string>

#include <opencv2/core.hpp>

namespace furrow::stereo {

enum class TemplateSide { kRight, kLeft };

// What is correlated. kIntensity: the pixels as given (grey or colour). kRedness: max(0, R -
// max(G, B)) of BGR images, computed on the template and the search strip only: for the colour
// tag this is the colour-filtered image of the thesis' steps 2-3, so a small far ball is matched
// by its own shape instead of the background around it (which sits at another depth).
enum class MatchFeature { kIntensity, kRedness };

struct ScanlineMatchParams {
  int template_width = 20;   // px (thesis: 20 x 20)
  int template_height = 20;  // px
  double min_disparity = 0.0;    // px
  double max_disparity = 128.0;  // px
  int row_tolerance = 1;     // scan-line check: accepted |row offset| of the best match, px
  int row_margin = 2;        // extra rows searched beyond the tolerance to detect a violation
  double min_score = 0.6;    // NCC below this: no match
  // A template whose grey-level standard deviation is below this cannot be matched (flat or
  // saturated area): NCC would be noise.
  double min_template_stddev = 2.0;
  bool subpixel = true;      // parabola fit of the NCC peak
  MatchFeature feature = MatchFeature::kIntensity;  // kRedness needs CV_8UC3
};

struct ScanlineMatch {
  bool valid = false;
  double disparity = 0.0;   // px, x_left - x_right
  double row_offset = 0.0;  // px, y_search - y_template at the best match (sub-pixel)
  double score = 0.0;       // NCC at the integer peak, -1..1
  cv::Point2d template_center;  // px in the template image (centre of the window)
  cv::Point2d match_center;     // px in the search image (sub-pixel)
  // Curvature of the NCC peak along the scan line (-(s[-1] - 2 s0 + s[+1])); sharper = larger.
  double curvature = 0.0;
  std::string reason;  // why not valid ("" when valid)
};

// Matches the template around `center` of the `side` image (left or right) in the other image.
// Both images must have the same size and type (CV_8UC1, CV_8UC3 or CV_32FC1; CV_8UC3 for
// MatchFeature::kRedness); otherwise, or when
// the template or the search strip does not fit, the result is invalid with a reason.
ScanlineMatch match_along_scanline(const cv::Mat& left, const cv::Mat& right, cv::Point2d center,
                                   TemplateSide side, const ScanlineMatchParams& params);

// Offset of the vertex of the parabola through (-1, a), (0, b), (1, c), clamped to [-0.5, 0.5];
// 0 when the three points do not form a maximum.
double parabola_vertex(double a, double b, double c);

// max(0, R - max(G, B)) of a CV_8UC3 BGR image as CV_32FC1.
cv::Mat redness(const cv::Mat& bgr);

}  // namespace furrow::stereo
