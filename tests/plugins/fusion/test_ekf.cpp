// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <cstring>
#include <random>

#include "fusion/chi_square.hpp"
#include "fusion/ekf.hpp"
#include "fusion_sim.hpp"

namespace furrow::fusion {
namespace {

constexpr double kPi = 3.14159265358979323846;

bool same_bits(const EkfState& a, const EkfState& b) {
  return a.initialized == b.initialized &&
         std::memcmp(a.mean.data(), b.mean.data(), sizeof(double) * 3) == 0 &&
         std::memcmp(a.covariance.data(), b.covariance.data(), sizeof(double) * 9) == 0;
}

RangeBearingMeasurement fix(double range, double bearing, double sigma_r = 0.05,
                            double sigma_b = 0.005) {
  RangeBearingMeasurement m;
  m.range = range;
  m.bearing = bearing;
  m.covariance = Eigen::Vector2d(sigma_r * sigma_r, sigma_b * sigma_b).asDiagonal();
  return m;
}

TEST(WrapAngle, HalfOpenInterval) {
  EXPECT_DOUBLE_EQ(wrap_angle(kPi), kPi);
  EXPECT_DOUBLE_EQ(wrap_angle(-kPi), kPi);
  EXPECT_NEAR(wrap_angle(3.0 * kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(-3.0 * kPi + 1e-3), -kPi + 1e-3, 1e-12);
  EXPECT_NEAR(wrap_angle(2.0 * kPi + 0.25), 0.25, 1e-12);
  EXPECT_DOUBLE_EQ(wrap_angle(0.0), 0.0);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> any(-50.0, 50.0);
  for (int i = 0; i < 1000; ++i) {
    const double a = any(rng);
    const double w = wrap_angle(a);
    EXPECT_GT(w, -kPi);
    EXPECT_LE(w, kPi);
    EXPECT_NEAR(std::remainder(a - w, 2.0 * kPi), 0.0, 1e-12);
  }
}

// Central differences; the angle output is differenced through wrap_angle.
template <typename F>
Eigen::MatrixXd numeric_jacobian(F f, const Eigen::VectorXd& x, int rows, int angle_row) {
  constexpr double kStep = 1e-6;
  Eigen::MatrixXd j(rows, x.size());
  for (int c = 0; c < x.size(); ++c) {
    Eigen::VectorXd plus = x, minus = x;
    plus(c) += kStep;
    minus(c) -= kStep;
    Eigen::VectorXd d = f(plus) - f(minus);
    if (angle_row >= 0) d(angle_row) = wrap_angle(d(angle_row));
    j.col(c) = d / (2.0 * kStep);
  }
  return j;
}

TEST(EkfJacobians, MatchCentralDifferencesAtRandomStates) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> pos(-20.0, 20.0);
  std::uniform_real_distribution<double> ang(-kPi, kPi);
  std::uniform_real_distribution<double> step(-0.5, 0.5);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d q(pos(rng), pos(rng), ang(rng));
    const double d_distance = step(rng);
    const double d_theta = 0.2 * step(rng);
    StationPose station;
    if (trial % 2 == 1) station = StationPose{0.3 * pos(rng), 0.3 * pos(rng), ang(rng)};
    if (std::hypot(q(0) - station.x, q(1) - station.y) < 0.5) continue;

    // eq. 6.2
    const Eigen::MatrixXd a_num = numeric_jacobian(
        [&](const Eigen::VectorXd& s) -> Eigen::VectorXd {
          return process_model(s, d_distance, d_theta);
        },
        q, 3, 2);
    EXPECT_LT((process_jacobian_state(q, d_distance) - a_num).cwiseAbs().maxCoeff(), 1e-6);

    // eq. 6.3
    const Eigen::MatrixXd b_num = numeric_jacobian(
        [&](const Eigen::VectorXd& u) -> Eigen::VectorXd { return process_model(q, u(0), u(1)); },
        Eigen::Vector2d(d_distance, d_theta), 3, 2);
    EXPECT_LT((process_jacobian_input(q) - b_num).cwiseAbs().maxCoeff(), 1e-6);

    // eq. 6.6
    const Eigen::MatrixXd h_num = numeric_jacobian(
        [&](const Eigen::VectorXd& s) -> Eigen::VectorXd { return measurement_model(s, station); },
        q, 2, 1);
    EXPECT_LT((measurement_jacobian(q, station) - h_num).cwiseAbs().maxCoeff(), 1e-6)
        << "trial " << trial;
  }
}

TEST(EkfModel, ThesisEquations) {
  const Eigen::Vector3d q(1.0, 2.0, 0.5);
  const Eigen::Vector3d f = process_model(q, 0.3, 0.1);  // eq. 6.1
  EXPECT_DOUBLE_EQ(f(0), 1.0 + 0.3 * std::cos(0.5));
  EXPECT_DOUBLE_EQ(f(1), 2.0 + 0.3 * std::sin(0.5));
  EXPECT_DOUBLE_EQ(f(2), 0.6);
  ProcessNoise k{0.2, 0.03, 0.004};
  const Eigen::Matrix3d noise = process_noise(q, -0.3, -0.1, k);  // eq. 6.8
  EXPECT_DOUBLE_EQ(noise(0, 0), 0.2 * std::fabs(0.3 * std::cos(0.5)));
  EXPECT_DOUBLE_EQ(noise(1, 1), 0.2 * std::fabs(0.3 * std::sin(0.5)));
  EXPECT_DOUBLE_EQ(noise(2, 2), 0.03 * 0.3 + 0.004 * 0.1);
  EXPECT_EQ(noise(0, 1), 0.0);
  const Eigen::Vector2d h = measurement_model(Eigen::Vector3d(3.0, 4.0, 1.0), StationPose{});
  EXPECT_DOUBLE_EQ(h(0), 5.0);  // eq. 6.4
  EXPECT_DOUBLE_EQ(h(1), std::atan2(4.0, 3.0));
  const Eigen::Vector2d hs =
      measurement_model(Eigen::Vector3d(3.0, 4.0, 1.0), StationPose{1.0, 1.0, 0.5});
  EXPECT_DOUBLE_EQ(hs(0), std::hypot(2.0, 3.0));
  EXPECT_DOUBLE_EQ(hs(1), std::atan2(3.0, 2.0) - 0.5);
}

TEST(Ekf, PredictIsEquation611) {
  EkfOptions options;
  Ekf ekf(options);
  OdometryIncrement u;
  u.d_distance = 0.2;
  u.d_theta = 0.05;
  u.covariance << 1e-4, 1e-6, 1e-6, 4e-6;
  const EkfState before = ekf.state();
  ASSERT_EQ(ekf.predict(u), Status::kOk);
  const Eigen::Matrix3d a = process_jacobian_state(before.mean, u.d_distance);
  const Matrix32d b = process_jacobian_input(before.mean);
  const Eigen::Matrix3d expected =
      a * before.covariance * a.transpose() + b * u.covariance * b.transpose() +
      process_noise(before.mean, u.d_distance, u.d_theta, options.process_noise);
  EXPECT_LT((ekf.state().covariance - expected).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(ekf.state().mean, process_model(before.mean, u.d_distance, u.d_theta));
}

TEST(Ekf, JosephUpdateEqualsEquation614) {
  EkfOptions options;
  options.initial_pose = Eigen::Vector3d(4.0, 3.0, 0.2);
  options.initial_covariance << 0.04, 0.01, 0.002, 0.01, 0.09, -0.001, 0.002, -0.001, 0.01;
  Ekf ekf(options, std::make_shared<NoGate>());
  const RangeBearingMeasurement m = fix(5.2, 0.62);
  const EkfState prior = ekf.state();
  const UpdateResult r = ekf.update(m);
  ASSERT_EQ(r.status, Status::kOk);
  const Matrix23d h = measurement_jacobian(prior.mean, m.station);
  const Eigen::Matrix2d s = h * prior.covariance * h.transpose() + m.covariance;  // eq. 6.9
  const Matrix32d k = prior.covariance * h.transpose() * s.inverse();             // eq. 6.12
  const Eigen::Vector2d hq = measurement_model(prior.mean, m.station);
  const Eigen::Vector2d v(m.range - hq(0), wrap_angle(m.bearing - hq(1)));
  EXPECT_LT((ekf.state().mean - (prior.mean + k * v)).cwiseAbs().maxCoeff(), 1e-12);  // 6.13
  const Eigen::Matrix3d p_614 = prior.covariance - k * s * k.transpose();             // 6.14
  EXPECT_LT((ekf.state().covariance - p_614).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(r.nis, v.dot(s.inverse() * v), 1e-12);  // eq. 6.10
  EXPECT_LT((r.innovation_covariance - s).cwiseAbs().maxCoeff(), 1e-14);
}

struct MonteCarloFigures {
  double mean_nees = 0.0;
  double mean_nis = 0.0;
  double nees_steps_in_band = 0.0;  // fraction of time steps whose run-average is in the band
  double nis_steps_in_band = 0.0;   // same for the NIS of the fix steps
};

// runs x steps on data drawn from the exact model; fix every 2nd step.
MonteCarloFigures monte_carlo(int runs, int steps) {
  const double p = 0.95;
  const double nees_lo = chi_square_quantile(0.5 * (1 - p), 3 * runs) / runs;
  const double nees_hi = chi_square_quantile(0.5 * (1 + p), 3 * runs) / runs;
  const double nis_lo = chi_square_quantile(0.5 * (1 - p), 2 * runs) / runs;
  const double nis_hi = chi_square_quantile(0.5 * (1 + p), 2 * runs) / runs;
  std::vector<double> nees_per_step(steps, 0.0);
  std::vector<double> nis_per_step(steps, 0.0);
  double nis_sum = 0.0;
  int nis_count = 0;
  std::mt19937_64 seed_rng(20110601);
  for (int run = 0; run < runs; ++run) {
    test::ModelSimulator sim;
    sim.rng.seed(seed_rng());
    EkfOptions options;
    options.initial_pose = Eigen::Vector3d(5.0, 3.0, 0.3);
    options.initial_covariance =
        Eigen::Vector3d(0.05 * 0.05, 0.05 * 0.05, 0.02 * 0.02).asDiagonal();
    sim.process_noise = options.process_noise;
    sim.truth = options.initial_pose + test::sample_gaussian3(sim.rng, options.initial_covariance);
    Ekf ekf(options, std::make_shared<NoGate>());
    for (int k = 0; k < steps; ++k) {
      const double d_theta = 0.03 * std::sin(0.05 * k + run);
      EXPECT_EQ(ekf.predict(sim.step(0.1, d_theta)), Status::kOk);
      if (k % 2 == 1) {
        const UpdateResult r = ekf.update(sim.measure());
        EXPECT_EQ(r.status, Status::kOk);
        nis_sum += r.nis;
        ++nis_count;
        nis_per_step[k] += r.nis / runs;
      }
      nees_per_step[k] += test::nees(sim.truth, ekf.state()) / runs;
    }
  }
  MonteCarloFigures figures;
  int in_band = 0;
  for (double v : nees_per_step) {
    figures.mean_nees += v / steps;
    if (v >= nees_lo && v <= nees_hi) ++in_band;
  }
  figures.nees_steps_in_band = static_cast<double>(in_band) / steps;
  int nis_in_band = 0;
  for (int k = 1; k < steps; k += 2) {
    if (nis_per_step[k] >= nis_lo && nis_per_step[k] <= nis_hi) ++nis_in_band;
  }
  figures.nis_steps_in_band = static_cast<double>(nis_in_band) / (steps / 2);
  figures.mean_nis = nis_sum / nis_count;
  return figures;
}

TEST(EkfConsistency, MonteCarloNeesAndNisInChiSquareBands) {
  constexpr int kRuns = 200;
  constexpr int kSteps = 100;
  const MonteCarloFigures f = monte_carlo(kRuns, kSteps);
  // Band of an average over kRuns runs (two-sided 95 %), the usual Monte Carlo test.
  const double nees_lo = chi_square_quantile(0.025, 3 * kRuns) / kRuns;
  const double nees_hi = chi_square_quantile(0.975, 3 * kRuns) / kRuns;
  const double nis_lo = chi_square_quantile(0.025, 2 * kRuns) / kRuns;
  const double nis_hi = chi_square_quantile(0.975, 2 * kRuns) / kRuns;
  // Band of the pooled mean if all fixes were independent (much tighter), for the report.
  const int fixes = kRuns * kSteps / 2;
  const double pooled_lo = chi_square_quantile(0.025, 2 * fixes) / fixes;
  const double pooled_hi = chi_square_quantile(0.975, 2 * fixes) / fixes;
  std::printf("[ figures  ] mean NEES %.4f (band [%.3f, %.3f]), steps in band %.3f\n", f.mean_nees,
              nees_lo, nees_hi, f.nees_steps_in_band);
  std::printf(
      "[ figures  ] mean NIS %.4f (band [%.3f, %.3f]; pooled %d fixes [%.4f, %.4f]), "
      "fix steps in band %.3f\n",
      f.mean_nis, nis_lo, nis_hi, fixes, pooled_lo, pooled_hi, f.nis_steps_in_band);
  EXPECT_GT(f.mean_nees, nees_lo);
  EXPECT_LT(f.mean_nees, nees_hi);
  EXPECT_GE(f.nees_steps_in_band, 0.85);
  EXPECT_GT(f.mean_nis, nis_lo);
  EXPECT_LT(f.mean_nis, nis_hi);
  EXPECT_GE(f.nis_steps_in_band, 0.85);
}

TEST(Ekf, CovarianceStaysSymmetricPositiveDefiniteOverLongRuns) {
  test::ModelSimulator sim;
  sim.rng.seed(99);
  EkfOptions options;
  options.initial_pose = Eigen::Vector3d(8.0, 2.0, 1.0);
  sim.truth = options.initial_pose;
  sim.process_noise = options.process_noise;
  Ekf ekf(options);
  double min_eig = 1e300;
  for (int k = 0; k < 200000; ++k) {
    // Drive circles around the station so the geometry sweeps every bearing; very precise fixes
    // (1 mm, 0.1 mrad) every step stress the update's conditioning.
    const OdometryIncrement u = sim.step(0.05, 0.006);
    ASSERT_EQ(ekf.predict(u), Status::kOk);
    RangeBearingMeasurement m = sim.measure();
    if (k % 3 == 0) {
      m.covariance = Eigen::Vector2d(1e-6, 1e-8).asDiagonal();
      m.range = measurement_model(sim.truth, m.station)(0);
      m.bearing = measurement_model(sim.truth, m.station)(1);
    }
    ekf.update(m);
    const Eigen::Matrix3d& p = ekf.state().covariance;
    ASSERT_TRUE(test::is_spd(p)) << "step " << k;
    if (k % 1000 == 0) {
      min_eig =
          std::min(min_eig, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(p).eigenvalues()(0));
    }
  }
  EXPECT_GT(min_eig, 0.0);
  EXPECT_TRUE(ekf.state().mean.allFinite());
}

TEST(Ekf, InvalidInputIsCountedAndLeavesTheStateUnchanged) {
  EkfOptions options;
  options.initial_pose = Eigen::Vector3d(5.0, 5.0, 0.0);
  Ekf ekf(options);
  ekf.predict(OdometryIncrement{0.1, 0.01, Eigen::Matrix2d::Zero()});
  const EkfState before = ekf.state();

  RangeBearingMeasurement m = fix(7.1, 0.78);
  m.range = std::nan("");
  EXPECT_EQ(ekf.update(m).status, Status::kRejectedNonFinite);
  m = fix(7.1, 0.78);
  m.covariance(0, 1) = std::nan("");
  m.covariance(1, 0) = std::nan("");
  EXPECT_EQ(ekf.update(m).status, Status::kRejectedNonFinite);
  m = fix(7.1, 0.78);
  m.station.x = INFINITY;
  EXPECT_EQ(ekf.update(m).status, Status::kRejectedNonFinite);
  m = fix(7.1, 0.78);
  m.covariance(0, 0) = -0.01;  // negative variance
  EXPECT_EQ(ekf.update(m).status, Status::kRejectedBadCovariance);
  m = fix(7.1, 0.78);
  m.covariance << 1e-2, 5e-2, 5e-2, 1e-2;  // positive diagonal, indefinite
  EXPECT_EQ(ekf.update(m).status, Status::kRejectedBadCovariance);
  m = fix(7.1, 0.78);
  m.covariance(0, 1) = 1e-4;  // not symmetric
  EXPECT_EQ(ekf.update(m).status, Status::kRejectedBadCovariance);
  m = fix(7.1, 0.78);
  m.covariance.setZero();  // a perfect fix would make P singular
  EXPECT_EQ(ekf.update(m).status, Status::kRejectedBadCovariance);
  m = fix(-1.0, 0.78);
  EXPECT_EQ(ekf.update(m).status, Status::kRejectedNegativeRange);

  OdometryIncrement u{std::nan(""), 0.0, Eigen::Matrix2d::Zero()};
  EXPECT_EQ(ekf.predict(u), Status::kRejectedNonFinite);
  u = OdometryIncrement{0.1, INFINITY, Eigen::Matrix2d::Zero()};
  EXPECT_EQ(ekf.predict(u), Status::kRejectedNonFinite);
  u = OdometryIncrement{0.1, 0.0, Eigen::Vector2d(-1e-4, 1e-6).asDiagonal()};
  EXPECT_EQ(ekf.predict(u), Status::kRejectedBadCovariance);

  EXPECT_TRUE(same_bits(before, ekf.state()));
  const StatusCounters& c = ekf.counters();
  EXPECT_EQ(c.count(Status::kRejectedNonFinite), 5u);
  EXPECT_EQ(c.count(Status::kRejectedBadCovariance), 5u);
  EXPECT_EQ(c.count(Status::kRejectedNegativeRange), 1u);
  EXPECT_EQ(c.rejections(), 11u);
  EXPECT_EQ(c.count(Status::kOk), 1u);
}

TEST(Ekf, BearingWrapAroundPiCausesNoJump) {
  // Vehicle straight behind the station (bearing ~ +-pi), driving across the -x axis.
  test::ModelSimulator sim;
  sim.rng.seed(5);
  EkfOptions options;
  options.initial_pose = Eigen::Vector3d(-10.0, 0.3, -kPi / 2);
  options.initial_covariance = Eigen::Vector3d(0.01, 0.01, 1e-4).asDiagonal();
  sim.truth = options.initial_pose;
  sim.process_noise = options.process_noise;
  Ekf ekf(options, std::make_shared<NoGate>());  // every fix must be used, none gated away
  int crossings = 0;
  double previous_bearing = 0.0;
  for (int k = 0; k < 60; ++k) {
    ASSERT_EQ(ekf.predict(sim.step(0.01, 0.0)), Status::kOk);
    const RangeBearingMeasurement m = sim.measure();
    if (k > 0 && std::fabs(m.bearing - previous_bearing) > kPi) ++crossings;
    previous_bearing = m.bearing;
    const UpdateResult r = ekf.update(m);
    ASSERT_TRUE(std::isfinite(r.nis));
    EXPECT_LT(std::fabs(r.innovation(1)), 0.05) << "unwrapped innovation at step " << k;
    EXPECT_EQ(r.status, Status::kOk);
    ASSERT_TRUE(ekf.state().mean.allFinite());
  }
  EXPECT_GE(crossings, 1);  // the data did cross +-pi
  EXPECT_LT(test::pose_error(sim.truth, ekf.state().mean).head<2>().norm(), 0.1);

  // Heading itself crossing +-pi stays wrapped and finite.
  Ekf turning(options);
  turning.reset(Eigen::Vector3d(5.0, 0.0, kPi - 0.01), Eigen::Matrix3d::Identity() * 0.01);
  ASSERT_EQ(turning.predict(OdometryIncrement{0.1, 0.02, Eigen::Matrix2d::Zero()}), Status::kOk);
  EXPECT_NEAR(turning.state().mean(2), -kPi + 0.01, 1e-12);
}

TEST(Ekf, RangeNearZeroSkipsWithoutNaN) {
  EkfOptions options;
  options.initial_pose = Eigen::Vector3d(0.0, 0.0, 0.0);  // vehicle on the station
  Ekf ekf(options);
  const EkfState before = ekf.state();
  const UpdateResult r = ekf.update(fix(0.0, 0.0));
  EXPECT_EQ(r.status, Status::kSkippedSmallRange);
  EXPECT_TRUE(same_bits(before, ekf.state()));
  EXPECT_EQ(ekf.counters().count(Status::kSkippedSmallRange), 1u);

  // Just outside a min_range of 1 mm (predicted 2.2 mm, measured 3 mm): a real update,
  // everything finite.
  EkfOptions tight = options;
  tight.min_range = 1e-3;
  Ekf close_to(tight);
  close_to.reset(Eigen::Vector3d(0.002, -0.001, 0.0), Eigen::Matrix3d::Identity() * 1e-4);
  Ekf& ekf_near = close_to;
  const UpdateResult near = ekf_near.update(fix(0.003, 3.0));
  EXPECT_TRUE(near.status == Status::kOk || near.status == Status::kRejectedGate);
  EXPECT_TRUE(std::isfinite(near.nis));
  EXPECT_TRUE(ekf_near.state().mean.allFinite());
  EXPECT_TRUE(test::is_spd(ekf_near.state().covariance));

  // Initialization from a zero-range fix is skipped too.
  EkfOptions first;
  first.init_mode = InitMode::kFromFirstFix;
  Ekf uninit(first);
  EXPECT_EQ(uninit.update(fix(0.0, 1.0)).status, Status::kSkippedSmallRange);
  EXPECT_FALSE(uninit.state().initialized);
}

TEST(Ekf, InitializesFromTheFirstFix) {
  EkfOptions options;
  options.init_mode = InitMode::kFromFirstFix;
  options.initial_heading = 0.7;
  options.initial_heading_sigma = 0.3;
  Ekf ekf(options);
  EXPECT_FALSE(ekf.state().initialized);
  EXPECT_EQ(ekf.predict(OdometryIncrement{0.1, 0.0, Eigen::Matrix2d::Zero()}),
            Status::kNotInitialized);
  RangeBearingMeasurement m = fix(10.0, 0.4, 0.1, 0.01);
  m.station = StationPose{1.0, 2.0, 0.2};
  const UpdateResult r = ekf.update(m);
  ASSERT_EQ(r.status, Status::kInitialized);
  const EkfState& s = ekf.state();
  EXPECT_TRUE(s.initialized);
  EXPECT_NEAR(s.mean(0), 1.0 + 10.0 * std::cos(0.6), 1e-12);
  EXPECT_NEAR(s.mean(1), 2.0 + 10.0 * std::sin(0.6), 1e-12);
  EXPECT_DOUBLE_EQ(s.mean(2), 0.7);
  Eigen::Matrix2d j;
  j << std::cos(0.6), -10.0 * std::sin(0.6), std::sin(0.6), 10.0 * std::cos(0.6);
  const Eigen::Matrix2d expected = j * m.covariance * j.transpose();
  EXPECT_LT((s.covariance.topLeftCorner<2, 2>() - expected).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_DOUBLE_EQ(s.covariance(2, 2), 0.09);
  EXPECT_EQ(s.covariance(0, 2), 0.0);
  EXPECT_TRUE(test::is_spd(s.covariance));
  EXPECT_TRUE(std::isnan(r.nis));
  // The next fix is a normal update.
  EXPECT_EQ(ekf.update(m).status, Status::kOk);
}

TEST(EkfOptions, ValidateReportsEveryProblem) {
  EkfOptions options;
  EXPECT_EQ(options.validate(), "");
  options.process_noise.k_ss = -1.0;
  options.initial_covariance(0, 0) = -1.0;
  options.min_range = 0.0;
  const std::string errors = options.validate();
  EXPECT_NE(errors.find("process noise"), std::string::npos);
  EXPECT_NE(errors.find("initial_covariance"), std::string::npos);
  EXPECT_NE(errors.find("min_range"), std::string::npos);
}


// Gate lock-out: a filter whose prediction is 3 m off with a small covariance rejects every
// (correct) fix forever without recovery; with reinit_after_gated = 4 the 4th rejected fix
// restarts the position from the fix, keeps the heading with a raised sigma, and the next fixes
// are ordinary updates.
TEST(Ekf, GateLockOutRecoversByReinitializingFromTheFix) {
  EkfOptions options;
  options.initial_pose = Eigen::Vector3d(8.0, 0.0, 0.3);  // the truth is (5, 0)
  options.initial_covariance = Eigen::Vector3d(0.01, 0.01, 0.001).asDiagonal();
  options.initial_heading_sigma = 0.2;
  const RangeBearingMeasurement m = fix(5.0, 0.0, 0.05, 0.01);
  options.reinit_after_gated = 0;  // never
  Ekf stuck(options);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(stuck.update(m).status, Status::kRejectedGate) << i;
  EXPECT_EQ(stuck.state().gated_in_a_row, 20);
  EXPECT_NEAR(stuck.state().mean(0), 8.0, 1e-12);

  options.reinit_after_gated = 4;
  Ekf ekf(options);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(ekf.update(m).status, Status::kRejectedGate) << i;
  const UpdateResult r = ekf.update(m);
  ASSERT_EQ(r.status, Status::kReinitialized);
  const EkfState& s = ekf.state();
  EXPECT_NEAR(s.mean(0), 5.0, 1e-9);
  EXPECT_NEAR(s.mean(1), 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(s.mean(2), 0.3);                 // heading kept
  EXPECT_DOUBLE_EQ(s.covariance(2, 2), 0.2 * 0.2);  // raised to initial_heading_sigma
  EXPECT_EQ(s.gated_in_a_row, 0);
  EXPECT_TRUE(test::is_spd(s.covariance));
  EXPECT_EQ(ekf.counters().count(Status::kReinitialized), 1u);
  EXPECT_EQ(ekf.counters().count(Status::kInitialized), 0u);
  EXPECT_FALSE(is_rejection(Status::kReinitialized));
  EXPECT_EQ(ekf.update(m).status, Status::kOk);
  // An isolated outlier after recovery is still gated, and does not reinitialize.
  EXPECT_EQ(ekf.update(fix(9.0, 0.0, 0.05, 0.01)).status, Status::kRejectedGate);
  EXPECT_EQ(ekf.update(m).status, Status::kOk);
  EXPECT_EQ(ekf.state().gated_in_a_row, 0);
}


// Issue 17: min_range in every update. A measured range of 0 m (the bearing is undefined there)
// is skipped whatever the estimate: 3 cm from the station (where the predicted range is below
// min_range too) or 0.5 m from it (where only the measurement is); a reinitialization from such a
// fix is refused as well.
TEST(Ekf, MeasuredRangeBelowMinRangeIsSkipped) {
  for (const double x : {0.03, 0.5}) {
    SCOPED_TRACE(x);
    EkfOptions options;
    options.initial_pose = Eigen::Vector3d(x, 0.0, 0.0);
    options.initial_covariance = Eigen::Vector3d(0.0025, 0.0025, 4e-4).asDiagonal();
    Ekf ekf(options, std::make_shared<NoGate>());
    const EkfState before = ekf.state();
    RangeBearingMeasurement z;
    z.range = 0.0;
    z.bearing = 0.0;
    z.covariance = Eigen::Vector2d(0.05 * 0.05, 0.01 * 0.01).asDiagonal();
    const UpdateResult r = ekf.update(z);
    EXPECT_EQ(r.status, Status::kSkippedSmallRange);
    EXPECT_EQ(before.mean, ekf.state().mean);
    EXPECT_EQ(before.covariance, ekf.state().covariance);
    EXPECT_EQ(ekf.reinitialize_from_fix(z), Status::kSkippedSmallRange);
    EXPECT_EQ(before.mean, ekf.state().mean);
    // Just above min_range, with the estimate far enough too, the fix is used.
    z.range = options.min_range * 1.5;
    EXPECT_EQ(ekf.update(z).status, x > options.min_range ? Status::kOk
                                                          : Status::kSkippedSmallRange);
  }
}

}  // namespace
}  // namespace furrow::fusion
