// SPDX-License-Identifier: Apache-2.0
#include "vo/camera_fusion.hpp"

#include <algorithm>
#include <cmath>

namespace furrow::vo {
namespace {

double median_of(std::vector<double> v) {
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  const double hi = v[mid];
  if (v.size() % 2 == 1) return hi;
  return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + mid));
}

}  // namespace

DisplacementMeasurement summarize_displacements(const std::vector<Eigen::Vector2d>& displacements,
                                                const FusionParams& params) {
  DisplacementMeasurement m;
  std::vector<double> xs, ys;
  for (const auto& d : displacements) {
    if (!d.allFinite()) continue;
    xs.push_back(d.x());
    ys.push_back(d.y());
  }
  m.count = static_cast<int>(xs.size());
  if (m.count == 0) return m;
  for (int i = 0; i < m.count; ++i) m.mean += Eigen::Vector2d(xs[i], ys[i]);
  m.mean /= m.count;
  m.median = Eigen::Vector2d(median_of(xs), median_of(ys));
  m.value = params.statistic == FlowStatistic::kMean ? m.mean : m.median;
  if (m.count < 2) return m;
  Eigen::Vector2d var = Eigen::Vector2d::Zero();
  for (int i = 0; i < m.count; ++i) {
    const Eigen::Vector2d d = Eigen::Vector2d(xs[i], ys[i]) - m.mean;
    var += d.cwiseProduct(d);
  }
  var /= (m.count - 1);
  if (params.variance == VarianceMode::kOfMean) var /= m.count;
  m.variance = var.cwiseMax(params.min_variance);
  m.valid = true;
  return m;
}

FusedDisplacement fuse(const std::vector<DisplacementMeasurement>& measurements) {
  FusedDisplacement out;
  Eigen::Vector2d info = Eigen::Vector2d::Zero(), weighted = Eigen::Vector2d::Zero();
  for (const auto& m : measurements) {
    if (!m.valid || !m.value.allFinite() || !(m.variance.array() > 0.0).all() ||
        !m.variance.allFinite()) {
      continue;
    }
    const Eigen::Vector2d w = m.variance.cwiseInverse();
    info += w;
    weighted += w.cwiseProduct(m.value);
  }
  if (!(info.array() > 0.0).all()) return out;
  out.variance = info.cwiseInverse();
  out.value = weighted.cwiseProduct(out.variance);
  out.valid = true;
  if (!measurements.empty() && measurements[0].valid) {
    out.weight_first = measurements[0].variance.cwiseInverse().cwiseProduct(out.variance);
  }
  return out;
}

FusedDisplacement fuse(const DisplacementMeasurement& first,
                       const DisplacementMeasurement& second) {
  if (!first.valid || !second.valid)
    return fuse(std::vector<DisplacementMeasurement>{first, second});
  FusedDisplacement out;
  for (int a = 0; a < 2; ++a) {
    const double s1 = first.variance[a], s2 = second.variance[a];
    const double k = s1 / (s1 + s2);  // eq. 4.10 gain
    out.value[a] = first.value[a] + k * (second.value[a] - first.value[a]);
    out.variance[a] = s1 * s2 / (s1 + s2);
    out.weight_first[a] = 1.0 - k;
  }
  out.valid = out.value.allFinite() && out.variance.allFinite();
  if (!out.valid) return FusedDisplacement{};
  return out;
}

}  // namespace furrow::vo
