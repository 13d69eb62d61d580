// SPDX-License-Identifier: Apache-2.0
#pragma once
// Measurement validation gates (thesis 6.0.4, eq. 6.10).
//
// A gate sees the innovation v = z - h(q-) of one range-bearing measurement, its covariance
// S = H P- H^T + R (eq. 6.9) and the normalized innovation squared NIS = v^T S^-1 v (eq. 6.10), and
// says whether the EKF may use the measurement. Gates are immutable after construction, so one
// instance may be shared (std::shared_ptr<const Gate>) by several filters and threads.
//
// Swap the rule by handing another gate to Ekf::set_gate() or by choosing GateOptions::kind:
//   none         every measurement passes (the thesis's "without gating" run, Figure 7.6)
//   chi_square   NIS <= chi-square quantile(probability, dof)          (the thesis rule)
//   mahalanobis  sqrt(NIS) <= max_mahalanobis_distance (a sigma count)
//   range        |range residual| <= max_range_residual (m), ignores the bearing
// A custom rule derives from Gate.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <string_view>

namespace furrow::fusion {

// What the gate judges. Components are ordered as the measurement: [range (m), bearing (rad)].
struct GateQuery {
  Eigen::Vector2d innovation = Eigen::Vector2d::Zero();
  Eigen::Matrix2d innovation_covariance = Eigen::Matrix2d::Identity();
  double nis = 0.0;  // eq. 6.10
  int dof = 2;       // measurement dimension
};

class Gate {
 public:
  virtual ~Gate() = default;
  // True if the measurement may update the filter. Must not allocate; thread-safe (const).
  virtual bool accept(const GateQuery& query) const = 0;
  // Stable short name for logs and diagnostics ("none", "chi_square", ...).
  virtual std::string_view name() const = 0;
};

class NoGate final : public Gate {
 public:
  bool accept(const GateQuery& query) const override;
  std::string_view name() const override { return "none"; }
};

// NIS <= chi-square quantile. Quantiles for dof 1..3 are computed once in the constructor.
class ChiSquareGate final : public Gate {
 public:
  static constexpr int kMaxDof = 3;
  // Precondition: 0 < probability < 1.
  explicit ChiSquareGate(double probability);
  bool accept(const GateQuery& query) const override;
  std::string_view name() const override { return "chi_square"; }
  double probability() const { return probability_; }
  // Threshold for dof 1..kMaxDof.
  double threshold(int dof) const { return thresholds_[dof - 1]; }

 private:
  double probability_;
  double thresholds_[kMaxDof];
};

// sqrt(NIS) <= max_distance: a fixed "number of sigmas" independent of the dimension.
class MahalanobisGate final : public Gate {
 public:
  // Precondition: max_distance > 0.
  explicit MahalanobisGate(double max_distance);
  bool accept(const GateQuery& query) const override;
  std::string_view name() const override { return "mahalanobis"; }

 private:
  double max_distance_;
};

// |range innovation| <= max_residual metres, whatever the predicted uncertainty.
class RangeResidualGate final : public Gate {
 public:
  // Precondition: max_residual > 0.
  explicit RangeResidualGate(double max_residual);
  bool accept(const GateQuery& query) const override;
  std::string_view name() const override { return "range"; }

 private:
  double max_residual_;
};

enum class GateKind { kNone, kChiSquare, kMahalanobis, kRangeResidual };

// Parameters of the built-in gates, as a node would read them from YAML.
struct GateOptions {
  GateKind kind = GateKind::kChiSquare;
  double probability = 0.95;              // chi_square: 5.991 for 2 dof
  double max_mahalanobis_distance = 3.0;  // mahalanobis: sigmas
  double max_range_residual = 1.0;        // range: m
  // Empty when valid, otherwise every problem, one per line.
  std::string validate() const;
};

// Precondition: options.validate().empty().
std::shared_ptr<const Gate> make_gate(const GateOptions& options);

// "none", "chi_square", "mahalanobis", "range_residual" (or "range", the gate's name()); false if
// the name is unknown.
bool parse_gate_kind(std::string_view name, GateKind* kind);

}  // namespace furrow::fusion
