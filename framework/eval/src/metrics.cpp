// SPDX-License-Identifier: Apache-2.0
#include "furrow/eval/metrics.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace furrow::eval {
namespace {

constexpr double kRadToDeg = 57.295779513082320876798;

// Below this mean squared spread (m^2) the positions carry no rotation information.
constexpr double kMinSpreadM2 = 1e-12;

double seconds_between(std::int64_t a_ns, std::int64_t b_ns) {
  return static_cast<double>(b_ns - a_ns) * 1e-9;
}

StampedPose2 interpolate(const StampedPose2& a, const StampedPose2& b, std::int64_t t_ns) {
  const double alpha = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  StampedPose2 p;
  p.t_ns = t_ns;
  p.x = a.x + alpha * (b.x - a.x);
  p.y = a.y + alpha * (b.y - a.y);
  p.z = a.z + alpha * (b.z - a.z);
  const Eigen::Quaterniond qa(a.qw, a.qx, a.qy, a.qz);
  const Eigen::Quaterniond qb(b.qw, b.qx, b.qy, b.qz);
  const Eigen::Quaterniond q = qa.slerp(alpha, qb);  // shortest arc
  p.qx = q.x();
  p.qy = q.y();
  p.qz = q.z();
  p.qw = q.w();
  // Yaw on the circle along the shortest arc; equals the slerp's yaw for planar rotations.
  p.yaw = wrap_angle(a.yaw + alpha * wrap_angle(b.yaw - a.yaw));
  return p;
}

double median_of_sorted(const std::vector<double>& s) {
  if (s.empty()) return 0.0;
  const std::size_t n = s.size();
  return n % 2 == 1 ? s[n / 2] : 0.5 * (s[n / 2 - 1] + s[n / 2]);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Se2

Se2 Se2::inverse() const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return {-(c * x + s * y), -(-s * x + c * y), wrap_angle(-yaw)};
}

Se2 Se2::operator*(const Se2& b_T_c) const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return {x + c * b_T_c.x - s * b_T_c.y, y + s * b_T_c.x + c * b_T_c.y,
          wrap_angle(yaw + b_T_c.yaw)};
}

StampedPose2 Se2::apply(const StampedPose2& pose) const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  StampedPose2 out = pose;
  out.x = x + c * pose.x - s * pose.y;
  out.y = y + s * pose.x + c * pose.y;
  out.yaw = wrap_angle(pose.yaw + yaw);
  // Rotating about world z keeps roll and pitch: q' = q_z(yaw) * q.
  const Eigen::Quaterniond rz(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  const Eigen::Quaterniond q = rz * Eigen::Quaterniond(pose.qw, pose.qx, pose.qy, pose.qz);
  out.qx = q.x();
  out.qy = q.y();
  out.qz = q.z();
  out.qw = q.w();
  return out;
}

// ---------------------------------------------------------------------------------------------
// Association

Association associate(const Trajectory& est, const Trajectory& gt,
                      const AssociationOptions& options) {
  Association a;
  a.est_count = est.size();
  if (gt.empty()) {
    a.unmatched_outside = est.size();
    return a;
  }
  const auto tol_ns = static_cast<std::int64_t>(std::llround(options.tolerance_s * 1e9));
  double max_gap_s = options.max_gap_s;
  if (max_gap_s <= 0.0) {
    std::vector<double> periods;
    periods.reserve(gt.size());
    for (std::size_t k = 1; k < gt.size(); ++k) {
      periods.push_back(seconds_between(gt[k - 1].t_ns, gt[k].t_ns));
    }
    std::sort(periods.begin(), periods.end());
    max_gap_s = 5.0 * median_of_sorted(periods);
  }
  a.max_gap_s = max_gap_s;
  const auto max_gap_ns = static_cast<std::int64_t>(std::llround(max_gap_s * 1e9));

  std::size_t k = 0;  // first gt index with t >= est time (advances monotonically)
  for (const StampedPose2& e : est) {
    while (k < gt.size() && gt[k].t_ns < e.t_ns) ++k;
    AssociatedPair pair;
    pair.est = e;
    bool matched = false;
    if (k < gt.size() && gt[k].t_ns == e.t_ns) {
      pair.gt = gt[k];
      matched = true;
    } else if (k > 0 && k < gt.size() && gt[k].t_ns - gt[k - 1].t_ns <= max_gap_ns) {
      pair.gt = interpolate(gt[k - 1], gt[k], e.t_ns);
      pair.gt_interpolated = true;
      matched = true;
    } else {
      // Nearest sample within tolerance (the ends of the ground truth, or the edges of a gap).
      const StampedPose2* nearest = nullptr;
      std::int64_t best = 0;
      if (k < gt.size()) {
        nearest = &gt[k];
        best = gt[k].t_ns - e.t_ns;
      }
      if (k > 0 && (nearest == nullptr || e.t_ns - gt[k - 1].t_ns < best)) {
        nearest = &gt[k - 1];
        best = e.t_ns - gt[k - 1].t_ns;
      }
      if (nearest != nullptr && best <= tol_ns) {
        pair.gt = *nearest;
        pair.gt.t_ns = e.t_ns;
        matched = true;
      } else if (k == 0 || k == gt.size()) {
        ++a.unmatched_outside;
      } else {
        ++a.unmatched_gap;
      }
    }
    if (!matched) continue;
    if (!a.pairs.empty()) {
      const StampedPose2& prev = a.pairs.back().gt;
      pair.gt_distance_m =
          a.pairs.back().gt_distance_m + std::hypot(pair.gt.x - prev.x, pair.gt.y - prev.y);
    }
    a.pairs.push_back(pair);
  }
  return a;
}

// ---------------------------------------------------------------------------------------------
// Alignment

const char* to_string(AlignMode mode) { return mode == AlignMode::kSe2 ? "se2" : "none"; }

bool parse_align_mode(const std::string& text, AlignMode* mode) {
  if (text == "se2") {
    *mode = AlignMode::kSe2;
  } else if (text == "none") {
    *mode = AlignMode::kNone;
  } else {
    return false;
  }
  return true;
}

const char* to_string(AlignmentBasis basis) {
  switch (basis) {
    case AlignmentBasis::kIdentity:
      return "identity";
    case AlignmentBasis::kPositions:
      return "positions";
    case AlignmentBasis::kHeadings:
      return "headings";
  }
  return "?";
}

Alignment align_se2(const std::vector<AssociatedPair>& pairs) {
  Alignment result;
  if (pairs.empty()) return result;
  const double n = static_cast<double>(pairs.size());
  double pmx = 0, pmy = 0, qmx = 0, qmy = 0;
  for (const AssociatedPair& p : pairs) {
    pmx += p.est.x;
    pmy += p.est.y;
    qmx += p.gt.x;
    qmy += p.gt.y;
  }
  pmx /= n;
  pmy /= n;
  qmx /= n;
  qmy /= n;
  // Cross-covariance terms of the centred sets: the optimal rotation maximises
  // sum q'.(R p') = cos(th) * dot + sin(th) * cross.
  double dot = 0, cross = 0, spread_p = 0, spread_q = 0;
  for (const AssociatedPair& p : pairs) {
    const double px = p.est.x - pmx, py = p.est.y - pmy;
    const double qx = p.gt.x - qmx, qy = p.gt.y - qmy;
    dot += px * qx + py * qy;
    cross += px * qy - py * qx;
    spread_p += px * px + py * py;
    spread_q += qx * qx + qy * qy;
  }
  double yaw = 0.0;
  const double scale = std::sqrt(spread_p * spread_q);
  if (spread_p / n > kMinSpreadM2 && spread_q / n > kMinSpreadM2 &&
      std::hypot(dot, cross) > 1e-9 * scale) {
    yaw = std::atan2(cross, dot);
    result.basis = AlignmentBasis::kPositions;
  } else {
    // All estimate (or ground truth) positions coincide, e.g. a vehicle standing still:
    // positions fix only the translation; take the rotation from the headings.
    double s = 0, c = 0;
    for (const AssociatedPair& p : pairs) {
      const double d = wrap_angle(p.gt.yaw - p.est.yaw);
      s += std::sin(d);
      c += std::cos(d);
    }
    yaw = (s == 0.0 && c == 0.0) ? 0.0 : std::atan2(s, c);
    result.basis = AlignmentBasis::kHeadings;
  }
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  result.gt_T_est = {qmx - (cy * pmx - sy * pmy), qmy - (sy * pmx + cy * pmy), wrap_angle(yaw)};
  return result;
}

// ---------------------------------------------------------------------------------------------
// Statistics

ErrorStats compute_stats(std::vector<double> values) {
  ErrorStats s;
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  const double n = static_cast<double>(values.size());
  s.count = values.size();
  double sum = 0, sum_sq = 0;
  for (double v : values) {
    sum += v;
    sum_sq += v * v;
  }
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  double var = 0;
  for (double v : values) var += (v - s.mean) * (v - s.mean);
  s.stddev = std::sqrt(var / n);
  s.median = median_of_sorted(values);
  s.min = values.front();
  s.max = values.back();
  return s;
}

PairErrors pair_errors(const std::vector<AssociatedPair>& pairs, const Se2& gt_T_est) {
  PairErrors e;
  e.position_m.reserve(pairs.size());
  e.heading_rad.reserve(pairs.size());
  for (const AssociatedPair& p : pairs) {
    const StampedPose2 a = gt_T_est.apply(p.est);
    e.position_m.push_back(std::hypot(a.x - p.gt.x, a.y - p.gt.y));
    e.heading_rad.push_back(wrap_angle(a.yaw - p.gt.yaw));
  }
  return e;
}

ErrorCdf compute_cdf(std::vector<double> errors) {
  ErrorCdf cdf;
  std::sort(errors.begin(), errors.end());
  const double n = static_cast<double>(errors.size());
  cdf.fractions.resize(errors.size());
  for (std::size_t k = 0; k < errors.size(); ++k) {
    cdf.fractions[k] = static_cast<double>(k + 1) / n;
  }
  cdf.errors = std::move(errors);
  return cdf;
}

double ErrorCdf::quantile(double p) const {
  if (errors.empty()) return 0.0;
  const double n = static_cast<double>(errors.size());
  // Smallest k with (k + 1) / n >= p; the small slack absorbs p * n rounding (0.7 * 10).
  const double k = std::ceil(p * n - 1e-9) - 1.0;
  const auto idx = static_cast<std::size_t>(std::clamp(k, 0.0, n - 1.0));
  return errors[idx];
}

double ErrorCdf::fraction_below(double e) const {
  const auto it = std::upper_bound(errors.begin(), errors.end(), e);
  return errors.empty()
             ? 0.0
             : static_cast<double>(it - errors.begin()) / static_cast<double>(errors.size());
}

// ---------------------------------------------------------------------------------------------
// Relative error

RelativeError relative_error(const std::vector<AssociatedPair>& pairs,
                             const SegmentOptions& options) {
  RelativeError out;
  const std::size_t step = std::max<std::size_t>(options.step, 1);
  double sum_t_all = 0, sum_r_all = 0;
  for (double length : options.lengths_m) {
    SegmentError seg;
    seg.length_m = length;
    std::vector<double> t_pct;
    std::vector<double> r_deg_m;
    if (length > 0.0) {
      std::size_t j = 0;
      for (std::size_t i = 0; i < pairs.size(); i += step) {
        const double target = pairs[i].gt_distance_m + length;
        j = std::max(j, i + 1);
        // First pair at least `length` further along (tiny slack for rounded sums).
        while (j < pairs.size() && pairs[j].gt_distance_m < target - 1e-9) ++j;
        if (j >= pairs.size()) break;
        const Se2 gt_rel = Se2::of(pairs[i].gt).inverse() * Se2::of(pairs[j].gt);
        const Se2 est_rel = Se2::of(pairs[i].est).inverse() * Se2::of(pairs[j].est);
        const Se2 e = gt_rel.inverse() * est_rel;
        t_pct.push_back(100.0 * std::hypot(e.x, e.y) / length);
        r_deg_m.push_back(std::fabs(e.yaw) * kRadToDeg / length);
      }
    }
    if (!t_pct.empty()) {
      const ErrorStats ts = compute_stats(t_pct);
      const ErrorStats rs = compute_stats(r_deg_m);
      seg.count = ts.count;
      seg.translation_percent_mean = ts.mean;
      seg.translation_percent_rmse = ts.rmse;
      seg.translation_percent_median = ts.median;
      seg.translation_percent_max = ts.max;
      seg.rotation_deg_per_m_mean = rs.mean;
      seg.rotation_deg_per_m_max = rs.max;
      out.count += seg.count;
      sum_t_all += std::accumulate(t_pct.begin(), t_pct.end(), 0.0);
      sum_r_all += std::accumulate(r_deg_m.begin(), r_deg_m.end(), 0.0);
    }
    out.per_length.push_back(seg);
  }
  if (out.count > 0) {
    out.translation_percent_mean = sum_t_all / static_cast<double>(out.count);
    out.rotation_deg_per_m_mean = sum_r_all / static_cast<double>(out.count);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Heading increments

HeadingIncrementError heading_increment_error(const std::vector<AssociatedPair>& pairs,
                                              double interval_s) {
  HeadingIncrementError out;
  out.interval_s = interval_s;
  if (!(interval_s > 0.0) || pairs.size() < 2) return out;
  const auto interval_ns = static_cast<std::int64_t>(std::llround(interval_s * 1e9));
  const auto limit_ns = static_cast<std::int64_t>(std::llround(1.5 * interval_s * 1e9));
  double sum2 = 0.0, sum = 0.0;
  std::size_t j = 1;
  for (std::size_t i = 0; i + 1 < pairs.size(); ++i) {
    const std::int64_t t0 = pairs[i].est.t_ns;
    j = std::max(j, i + 1);
    while (j < pairs.size() && pairs[j].est.t_ns - t0 < interval_ns) ++j;
    if (j >= pairs.size()) break;
    if (pairs[j].est.t_ns - t0 > limit_ns) continue;
    const double d_est = wrap_angle(pairs[j].est.yaw - pairs[i].est.yaw);
    const double d_gt = wrap_angle(pairs[j].gt.yaw - pairs[i].gt.yaw);
    const double e = wrap_angle(d_est - d_gt);
    sum2 += e * e;
    sum += e;
    out.max_abs_rad = std::max(out.max_abs_rad, std::fabs(e));
    ++out.count;
  }
  if (out.count > 0) {
    out.rms_rad = std::sqrt(sum2 / static_cast<double>(out.count));
    out.mean_rad = sum / static_cast<double>(out.count);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Final position and along-path errors

TurnError turn_error(const std::vector<AssociatedPair>& pairs) {
  TurnError out;
  for (std::size_t i = 1; i < pairs.size(); ++i) {
    out.gt_turn_rad += wrap_angle(pairs[i].gt.yaw - pairs[i - 1].gt.yaw);
    out.est_turn_rad += wrap_angle(pairs[i].est.yaw - pairs[i - 1].est.yaw);
  }
  out.error_rad = out.est_turn_rad - out.gt_turn_rad;
  out.percent = std::fabs(out.gt_turn_rad) >= kMinTurnForPercentRad
                    ? 100.0 * out.error_rad / std::fabs(out.gt_turn_rad)
                    : std::numeric_limits<double>::quiet_NaN();
  return out;
}

FinalError final_error(const std::vector<AssociatedPair>& pairs, const Se2& gt_T_est) {
  FinalError f;
  if (pairs.empty()) return f;
  const AssociatedPair& last = pairs.back();
  const StampedPose2 a = gt_T_est.apply(last.est);
  f.error_m = std::hypot(a.x - last.gt.x, a.y - last.gt.y);
  f.distance_m = last.gt_distance_m;
  f.percent_of_distance = f.distance_m > 0.0 ? 100.0 * f.error_m / f.distance_m : 0.0;
  f.heading_error_rad = wrap_angle(a.yaw - last.gt.yaw);
  return f;
}

std::vector<PathErrorSample> error_along_path(const std::vector<AssociatedPair>& pairs,
                                              const Se2& gt_T_est) {
  std::vector<PathErrorSample> out;
  out.reserve(pairs.size());
  for (const AssociatedPair& p : pairs) {
    const StampedPose2 a = gt_T_est.apply(p.est);
    PathErrorSample s;
    s.t_s = seconds_between(pairs.front().est.t_ns, p.est.t_ns);
    s.distance_m = p.gt_distance_m;
    s.gt_x = p.gt.x;
    s.gt_y = p.gt.y;
    s.est_x = p.est.x;
    s.est_y = p.est.y;
    s.est_aligned_x = a.x;
    s.est_aligned_y = a.y;
    s.error_unaligned_m = std::hypot(p.est.x - p.gt.x, p.est.y - p.gt.y);
    s.error_aligned_m = std::hypot(a.x - p.gt.x, a.y - p.gt.y);
    s.heading_error_unaligned_rad = wrap_angle(p.est.yaw - p.gt.yaw);
    s.heading_error_aligned_rad = wrap_angle(a.yaw - p.gt.yaw);
    out.push_back(s);
  }
  return out;
}

}  // namespace furrow::eval
