// SPDX-License-Identifier: Apache-2.0
#include "stereo/scanline_matcher.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace furrow::stereo {

double parabola_vertex(double a, double b, double c) {
  const double denom = a - 2.0 * b + c;
  if (!(denom < 0.0) || !std::isfinite(denom)) return 0.0;  // not a maximum (or flat)
  const double v = 0.5 * (a - c) / denom;
  return std::isfinite(v) ? std::clamp(v, -0.5, 0.5) : 0.0;
}

cv::Mat redness(const cv::Mat& bgr) {
  cv::Mat out(bgr.size(), CV_32FC1);
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3b* in = bgr.ptr<cv::Vec3b>(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      const int v = static_cast<int>(in[x][2]) - std::max(in[x][0], in[x][1]);
      o[x] = static_cast<float>(std::max(v, 0));
    }
  }
  return out;
}

ScanlineMatch match_along_scanline(const cv::Mat& left, const cv::Mat& right, cv::Point2d center,
                                   TemplateSide side, const ScanlineMatchParams& p) {
  ScanlineMatch m;
  m.template_center = center;
  if (left.empty() || right.empty()) {
    m.reason = "empty image";
    return m;
  }
  if (left.size() != right.size() || left.type() != right.type()) {
    m.reason = "left and right images differ in size or type";
    return m;
  }
  const int type = left.type();
  if (type != CV_8UC1 && type != CV_8UC3 && type != CV_32FC1) {
    m.reason = "unsupported image type";
    return m;
  }
  if (p.feature == MatchFeature::kRedness && type != CV_8UC3) {
    m.reason = "redness matching needs BGR images";
    return m;
  }
  if (!std::isfinite(center.x) || !std::isfinite(center.y)) {
    m.reason = "template centre is not finite";
    return m;
  }
  const int tw = p.template_width, th = p.template_height;
  if (tw < 3 || th < 1 || !(p.max_disparity >= p.min_disparity) || p.row_tolerance < 0 ||
      p.row_margin < 0) {
    m.reason = "bad matcher parameters";
    return m;
  }
  const cv::Mat& tpl_img = side == TemplateSide::kRight ? right : left;
  const cv::Mat& search_img = side == TemplateSide::kRight ? left : right;
  // Window [x0, x0 + tw) x [y0, y0 + th); its centre is x0 + (tw - 1) / 2.
  const int x0 = static_cast<int>(std::lround(center.x - (tw - 1) / 2.0));
  const int y0 = static_cast<int>(std::lround(center.y - (th - 1) / 2.0));
  const cv::Rect tpl_rect(x0, y0, tw, th);
  const cv::Rect bounds(0, 0, left.cols, left.rows);
  if ((tpl_rect & bounds) != tpl_rect) {
    m.reason = "template does not fit in the image";
    return m;
  }
  const cv::Mat tpl = p.feature == MatchFeature::kRedness ? redness(tpl_img(tpl_rect)) : tpl_img(tpl_rect);
  m.template_center = cv::Point2d(x0 + (tw - 1) / 2.0, y0 + (th - 1) / 2.0);
  {
    cv::Scalar mean, stddev;
    cv::meanStdDev(tpl, mean, stddev);
    double sd = 0;
    for (int c = 0; c < tpl.channels(); ++c) sd = std::max(sd, stddev[c]);
    if (sd < p.min_template_stddev) {
      m.reason = "template has no texture";
      return m;
    }
  }
  // Candidate window origins in the search image: x0 + sign * d for integer d in the interval.
  const int sign = side == TemplateSide::kRight ? 1 : -1;
  const int d_lo = static_cast<int>(std::ceil(p.min_disparity));
  const int d_hi = static_cast<int>(std::floor(p.max_disparity));
  int sx_lo = sign > 0 ? x0 + d_lo : x0 - d_hi;
  int sx_hi = sign > 0 ? x0 + d_hi : x0 - d_lo;
  sx_lo = std::max(sx_lo, 0);
  sx_hi = std::min(sx_hi, left.cols - tw);
  const int rows = p.row_tolerance + p.row_margin;
  const int sy_lo = std::max(y0 - rows, 0);
  const int sy_hi = std::min(y0 + rows, left.rows - th);
  if (sx_hi < sx_lo || sy_hi < sy_lo || y0 < sy_lo || y0 > sy_hi) {
    m.reason = "disparity interval leaves the image";
    return m;
  }
  const cv::Rect strip(sx_lo, sy_lo, sx_hi - sx_lo + tw, sy_hi - sy_lo + th);
  cv::Mat ncc;
  const cv::Mat search =
      p.feature == MatchFeature::kRedness ? redness(search_img(strip)) : search_img(strip);
  cv::matchTemplate(search, tpl, ncc, cv::TM_CCOEFF_NORMED);
  // A constant search window gives 0/0; OpenCV returns values outside [-1, 1] or NaN there.
  cv::patchNaNs(ncc, -1.0);
  double best = -2.0;
  cv::Point bi(-1, -1);
  for (int y = 0; y < ncc.rows; ++y) {
    const float* r = ncc.ptr<float>(y);
    for (int x = 0; x < ncc.cols; ++x) {
      const float v = std::isfinite(r[x]) && r[x] <= 1.0001f ? r[x] : -1.f;
      if (v > best) {
        best = v;
        bi = cv::Point(x, y);
      }
    }
  }
  if (bi.x < 0) {
    m.reason = "no correlation";
    return m;
  }
  m.score = best;
  const auto at = [&](int y, int x) {
    const float v = ncc.at<float>(y, x);
    return std::isfinite(v) && v <= 1.0001f ? static_cast<double>(v) : -1.0;
  };
  double dx = 0.0, dy = 0.0;
  if (bi.x > 0 && bi.x + 1 < ncc.cols) {
    const double a = at(bi.y, bi.x - 1), c = at(bi.y, bi.x + 1);
    m.curvature = -(a - 2.0 * best + c);
    if (p.subpixel) dx = parabola_vertex(a, best, c);
  }
  if (p.subpixel && bi.y > 0 && bi.y + 1 < ncc.rows) {
    dy = parabola_vertex(at(bi.y - 1, bi.x), best, at(bi.y + 1, bi.x));
  }
  const double match_x0 = sx_lo + bi.x + dx;  // window origin in the search image
  const int row = sy_lo + bi.y;
  m.row_offset = row - y0 + dy;
  m.match_center = cv::Point2d(match_x0 + (tw - 1) / 2.0, row + dy + (th - 1) / 2.0);
  m.disparity = sign * (match_x0 - x0);
  if (best < p.min_score) {
    m.reason = "best NCC below min_score";
    return m;
  }
  if (std::abs(row - y0) > p.row_tolerance) {
    m.reason = "scan-line check failed (best match " + std::to_string(row - y0) + " rows off)";
    return m;
  }
  // The integer peak on the border of the disparity interval is a truncated search, not a peak.
  if ((bi.x == 0 && sx_lo > (sign > 0 ? x0 + d_lo : x0 - d_hi)) ||
      (bi.x == ncc.cols - 1 && sx_hi < (sign > 0 ? x0 + d_hi : x0 - d_lo))) {
    m.reason = "best match on the image border";
    return m;
  }
  if (!std::isfinite(m.disparity) || m.disparity < p.min_disparity - 0.5 ||
      m.disparity > p.max_disparity + 0.5) {
    m.reason = "disparity outside the search interval";
    return m;
  }
  m.valid = true;
  return m;
}

}  // namespace furrow::stereo
