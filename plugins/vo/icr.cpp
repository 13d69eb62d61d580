// SPDX-License-Identifier: Apache-2.0
#include "vo/icr.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

namespace furrow::vo {
namespace {

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

double median(std::vector<double>& v) {
  if (v.empty()) return 0.0;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  const double hi = v[mid];
  if (v.size() % 2 == 1) return hi;
  const double lo = *std::max_element(v.begin(), v.begin() + mid);
  return 0.5 * (lo + hi);
}

// Median of f(v) for a monotonically increasing f, evaluating f only at the middle element(s):
// order statistics commute with a monotone map (v is reordered).
template <class F>
double median_of(std::vector<double>& v, F f) {
  if (v.empty()) return 0.0;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  const double hi = f(v[mid]);
  if (v.size() % 2 == 1) return hi;
  const double lo = f(*std::max_element(v.begin(), v.begin() + mid));
  return 0.5 * (lo + hi);
}

// tan(theta / 2) of a pair as the ratio num / den (den >= 0), with den = 0 mapped to +-infinity
// (0 when num is 0 too) so that the order is that of theta = 2 atan2(num, den).
double half_tan(double num, double den) {
  if (den > 0.0) return num / den;
  return num > 0.0 ? HUGE_VAL : num < 0.0 ? -HUGE_VAL : 0.0;
}

// Calls f(i, j) for every pair i < j of n items when there are at most max_pairs of them,
// otherwise for max_pairs pairs drawn by a std::mt19937 seeded with `seed` (i != j; order as
// drawn). Deterministic either way.
template <class F>
void for_each_pair(std::size_t n, int max_pairs, std::uint32_t seed, F f) {
  const double all_pairs = 0.5 * static_cast<double>(n) * (n > 0 ? n - 1 : 0);
  if (all_pairs <= max_pairs) {
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = i + 1; j < n; ++j) f(i, j);
    }
    return;
  }
  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, n - 1);
  for (int k = 0; k < max_pairs; ++k) {
    const std::size_t i = pick(rng), j = pick(rng);
    if (i != j) f(i, j);
  }
}

struct Bisector {
  Eigen::Vector2d mid;
  Eigen::Vector2d dir;  // unit, +90 degrees from the flow: points at the ICR of a CCW rotation
  double chord;
  Eigen::Vector2d from;
};

}  // namespace

IcrEstimate estimate_icr(const std::vector<Eigen::Vector2d>& from,
                         const std::vector<Eigen::Vector2d>& to, const IcrParams& params) {
  if (from.size() != to.size()) throw std::invalid_argument("estimate_icr: size mismatch");
  IcrEstimate out;

  std::vector<std::size_t> finite;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < from.size(); ++i) {
    if (from[i].allFinite() && to[i].allFinite()) {
      finite.push_back(i);
      centroid += from[i];
    }
  }
  if (finite.empty()) return out;
  centroid /= static_cast<double>(finite.size());
  double spread = 0.0;
  for (std::size_t i : finite) spread += (from[i] - centroid).squaredNorm();
  spread = std::sqrt(spread / finite.size());

  // Scale compensation: from -> centroid + scale (from - centroid). Pairs closer than the
  // separation floor are noise-dominated and skipped; the same seeded subset rule as below.
  std::vector<Eigen::Vector2d> scaled;
  const std::vector<Eigen::Vector2d>* src = &from;
  if (params.compensate_scale && finite.size() >= 2) {
    std::vector<double> ratios;
    const double min_d2 = std::pow(params.min_separation * spread, 2);
    auto add = [&](std::size_t i, std::size_t j) {
      const double d2 = (from[i] - from[j]).squaredNorm();
      if (d2 > min_d2 && d2 > 0.0) ratios.push_back((to[i] - to[j]).squaredNorm() / d2);
    };
    const double m = static_cast<double>(finite.size());
    ratios.reserve(static_cast<std::size_t>(std::min(0.5 * m * (m - 1), 1.0 * params.max_pairs)));
    for_each_pair(finite.size(), params.max_pairs, params.seed ^ 0x5ca1eu,
                  [&](std::size_t a, std::size_t c) { add(finite[a], finite[c]); });
    // Median of squared ratios, then the root (monotone): no sqrt per pair.
    const double s = ratios.empty() ? 1.0 : std::sqrt(median(ratios));
    if (std::isfinite(s) && s > 0.0) {
      out.scale = s;
      out.scale_centre = centroid;
      scaled = from;
      for (std::size_t i : finite) scaled[i] = centroid + s * (from[i] - centroid);
      src = &scaled;
    }
  }
  const std::vector<Eigen::Vector2d>& p = *src;

  std::vector<Bisector> b;
  for (std::size_t i : finite) {
    const Eigen::Vector2d d = to[i] - p[i];
    const double len = d.norm();
    if (len <= params.min_flow_fraction * std::max(spread, 1e-300) || len == 0.0) continue;
    b.push_back({0.5 * (p[i] + to[i]), Eigen::Vector2d(-d.y(), d.x()) / len, len, p[i]});
  }
  out.vectors = static_cast<int>(b.size());
  out.valid = true;

  std::vector<double> thetas;
  std::vector<double> cx, cy;
  {
    const double n_b = static_cast<double>(b.size());
    const std::size_t expected = static_cast<std::size_t>(
        std::min(0.5 * n_b * std::max(n_b - 1.0, 0.0), static_cast<double>(params.max_pairs)));
    thetas.reserve(2 * expected);
    if (params.want_centre) {
      cx.reserve(expected);
      cy.reserve(expected);
    }
  }
  const double min_sep = params.min_separation * spread;
  auto use_pair = [&](const Bisector& p, const Bisector& q) {
    const double x = cross(p.dir, q.dir);  // sin of the crossing angle
    bool any = false;
    // tan(theta/2) = (chord/2) / s with s = y/x the signed distance from the midpoint to the ICR.
    const double y_pq = cross(q.mid - p.mid, q.dir);  // distance of p.mid from bisector q
    // Stored as tan(theta/2); the median is taken there and mapped once (2 atan is monotone).
    if (std::fabs(y_pq) >= min_sep) {
      thetas.push_back(half_tan(p.chord * x * (y_pq > 0 ? 1.0 : -1.0), 2.0 * std::fabs(y_pq)));
      any = true;
    }
    const double y_qp = cross(p.mid - q.mid, p.dir);  // distance of q.mid from bisector p
    if (std::fabs(y_qp) >= min_sep) {
      thetas.push_back(half_tan(-q.chord * x * (y_qp > 0 ? 1.0 : -1.0), 2.0 * std::fabs(y_qp)));
      any = true;
    }
    if (params.want_centre && any && std::fabs(x) >= params.min_crossing_sin) {
      const Eigen::Vector2d c = p.mid + (y_pq / x) * p.dir;
      if (c.allFinite()) {
        cx.push_back(c.x());
        cy.push_back(c.y());
      }
    }
    out.pairs += any;
  };

  for_each_pair(b.size(), params.max_pairs, params.seed,
                [&](std::size_t i, std::size_t j) { use_pair(b[i], b[j]); });

  out.dtheta = median_of(thetas, [](double t) { return 2.0 * std::atan(t); });
  const double c = std::cos(out.dtheta), s = std::sin(out.dtheta);
  std::vector<double> tx, ty;
  tx.reserve(finite.size());
  ty.reserve(finite.size());
  for (std::size_t i : finite) {
    tx.push_back(to[i].x() - (c * p[i].x() - s * p[i].y()));
    ty.push_back(to[i].y() - (s * p[i].x() + c * p[i].y()));
  }
  out.translation = Eigen::Vector2d(median(tx), median(ty));

  out.cloud.reserve(cx.size());
  for (std::size_t i = 0; i < cx.size(); ++i) out.cloud.emplace_back(cx[i], cy[i]);
  if (std::fabs(out.dtheta) >= params.min_rotation_for_centre && !cx.empty()) {
    out.centre = Eigen::Vector2d(median(cx), median(cy));
    out.centre_valid = out.centre.allFinite();
  }
  if (out.centre_valid) {
    std::vector<double> per_vector;
    for (const Bisector& v : b) {
      const double r = (v.from - out.centre).norm();
      if (r <= 0.0) continue;
      // Sign: CCW when the ICR lies on the +90 degree side of the flow.
      const double side = (out.centre - v.mid).dot(v.dir) >= 0.0 ? 1.0 : -1.0;
      per_vector.push_back(side * v.chord / r);
    }
    out.dtheta_thesis = median(per_vector);
  }
  return out;
}

LateralHeading heading_from_lateral_gradient(const std::vector<Eigen::Vector2d>& from,
                                             const std::vector<Eigen::Vector2d>& to,
                                             double min_spread) {
  LateralHeading out;
  const std::size_t n = std::min(from.size(), to.size());
  std::vector<unsigned char> use(n, 0);
  for (std::size_t i = 0; i < n; ++i) use[i] = (from[i].allFinite() && to[i].allFinite()) ? 1 : 0;
  Eigen::Vector3d coef = Eigen::Vector3d::Zero();  // to_y = a from_x + b from_y + c
  std::vector<double> residual, all(n, 0.0);
  for (int round = 0; round < 3; ++round) {
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    double sx = 0.0, sxx = 0.0;
    int m = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!use[i]) continue;
      const Eigen::Vector3d r(from[i].x(), from[i].y(), 1.0);
      ata += r * r.transpose();
      atb += r * to[i].y();
      sx += from[i].x();
      sxx += from[i].x() * from[i].x();
      ++m;
    }
    if (m < 4) return out;
    const double var_x = sxx / m - (sx / m) * (sx / m);
    if (!(var_x > min_spread * min_spread)) return out;
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
    if (ldlt.info() != Eigen::Success) return out;
    coef = ldlt.solve(atb);
    if (!coef.allFinite()) return out;
    out.used = m;
    if (round == 2) break;
    // Re-select: within 3 robust sigmas (1.4826 MAD) of the plane.
    residual.clear();
    for (std::size_t i = 0; i < n; ++i) {
      if (!(from[i].allFinite() && to[i].allFinite())) continue;
      all[i] = std::abs(to[i].y() - coef.x() * from[i].x() - coef.y() * from[i].y() - coef.z());
      if (use[i]) residual.push_back(all[i]);
    }
    std::nth_element(residual.begin(), residual.begin() + residual.size() / 2, residual.end());
    const double sigma = std::max(1.4826 * residual[residual.size() / 2], 1e-12);
    for (std::size_t i = 0; i < n; ++i) {
      use[i] = (from[i].allFinite() && to[i].allFinite() && all[i] <= 3.0 * sigma) ? 1 : 0;
    }
  }
  // a = s sin(dtheta), b = s cos(dtheta) with s any common scale (height change): atan2 drops it.
  out.dtheta = std::atan2(coef.x(), coef.y());
  out.translation_y = coef.z();
  out.valid = std::isfinite(out.dtheta) && coef.y() > 0.0;
  return out;
}

}  // namespace furrow::vo
