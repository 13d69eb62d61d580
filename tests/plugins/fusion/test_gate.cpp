// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <random>
#include <vector>

#include "fusion/chi_square.hpp"
#include "fusion/ekf.hpp"
#include "fusion/gate.hpp"
#include "fusion_sim.hpp"

namespace furrow::fusion {
namespace {

GateQuery query_with(double nis, double range_residual = 0.0) {
  GateQuery q;
  q.nis = nis;
  q.innovation = Eigen::Vector2d(range_residual, 0.0);
  return q;
}

TEST(Gate, ChiSquareThresholds) {
  const ChiSquareGate gate(0.95);
  EXPECT_NEAR(gate.threshold(1), 3.841, 5e-4);
  EXPECT_NEAR(gate.threshold(2), 5.991, 5e-4);
  EXPECT_NEAR(gate.threshold(3), 7.815, 5e-4);
  EXPECT_TRUE(gate.accept(query_with(5.99)));
  EXPECT_FALSE(gate.accept(query_with(5.995)));
  EXPECT_FALSE(gate.accept(query_with(std::nan(""))));
  GateQuery one_d = query_with(3.9);
  one_d.dof = 1;
  EXPECT_FALSE(gate.accept(one_d));
  one_d.dof = 3;
  EXPECT_TRUE(gate.accept(one_d));
  EXPECT_NEAR(ChiSquareGate(0.99).threshold(2), 9.210, 5e-4);
}

TEST(Gate, OtherRules) {
  EXPECT_TRUE(NoGate().accept(query_with(1e9)));
  const MahalanobisGate sigma3(3.0);
  EXPECT_TRUE(sigma3.accept(query_with(8.99)));
  EXPECT_FALSE(sigma3.accept(query_with(9.01)));
  const RangeResidualGate range(0.5);
  EXPECT_TRUE(range.accept(query_with(1e9, -0.49)));
  EXPECT_FALSE(range.accept(query_with(0.0, 0.51)));
}

TEST(Gate, FactoryAndNames) {
  GateOptions options;
  for (const char* name : {"none", "chi_square", "mahalanobis", "range"}) {
    ASSERT_TRUE(parse_gate_kind(name, &options.kind));
    EXPECT_EQ(options.validate(), "");
    EXPECT_EQ(make_gate(options)->name(), name);
  }
  EXPECT_FALSE(parse_gate_kind("kalman", &options.kind));
  options.kind = GateKind::kChiSquare;
  options.probability = 1.0;
  EXPECT_NE(options.validate().find("probability"), std::string::npos);
  options.kind = GateKind::kRangeResidual;
  options.max_range_residual = -1.0;
  EXPECT_NE(options.validate().find("max_range_residual"), std::string::npos);
}

struct OutlierRun {
  double rms_position_error = 0.0;
  double max_position_error = 0.0;
  double fraction_within_3_sigma = 0.0;  // steps with position error inside the 3-sigma ellipse
  bool final_within_3_sigma = false;
  int outliers = 0;
  int outliers_rejected = 0;
  std::uint64_t gate_rejections = 0;
};

// The field-test situation of Figure 7.6: 5 % of the range fixes off by 3 m.
OutlierRun run_with_outliers(std::uint64_t seed, std::shared_ptr<const Gate> gate) {
  test::ModelSimulator sim;
  sim.rng.seed(seed);
  std::mt19937_64 outlier_rng(seed * 7 + 1);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  EkfOptions options;
  options.initial_pose = Eigen::Vector3d(6.0, 2.0, 0.5);
  options.initial_covariance = Eigen::Vector3d(0.01, 0.01, 1e-3).asDiagonal();
  sim.truth = options.initial_pose;
  sim.process_noise = options.process_noise;
  Ekf ekf(options, std::move(gate));
  // 3-sigma ellipse in 2-D holds 98.89 % (chi-square(2) at 9 = 1 - exp(-4.5)).
  const double bound = 9.0;
  constexpr int kSteps = 3000;
  double sum_sq = 0.0;
  int within = 0;
  OutlierRun out;
  for (int k = 0; k < kSteps; ++k) {
    // A tilling-like pattern: straight runs with turns.
    const double d_theta = (k % 200) < 150 ? 0.0 : 0.0628;
    ekf.predict(sim.step(0.03, d_theta));
    if (k % 6 == 5) {
      RangeBearingMeasurement m = sim.measure();
      const bool outlier = uniform(outlier_rng) < 0.05;
      if (outlier) {
        m.range += 3.0;
        ++out.outliers;
      }
      const UpdateResult r = ekf.update(m);
      if (outlier && r.status == Status::kRejectedGate) ++out.outliers_rejected;
    }
    const Eigen::Vector2d e = test::pose_error(sim.truth, ekf.state().mean).head<2>();
    const Eigen::Matrix2d p = ekf.state().covariance.topLeftCorner<2, 2>();
    const double d2 = e.dot(p.inverse() * e);
    if (d2 <= bound) ++within;
    if (k == kSteps - 1) out.final_within_3_sigma = d2 <= bound;
    sum_sq += e.squaredNorm();
    out.max_position_error = std::max(out.max_position_error, e.norm());
  }
  out.rms_position_error = std::sqrt(sum_sq / kSteps);
  out.fraction_within_3_sigma = static_cast<double>(within) / kSteps;
  out.gate_rejections = ekf.counters().count(Status::kRejectedGate);
  return out;
}

TEST(Gate, OutliersAreRejectedAndTheEstimateStaysInsideItsBound) {
  // 20 runs of 3000 steps (500 fixes each): single runs are strongly time-correlated, so the
  // 3-sigma figure is judged over all of them (expected 98.9 % for a consistent filter).
  constexpr int kRuns = 20;
  double gated_rms = 0.0, open_rms = 0.0, gated_within = 0.0, open_within = 0.0;
  double gated_max = 0.0, open_max = 0.0, worst_gated_within = 1.0;
  double gated_mean_max = 0.0, open_mean_max = 0.0;  // per-run maximum error, averaged
  int outliers = 0, outliers_rejected = 0, finals_within = 0;
  for (int run = 0; run < kRuns; ++run) {
    const OutlierRun gated = run_with_outliers(1000 + run, std::make_shared<ChiSquareGate>(0.95));
    const OutlierRun open = run_with_outliers(1000 + run, std::make_shared<NoGate>());
    EXPECT_EQ(gated.outliers_rejected, gated.outliers) << "run " << run;
    EXPECT_GE(gated.gate_rejections, static_cast<std::uint64_t>(gated.outliers));
    EXPECT_EQ(open.gate_rejections, 0u);
    EXPECT_GT(open.rms_position_error, 2.0 * gated.rms_position_error) << "run " << run;
    EXPECT_GE(gated.fraction_within_3_sigma, 0.85) << "run " << run;
    outliers += gated.outliers;
    outliers_rejected += gated.outliers_rejected;
    finals_within += gated.final_within_3_sigma;
    gated_rms += gated.rms_position_error / kRuns;
    open_rms += open.rms_position_error / kRuns;
    gated_within += gated.fraction_within_3_sigma / kRuns;
    open_within += open.fraction_within_3_sigma / kRuns;
    gated_mean_max += gated.max_position_error / kRuns;
    open_mean_max += open.max_position_error / kRuns;
    gated_max = std::max(gated_max, gated.max_position_error);
    open_max = std::max(open_max, open.max_position_error);
    worst_gated_within = std::min(worst_gated_within, gated.fraction_within_3_sigma);
  }
  std::printf(
      "[ figures  ] chi-square gate: mean rms %.3f m, mean max %.3f m, worst %.3f m, within 3 "
      "sigma %.4f (worst run %.4f), final within %d/%d, outliers %d rejected %d\n",
      gated_rms, gated_mean_max, gated_max, gated_within, worst_gated_within, finals_within, kRuns,
      outliers, outliers_rejected);
  std::printf(
      "[ figures  ] no gate: mean rms %.3f m, mean max %.3f m, worst %.3f m, within 3 "
      "sigma %.4f\n",
      open_rms, open_mean_max, open_max, open_within);
  ASSERT_GT(outliers, 200);
  EXPECT_GE(gated_within, 0.96);
  EXPECT_GE(finals_within, kRuns - 2);
  EXPECT_GT(open_rms, 3.0 * gated_rms);
  EXPECT_GT(open_mean_max, 3.0 * gated_mean_max);
  EXPECT_LT(open_within, 0.85);
}

TEST(Gate, SwappingTheGateChangesTheRule) {
  EkfOptions options;
  options.initial_pose = Eigen::Vector3d(6.0, 0.0, 0.0);
  options.initial_covariance = Eigen::Vector3d(0.01, 0.01, 0.01).asDiagonal();
  RangeBearingMeasurement m;
  m.range = 6.6;  // 0.6 m off: NIS ~ 30
  m.bearing = 0.0;
  m.covariance = Eigen::Vector2d(0.0025, 1e-4).asDiagonal();
  Ekf ekf(options);
  EXPECT_EQ(ekf.update(m).status, Status::kRejectedGate);
  ekf.set_gate(std::make_shared<RangeResidualGate>(1.0));
  EXPECT_EQ(ekf.update(m).status, Status::kOk);
  ekf.set_gate(std::make_shared<MahalanobisGate>(2.0));
  m.range = 9.0;
  EXPECT_EQ(ekf.update(m).status, Status::kRejectedGate);
  EXPECT_EQ(ekf.counters().count(Status::kRejectedGate), 2u);
}

}  // namespace
}  // namespace furrow::fusion
