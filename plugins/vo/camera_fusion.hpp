// SPDX-License-Identifier: Apache-2.0
#pragma once
// Inverse-variance (static Kalman) fusion of two cameras' displacement measurements
// (thesis 4.4.4, eq. 4.10; statistics of each flow field: 4.4.5 step 4).
#include <Eigen/Core>
#include <vector>

namespace furrow::vo {

enum class FlowStatistic { kMean, kMedian };
enum class VarianceMode {
  kSample,  // variance of the flow vectors themselves (the thesis's per-frame uncertainty)
  kOfMean,  // sample variance / n: the uncertainty of the mean
};

// One camera's displacement estimate with per-axis variance (body frame, m and m^2).
struct DisplacementMeasurement {
  Eigen::Vector2d value = Eigen::Vector2d::Zero();
  Eigen::Vector2d variance = Eigen::Vector2d::Constant(0.0);
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  Eigen::Vector2d median = Eigen::Vector2d::Zero();
  int count = 0;
  bool valid = false;  // false: no vectors (value 0); a fusion ignores it
};

struct FusionParams {
  FlowStatistic statistic = FlowStatistic::kMedian;  // robust against residual outliers
  VarianceMode variance = VarianceMode::kSample;
  double min_variance = 1e-12;  // m^2: floor so a perfect field cannot claim infinite weight
};

// Mean, median and per-axis variance of a flow field's displacement vectors. With fewer than two
// vectors there is no spread to measure: the result is invalid (value = the vector, if any).
DisplacementMeasurement summarize_displacements(const std::vector<Eigen::Vector2d>& displacements,
                                                const FusionParams& params = {});

struct FusedDisplacement {
  Eigen::Vector2d value = Eigen::Vector2d::Zero();
  Eigen::Vector2d variance = Eigen::Vector2d::Zero();
  Eigen::Vector2d weight_first = Eigen::Vector2d::Zero();  // per-axis weight of the first input
  bool valid = false;
};

// Eq. 4.10 per axis: q = q1 + s1^2 / (s1^2 + s2^2) (q2 - q1), variance s1^2 s2^2 / (s1^2 + s2^2).
// An invalid input is ignored (the other passes through); both invalid gives zero, invalid.
FusedDisplacement fuse(const DisplacementMeasurement& first, const DisplacementMeasurement& second);
// The same for any number of cameras (inverse-variance weighted mean).
FusedDisplacement fuse(const std::vector<DisplacementMeasurement>& measurements);

}  // namespace furrow::vo
