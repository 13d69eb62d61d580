// SPDX-License-Identifier: Apache-2.0
#include "vo/rigid_motion.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

namespace furrow::vo {
namespace {

Eigen::Matrix2d rot(double a) {
  Eigen::Matrix2d r;
  r << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  return r;
}

bool finite(const Eigen::Vector2d& v) { return std::isfinite(v.x()) && std::isfinite(v.y()); }

void finish(RigidMotion2D& m, const std::vector<Eigen::Vector2d>& from,
            const std::vector<Eigen::Vector2d>& to, const std::vector<unsigned char>* mask,
            double min_rotation) {
  const Eigen::Matrix2d r = rot(m.angle);
  double sq = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < from.size(); ++i) {
    if ((mask && !(*mask)[i]) || !finite(from[i]) || !finite(to[i])) continue;
    sq += (to[i] - (r * from[i] + m.translation)).squaredNorm();
    ++n;
  }
  m.inliers = n;
  m.rms_residual = n > 0 ? std::sqrt(sq / n) : 0.0;
  m.inlier_ratio = from.empty() ? 0.0 : static_cast<double>(n) / from.size();
  m.centre_valid = std::fabs(m.angle) > min_rotation;
  m.centre = m.centre_valid ? rotation_centre(m.angle, m.translation) : Eigen::Vector2d::Zero();
}

}  // namespace

Eigen::Vector2d rotation_centre(double angle, const Eigen::Vector2d& translation) {
  const Eigen::Matrix2d a = Eigen::Matrix2d::Identity() - rot(angle);
  return a.inverse() * translation;  // det = 2 (1 - cos angle) > 0 for angle != 0
}

RigidMotion2D fit_rigid_least_squares(const std::vector<Eigen::Vector2d>& from,
                                      const std::vector<Eigen::Vector2d>& to,
                                      const std::vector<unsigned char>* mask) {
  if (from.size() != to.size()) throw std::invalid_argument("fit_rigid: size mismatch");
  RigidMotion2D m;
  Eigen::Vector2d mf = Eigen::Vector2d::Zero(), mt = Eigen::Vector2d::Zero();
  int n = 0;
  for (std::size_t i = 0; i < from.size(); ++i) {
    if ((mask && !(*mask)[i]) || !finite(from[i]) || !finite(to[i])) continue;
    mf += from[i];
    mt += to[i];
    ++n;
  }
  if (n == 0) return m;
  mf /= n;
  mt /= n;
  double s_cross = 0.0, s_dot = 0.0;
  for (std::size_t i = 0; i < from.size(); ++i) {
    if ((mask && !(*mask)[i]) || !finite(from[i]) || !finite(to[i])) continue;
    const Eigen::Vector2d a = from[i] - mf, b = to[i] - mt;
    s_cross += a.x() * b.y() - a.y() * b.x();
    s_dot += a.dot(b);
  }
  // Procrustes in 2-D: the optimal angle maximises sum(dot) for rotated points.
  m.angle = (n >= 2 && (s_cross != 0.0 || s_dot != 0.0)) ? std::atan2(s_cross, s_dot) : 0.0;
  m.translation = mt - rot(m.angle) * mf;
  m.valid = n >= 2;
  finish(m, from, to, mask, 1e-6);
  m.inlier_mask.assign(from.size(), 0);
  for (std::size_t i = 0; i < from.size(); ++i) {
    m.inlier_mask[i] = (!mask || (*mask)[i]) && finite(from[i]) && finite(to[i]);
  }
  return m;
}

RigidMotion2D fit_rigid_motion(const std::vector<Eigen::Vector2d>& from,
                               const std::vector<Eigen::Vector2d>& to,
                               const RigidFitParams& params) {
  if (from.size() != to.size()) throw std::invalid_argument("fit_rigid: size mismatch");
  std::vector<int> usable;
  for (std::size_t i = 0; i < from.size(); ++i) {
    if (finite(from[i]) && finite(to[i])) usable.push_back(static_cast<int>(i));
  }
  RigidMotion2D best;
  best.inlier_mask.assign(from.size(), 0);
  if (usable.empty()) return best;
  if (usable.size() < 2) {
    best.translation = to[usable[0]] - from[usable[0]];
    best.inlier_mask[usable[0]] = 1;
    best.inliers = 1;
    best.inlier_ratio = 1.0 / from.size();
    return best;  // one point fixes translation only: not a valid rigid fit
  }

  std::mt19937 rng(params.seed);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(usable.size()) - 1);
  std::vector<double> r2(usable.size());
  // Squared residuals of the usable points to (angle, t), into r2; returns their median.
  auto residuals = [&](double angle, const Eigen::Vector2d& t) {
    const Eigen::Matrix2d r = rot(angle);
    for (std::size_t k = 0; k < usable.size(); ++k) {
      const int i = usable[k];
      r2[k] = (to[i] - (r * from[i] + t)).squaredNorm();
    }
    std::vector<double> sorted = r2;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    return sorted[sorted.size() / 2];
  };
  // The robust threshold for a fit whose median squared residual is med2.
  auto robust_threshold2 = [&](double med2) {
    const double sigma = std::sqrt(med2) / 1.1774;
    const double thr = std::max(params.robust_k * sigma, params.min_inlier_threshold);
    return thr * thr;
  };
  double thr2 = params.inlier_threshold * params.inlier_threshold;
  int best_count = -1;
  double best_med = std::numeric_limits<double>::infinity();
  double best_angle = 0.0;
  Eigen::Vector2d best_t = Eigen::Vector2d::Zero();
  int needed = params.max_iterations;
  for (int it = 0; it < needed && it < params.max_iterations; ++it) {
    const int a = usable[pick(rng)];
    int b = usable[pick(rng)];
    for (int retry = 0; b == a && retry < 8; ++retry) b = usable[pick(rng)];
    const Eigen::Vector2d df = from[b] - from[a], dt = to[b] - to[a];
    if (df.squaredNorm() < 1e-18 || dt.squaredNorm() < 1e-18) continue;
    const double angle = std::atan2(df.x() * dt.y() - df.y() * dt.x(), df.dot(dt));
    const Eigen::Matrix2d r = rot(angle);
    const Eigen::Vector2d t = 0.5 * (to[a] + to[b]) - r * (0.5 * (from[a] + from[b]));
    int count = 0;
    bool better = false;
    if (params.robust_threshold) {
      const double med = residuals(angle, t);
      if (med < best_med) {
        best_med = med;
        const double th2 = robust_threshold2(med);
        for (double v : r2) count += v <= th2;
        better = true;
      }
    } else {
      for (int i : usable) count += (to[i] - (r * from[i] + t)).squaredNorm() <= thr2;
      better = count > best_count;
    }
    if (better) {
      best_count = count;
      best_angle = angle;
      best_t = t;
      const double w = static_cast<double>(count) / usable.size();
      const double p_fail = 1.0 - w * w;
      if (p_fail <= 1e-12) break;
      needed = static_cast<int>(std::ceil(std::log(1.0 - params.confidence) / std::log(p_fail)));
    }
  }
  if (best_count < 2) {
    best = fit_rigid_least_squares(from, to);
    best.valid = best.inliers >= 2;
    return best;
  }

  std::vector<unsigned char> mask(from.size(), 0);
  auto select = [&](double angle, const Eigen::Vector2d& t) {
    if (params.robust_threshold) thr2 = robust_threshold2(residuals(angle, t));
    const Eigen::Matrix2d r = rot(angle);
    int count = 0;
    for (int i : usable) {
      mask[i] = (to[i] - (r * from[i] + t)).squaredNorm() <= thr2;
      count += mask[i];
    }
    return count;
  };
  select(best_angle, best_t);
  RigidMotion2D fit = fit_rigid_least_squares(from, to, &mask);
  for (int round = 1; round < params.refine_iterations; ++round) {
    const std::vector<unsigned char> previous = mask;
    const double previous_thr2 = thr2;
    if (select(fit.angle, fit.translation) < 2) {
      mask = previous;
      thr2 = previous_thr2;
      break;
    }
    if (mask == previous) break;
    fit = fit_rigid_least_squares(from, to, &mask);
  }
  finish(fit, from, to, &mask, params.min_rotation_for_centre);
  fit.threshold = std::sqrt(thr2);
  fit.inlier_mask = mask;
  fit.valid = fit.inliers >= 2;
  return fit;
}

}  // namespace furrow::vo
