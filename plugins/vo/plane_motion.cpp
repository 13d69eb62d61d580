// SPDX-License-Identifier: Apache-2.0
#include "vo/plane_motion.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <stdexcept>

namespace furrow::vo {

cv::Vec3d ground_normal_for_tilt(double tilt) {
  return {0.0, std::cos(tilt), std::sin(tilt)};
}

cv::Vec3d forward_for_tilt(double tilt) { return {0.0, -std::sin(tilt), std::cos(tilt)}; }

double twist_angle(const cv::Matx33d& r, const cv::Vec3d& axis) {
  // Quaternion of R (w, v); its twist about a is 2 atan2(v . a, w).
  const double tr = r(0, 0) + r(1, 1) + r(2, 2);
  double w, x, y, z;
  if (tr > 0.0) {
    const double s = 2.0 * std::sqrt(tr + 1.0);
    w = 0.25 * s;
    x = (r(2, 1) - r(1, 2)) / s;
    y = (r(0, 2) - r(2, 0)) / s;
    z = (r(1, 0) - r(0, 1)) / s;
  } else if (r(0, 0) > r(1, 1) && r(0, 0) > r(2, 2)) {
    const double s = 2.0 * std::sqrt(1.0 + r(0, 0) - r(1, 1) - r(2, 2));
    w = (r(2, 1) - r(1, 2)) / s;
    x = 0.25 * s;
    y = (r(0, 1) + r(1, 0)) / s;
    z = (r(0, 2) + r(2, 0)) / s;
  } else if (r(1, 1) > r(2, 2)) {
    const double s = 2.0 * std::sqrt(1.0 + r(1, 1) - r(0, 0) - r(2, 2));
    w = (r(0, 2) - r(2, 0)) / s;
    x = (r(0, 1) + r(1, 0)) / s;
    y = 0.25 * s;
    z = (r(1, 2) + r(2, 1)) / s;
  } else {
    const double s = 2.0 * std::sqrt(1.0 + r(2, 2) - r(0, 0) - r(1, 1));
    w = (r(1, 0) - r(0, 1)) / s;
    x = (r(0, 2) + r(2, 0)) / s;
    y = (r(1, 2) + r(2, 1)) / s;
    z = 0.25 * s;
  }
  const double along = x * axis[0] + y * axis[1] + z * axis[2];
  double a = 2.0 * std::atan2(along, w);
  if (a > M_PI) a -= 2.0 * M_PI;
  if (a < -M_PI) a += 2.0 * M_PI;
  return a;
}

bool decompose_with_normal(const cv::Matx33d& h, const cv::Vec3d& normal, cv::Matx33d& rotation,
                           cv::Vec3d& translation) {
  const cv::Vec3d n = normal / cv::norm(normal);
  // An orthonormal basis (a, b) of the plane with a x b = n.
  const cv::Vec3d helper = std::fabs(n[0]) < 0.9 ? cv::Vec3d(1, 0, 0) : cv::Vec3d(0, 1, 0);
  cv::Vec3d a = helper - helper.dot(n) * n;
  a /= cv::norm(a);
  const cv::Vec3d b = n.cross(a);
  const cv::Vec3d ha = h * a, hb = h * b;
  double s = 0.5 * (cv::norm(ha) + cv::norm(hb));
  if (!(s > 1e-12) || !std::isfinite(s)) return false;
  // The sign: the points stay in front of the camera, so H n . R n > 0 needs H ~ +(R + t n^T)
  // for a small motion; a negative determinant means the overall sign is flipped.
  if (cv::determinant(h) < 0.0) s = -s;
  const cv::Vec3d ra = ha / s, rb = hb / s;
  const cv::Vec3d rn = ra.cross(rb);
  // R [a b n] ~ [ra rb rn]: the nearest rotation by SVD.
  const cv::Matx33d basis(a[0], b[0], n[0], a[1], b[1], n[1], a[2], b[2], n[2]);
  const cv::Matx33d image(ra[0], rb[0], rn[0], ra[1], rb[1], rn[1], ra[2], rb[2], rn[2]);
  const cv::Matx33d m = image * basis.t();
  cv::Matx33d u, vt;
  cv::Matx31d w;
  cv::SVD::compute(m, w, u, vt);
  cv::Matx33d r = u * vt;
  if (cv::determinant(r) < 0.0) {
    const cv::Matx33d flip(1, 0, 0, 0, 1, 0, 0, 0, -1);
    r = u * flip * vt;
  }
  rotation = r;
  translation = (h * n) * (1.0 / s) - r * n;
  for (int i = 0; i < 9; ++i) {
    if (!std::isfinite(rotation.val[i])) return false;
  }
  return std::isfinite(translation[0]) && std::isfinite(translation[1]) &&
         std::isfinite(translation[2]);
}

PlaneMotion estimate_plane_motion(const std::vector<cv::Point2f>& prev,
                                  const std::vector<cv::Point2f>& cur, const cv::Matx33d& k,
                                  const cv::Vec3d& normal, const cv::Vec3d& forward,
                                  const PlaneMotionParams& params) {
  if (prev.size() != cur.size()) throw std::invalid_argument("estimate_plane_motion: size mismatch");
  PlaneMotion out;
  if (static_cast<int>(prev.size()) < std::max(params.min_points, 4)) return out;
  std::vector<unsigned char> mask;
  const int method = params.robust == HomographyRobust::kLmeds ? cv::LMEDS : cv::RANSAC;
  cv::Mat h;
  try {
    h = cv::findHomography(prev, cur, method, params.ransac_threshold, mask, params.max_iterations,
                           params.confidence);
  } catch (const cv::Exception&) {
    return out;
  }
  if (h.empty()) return out;
  out.homography = cv::Matx33d(h);
  int inliers = 0;
  double sq = 0.0;
  for (std::size_t i = 0; i < prev.size(); ++i) {
    if (!mask.empty() && !mask[i]) continue;
    const cv::Vec3d p = out.homography * cv::Vec3d(prev[i].x, prev[i].y, 1.0);
    if (!(std::fabs(p[2]) > 1e-12)) continue;
    sq += std::pow(p[0] / p[2] - cur[i].x, 2) + std::pow(p[1] / p[2] - cur[i].y, 2);
    ++inliers;
  }
  out.inliers = inliers;
  out.inlier_ratio = static_cast<double>(inliers) / static_cast<double>(prev.size());
  out.rms_px = inliers > 0 ? std::sqrt(sq / inliers) : 0.0;
  if (inliers < std::max(params.min_points, 4)) return out;

  const cv::Matx33d hn = k.inv() * out.homography * k;
  cv::Vec3d n = normal / cv::norm(normal);
  if (!decompose_with_normal(hn, n, out.rotation, out.translation)) return out;
  // Rotation angle of R (all axes) and the height change along the normal.
  const double angle =
      std::acos(std::clamp(0.5 * (cv::trace(out.rotation) - 1.0), -1.0, 1.0));
  out.height_ratio = 1.0 + (out.rotation * n).dot(out.translation);
  if (!(angle <= params.max_rotation) ||
      !(std::fabs(out.height_ratio - 1.0) <= params.max_height_change)) {
    return out;
  }
  out.dtheta = twist_angle(out.rotation, n);
  // Camera centre of the current frame in the previous camera frame: -R^T t (units of d_prev),
  // on the ground axes (forward projected onto the plane, left = up x forward).
  const cv::Vec3d c = -(out.rotation.t() * out.translation);
  cv::Vec3d f = forward - forward.dot(n) * n;
  if (!(cv::norm(f) > 1e-9)) return out;
  f /= cv::norm(f);
  const cv::Vec3d left = (-n).cross(f);
  out.ground = Eigen::Vector2d(c.dot(f), c.dot(left));
  out.valid = std::isfinite(out.dtheta) && std::isfinite(out.ground.x()) &&
              std::isfinite(out.ground.y()) && std::isfinite(out.height_ratio);
  return out;
}

}  // namespace furrow::vo
