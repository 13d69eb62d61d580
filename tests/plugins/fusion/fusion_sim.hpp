// SPDX-License-Identifier: Apache-2.0
#pragma once
// Data drawn from the exact filter model (eq. 6.1, 6.4, 6.8, 6.11) for the fusion tests.
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>
#include <random>

#include "fusion/ekf.hpp"

namespace furrow::fusion::test {

inline Eigen::Vector3d sample_gaussian3(std::mt19937_64& rng, const Eigen::Matrix3d& cov) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d z(n(rng), n(rng), n(rng));
  // Diagonal-friendly factor that tolerates zero variances (Q is PSD, not always PD).
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(cov);
  Eigen::Vector3d d = ldlt.vectorD().cwiseMax(0.0).cwiseSqrt();
  Eigen::Vector3d y = ldlt.matrixL() * d.cwiseProduct(z);
  return ldlt.transpositionsP().transpose() * y;
}

inline Eigen::Vector2d sample_gaussian2(std::mt19937_64& rng, const Eigen::Matrix2d& cov) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector2d z(n(rng), n(rng));
  const Eigen::LDLT<Eigen::Matrix2d> ldlt(cov);
  Eigen::Vector2d d = ldlt.vectorD().cwiseMax(0.0).cwiseSqrt();
  Eigen::Vector2d y = ldlt.matrixL() * d.cwiseProduct(z);
  return ldlt.transpositionsP().transpose() * y;
}

// A vehicle whose true motion follows eq. 6.1 with additive noise Q (eq. 6.8) and whose odometry
// reports the true increment plus noise Gamma; the station measures eq. 6.4 plus noise R.
struct ModelSimulator {
  ProcessNoise process_noise;
  Eigen::Matrix2d gamma = Eigen::Vector2d(0.002 * 0.002, 0.001 * 0.001).asDiagonal();
  Eigen::Matrix2d r = Eigen::Vector2d(0.05 * 0.05, 0.005 * 0.005).asDiagonal();
  StationPose station;
  Eigen::Vector3d truth = Eigen::Vector3d::Zero();
  std::mt19937_64 rng{1};

  // Moves the truth by (d_distance, d_theta) and returns what the odometry reports.
  OdometryIncrement step(double d_distance, double d_theta) {
    const Eigen::Matrix3d q = process_noise_matrix(d_distance, d_theta);
    truth = process_model(truth, d_distance, d_theta) + sample_gaussian3(rng, q);
    truth(2) = wrap_angle(truth(2));
    const Eigen::Vector2d w = sample_gaussian2(rng, gamma);
    OdometryIncrement u;
    u.d_distance = d_distance + w(0);
    u.d_theta = d_theta + w(1);
    u.covariance = gamma;
    return u;
  }

  RangeBearingMeasurement measure() {
    const Eigen::Vector2d z = measurement_model(truth, station) + sample_gaussian2(rng, r);
    RangeBearingMeasurement m;
    m.range = z(0);
    m.bearing = wrap_angle(z(1));
    m.covariance = r;
    m.station = station;
    return m;
  }

  Eigen::Matrix3d process_noise_matrix(double d_distance, double d_theta) const {
    return fusion::process_noise(truth, d_distance, d_theta, process_noise);
  }
};

inline Eigen::Vector3d pose_error(const Eigen::Vector3d& truth, const Eigen::Vector3d& estimate) {
  Eigen::Vector3d e = truth - estimate;
  e(2) = wrap_angle(e(2));
  return e;
}

inline double nees(const Eigen::Vector3d& truth, const EkfState& state) {
  const Eigen::Vector3d e = pose_error(truth, state.mean);
  return e.dot(state.covariance.llt().solve(e));
}

inline bool is_spd(const Eigen::Matrix3d& p) {
  return p.allFinite() && p == p.transpose() && p.llt().info() == Eigen::Success;
}

}  // namespace furrow::fusion::test
