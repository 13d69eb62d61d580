// SPDX-License-Identifier: Apache-2.0
#include "fusion/ekf.hpp"

#include <Eigen/Cholesky>
#include <cassert>
#include <cmath>
#include <limits>
#include <utility>

namespace furrow::fusion {
namespace {

bool all_finite(const Eigen::Matrix2d& m) { return m.allFinite(); }

// Smallest eigenvalue of a symmetric 2x2 matrix, closed form.
double min_eigenvalue_2x2(const Eigen::Matrix2d& m) {
  const double mean = 0.5 * (m(0, 0) + m(1, 1));
  const double half_diff = 0.5 * (m(0, 0) - m(1, 1));
  return mean - std::hypot(half_diff, 0.5 * (m(0, 1) + m(1, 0)));
}

bool is_symmetric(const Eigen::Matrix2d& m) {
  const double scale = std::fabs(m(0, 0)) + std::fabs(m(1, 1)) + std::fabs(m(0, 1));
  return std::fabs(m(0, 1) - m(1, 0)) <= 1e-9 * scale;
}

template <int N>
void symmetrize(Eigen::Matrix<double, N, N>& m) {
  m = (0.5 * (m + m.transpose())).eval();
}

}  // namespace

std::string_view to_string(Status status) {
  switch (status) {
    case Status::kOk:
      return "ok";
    case Status::kInitialized:
      return "initialized";
    case Status::kReinitialized:
      return "reinitialized";
    case Status::kNotInitialized:
      return "not_initialized";
    case Status::kRejectedGate:
      return "rejected_gate";
    case Status::kRejectedNonFinite:
      return "rejected_non_finite";
    case Status::kRejectedBadCovariance:
      return "rejected_bad_covariance";
    case Status::kRejectedNegativeRange:
      return "rejected_negative_range";
    case Status::kSkippedSmallRange:
      return "skipped_small_range";
    case Status::kRejectedNumerical:
      return "rejected_numerical";
    case Status::kRejectedTooOld:
      return "rejected_too_old";
    case Status::kRejectedOutOfOrder:
      return "rejected_out_of_order";
    case Status::kRejectedFuture:
      return "rejected_future";
  }
  return "unknown";
}

std::uint64_t StatusCounters::rejections() const {
  std::uint64_t total = 0;
  for (int i = 0; i < kStatusCount; ++i) {
    if (is_rejection(static_cast<Status>(i))) total += counts_[i];
  }
  return total;
}

std::string EkfOptions::validate() const {
  std::string errors;
  const ProcessNoise& k = process_noise;
  if (!(k.k_ss >= 0.0 && k.k_stheta >= 0.0 && k.k_thetatheta >= 0.0) ||
      !std::isfinite(k.k_ss + k.k_stheta + k.k_thetatheta)) {
    errors += "process noise coefficients k_ss, k_stheta, k_thetatheta must be finite and >= 0\n";
  }
  if (!initial_pose.allFinite()) errors += "initial_pose must be finite\n";
  if (reinit_after_gated < 0) errors += "reinit_after_gated must be >= 0\n";
  const Eigen::Matrix3d& p = initial_covariance;
  if (!p.allFinite() ||
      (p - p.transpose()).cwiseAbs().maxCoeff() > 1e-12 * p.cwiseAbs().maxCoeff() ||
      p.llt().info() != Eigen::Success) {
    errors += "initial_covariance must be finite, symmetric and positive definite\n";
  }
  if (!std::isfinite(initial_heading)) errors += "initial_heading must be finite\n";
  if (!(initial_heading_sigma > 0.0) || !std::isfinite(initial_heading_sigma)) {
    errors += "initial_heading_sigma must be finite and > 0\n";
  }
  if (!(min_range > 0.0) || !std::isfinite(min_range)) {
    errors += "min_range must be finite and > 0\n";
  }
  if (!(min_position_variance >= 0.0) || !std::isfinite(min_position_variance)) {
    errors += "min_position_variance must be finite and >= 0\n";
  }
  return errors;
}

Eigen::Vector3d process_model(const Eigen::Vector3d& q, double d_distance, double d_theta) {
  return {q(0) + d_distance * std::cos(q(2)), q(1) + d_distance * std::sin(q(2)),
          wrap_angle(q(2) + d_theta)};
}

Eigen::Matrix3d process_jacobian_state(const Eigen::Vector3d& q, double d_distance) {
  Eigen::Matrix3d a = Eigen::Matrix3d::Identity();
  a(0, 2) = -d_distance * std::sin(q(2));
  a(1, 2) = d_distance * std::cos(q(2));
  return a;
}

Matrix32d process_jacobian_input(const Eigen::Vector3d& q) {
  Matrix32d b = Matrix32d::Zero();
  b(0, 0) = std::cos(q(2));
  b(1, 0) = std::sin(q(2));
  b(2, 1) = 1.0;
  return b;
}

Eigen::Matrix3d process_noise(const Eigen::Vector3d& q, double d_distance, double d_theta,
                              const ProcessNoise& k) {
  Eigen::Matrix3d noise = Eigen::Matrix3d::Zero();
  noise(0, 0) = k.k_ss * std::fabs(d_distance * std::cos(q(2)));
  noise(1, 1) = k.k_ss * std::fabs(d_distance * std::sin(q(2)));
  noise(2, 2) = k.k_stheta * std::fabs(d_distance) + k.k_thetatheta * std::fabs(d_theta);
  return noise;
}

Eigen::Vector2d measurement_model(const Eigen::Vector3d& q, const StationPose& station) {
  const double dx = q(0) - station.x;
  const double dy = q(1) - station.y;
  return {std::hypot(dx, dy), wrap_angle(std::atan2(dy, dx) - station.theta)};
}

Matrix23d measurement_jacobian(const Eigen::Vector3d& q, const StationPose& station) {
  const double dx = q(0) - station.x;
  const double dy = q(1) - station.y;
  const double r2 = dx * dx + dy * dy;
  const double r = std::sqrt(r2);
  Matrix23d h;
  h << dx / r, dy / r, 0.0,  //
      -dy / r2, dx / r2, 0.0;
  return h;
}

Status validate_increment(const OdometryIncrement& increment) {
  if (!std::isfinite(increment.d_distance) || !std::isfinite(increment.d_theta) ||
      !all_finite(increment.covariance)) {
    return Status::kRejectedNonFinite;
  }
  const Eigen::Matrix2d& g = increment.covariance;
  if (!is_symmetric(g) || g(0, 0) < 0.0 || g(1, 1) < 0.0 ||
      min_eigenvalue_2x2(g) < -1e-12 * (g(0, 0) + g(1, 1))) {
    return Status::kRejectedBadCovariance;
  }
  return Status::kOk;
}

Status validate_measurement(const RangeBearingMeasurement& m) {
  if (!std::isfinite(m.range) || !std::isfinite(m.bearing) || !all_finite(m.covariance) ||
      !std::isfinite(m.station.x) || !std::isfinite(m.station.y) ||
      !std::isfinite(m.station.theta)) {
    return Status::kRejectedNonFinite;
  }
  if (m.range < 0.0) return Status::kRejectedNegativeRange;
  const Eigen::Matrix2d& r = m.covariance;
  if (!is_symmetric(r) || !(r(0, 0) > 0.0) || !(r(1, 1) > 0.0) ||
      !(min_eigenvalue_2x2(r) > 1e-15 * (r(0, 0) + r(1, 1)))) {
    return Status::kRejectedBadCovariance;
  }
  return Status::kOk;
}

OdometryIncrement scale_increment(const OdometryIncrement& increment, double fraction) {
  OdometryIncrement part;
  part.d_distance = fraction * increment.d_distance;
  part.d_theta = fraction * increment.d_theta;
  part.covariance = fraction * increment.covariance;
  return part;
}

Ekf::Ekf(const EkfOptions& options, std::shared_ptr<const Gate> gate)
    : options_(options),
      gate_(gate ? std::move(gate) : std::make_shared<const ChiSquareGate>(0.95)) {
  assert(options_.validate().empty());
  reset();
}

void Ekf::set_gate(std::shared_ptr<const Gate> gate) {
  assert(gate != nullptr);
  gate_ = std::move(gate);
}

void Ekf::reset() {
  state_ = EkfState{};
  if (options_.init_mode == InitMode::kFromParameters) {
    reset(options_.initial_pose, options_.initial_covariance);
  }
}

void Ekf::reset(const Eigen::Vector3d& pose, const Eigen::Matrix3d& covariance) {
  state_.mean = pose;
  state_.mean(2) = wrap_angle(pose(2));
  state_.covariance = covariance;
  symmetrize(state_.covariance);
  state_.initialized = true;
}

Status Ekf::predict(const OdometryIncrement& u) {
  Status status = validate_increment(u);
  if (status == Status::kOk && !state_.initialized) status = Status::kNotInitialized;
  if (status != Status::kOk) {
    counters_.add(status);
    return status;
  }
  const Eigen::Vector3d& q = state_.mean;
  const Eigen::Matrix3d a = process_jacobian_state(q, u.d_distance);
  const Matrix32d b = process_jacobian_input(q);
  Eigen::Matrix3d p = a * state_.covariance * a.transpose() + b * u.covariance * b.transpose() +
                      process_noise(q, u.d_distance, u.d_theta, options_.process_noise);
  symmetrize(p);
  const Eigen::Vector3d mean = process_model(q, u.d_distance, u.d_theta);
  if (!mean.allFinite() || !p.allFinite()) {
    counters_.add(Status::kRejectedNumerical);
    return Status::kRejectedNumerical;
  }
  state_.mean = mean;
  state_.covariance = p;
  counters_.add(Status::kOk);
  return Status::kOk;
}

UpdateResult Ekf::update(const RangeBearingMeasurement& m) {
  UpdateResult result;
  result.nis = std::numeric_limits<double>::quiet_NaN();
  result.status = validate_measurement(m);
  if (result.status != Status::kOk) {
    counters_.add(result.status);
    return result;
  }
  // The bearing of a point at the station is undefined and 1/r of eq. 6.6 unbounded: a fix that
  // puts the vehicle there is skipped, whatever the prediction says (and so is a prediction that
  // does, below).
  if (!(m.range >= options_.min_range)) {
    result.status = Status::kSkippedSmallRange;
    counters_.add(result.status);
    return result;
  }
  if (!state_.initialized) {
    if (options_.init_mode == InitMode::kFromFirstFix) {
      result.status = initialize_from_fix(m);  // counts itself
    } else {
      result.status = Status::kNotInitialized;
      counters_.add(result.status);
    }
    return result;
  }

  const Eigen::Vector3d& q = state_.mean;
  const Eigen::Vector2d predicted = measurement_model(q, m.station);
  if (!(predicted(0) >= options_.min_range)) {
    result.status = Status::kSkippedSmallRange;
    counters_.add(result.status);
    return result;
  }
  const Matrix23d h = measurement_jacobian(q, m.station);
  const Eigen::Matrix3d& p = state_.covariance;
  Eigen::Vector2d v(m.range - predicted(0), wrap_angle(m.bearing - predicted(1)));
  const Matrix32d ph_t = p * h.transpose();
  Eigen::Matrix2d s = h * ph_t + m.covariance;  // eq. 6.9
  symmetrize(s);
  result.innovation = v;
  result.innovation_covariance = s;

  const Eigen::LLT<Eigen::Matrix2d> s_llt(s);
  if (s_llt.info() != Eigen::Success || !s.allFinite()) {
    result.status = Status::kRejectedNumerical;
    counters_.add(result.status);
    return result;
  }
  const Eigen::Vector2d s_inv_v = s_llt.solve(v);
  result.nis = v.dot(s_inv_v);  // eq. 6.10

  GateQuery query;
  query.innovation = v;
  query.innovation_covariance = s;
  query.nis = result.nis;
  query.dof = 2;
  if (!gate_->accept(query)) {
    ++state_.gated_in_a_row;
    if (options_.reinit_after_gated > 0 && state_.gated_in_a_row >= options_.reinit_after_gated) {
      result.status = reinitialize_from_fix(m);  // counts itself
      return result;
    }
    result.status = Status::kRejectedGate;
    counters_.add(result.status);
    return result;
  }

  // eq. 6.12: K = P H^T S^-1, computed as (S^-1 H P)^T since P and S are symmetric.
  const Matrix32d k = s_llt.solve(ph_t.transpose()).transpose();
  Eigen::Vector3d mean = q + k * v;  // eq. 6.13
  mean(2) = wrap_angle(mean(2));
  const Eigen::Matrix3d i_kh = Eigen::Matrix3d::Identity() - k * h;
  Eigen::Matrix3d p_new = i_kh * p * i_kh.transpose() + k * m.covariance * k.transpose();
  symmetrize(p_new);
  if (!mean.allFinite() || !p_new.allFinite() || p_new.llt().info() != Eigen::Success) {
    result.status = Status::kRejectedNumerical;
    counters_.add(result.status);
    return result;
  }
  state_.mean = mean;
  state_.covariance = p_new;
  state_.gated_in_a_row = 0;
  result.status = Status::kOk;
  counters_.add(result.status);
  return result;
}

Status Ekf::reinitialize_from_fix(const RangeBearingMeasurement& m) {
  const double heading = state_.mean(2);
  const double heading_var = std::max(state_.covariance(2, 2),
                                      options_.initial_heading_sigma * options_.initial_heading_sigma);
  const EkfState before = state_;
  const Status st = initialize_from_fix(m);
  if (st != Status::kInitialized) {
    state_ = before;
    return st;
  }
  counters_.move(Status::kInitialized, Status::kReinitialized);
  state_.mean(2) = heading;
  state_.covariance(2, 2) = heading_var;
  state_.gated_in_a_row = 0;
  return Status::kReinitialized;
}

Status Ekf::initialize_from_fix(const RangeBearingMeasurement& m) {
  Status status = validate_measurement(m);
  if (status == Status::kOk && m.range < options_.min_range) status = Status::kSkippedSmallRange;
  if (status != Status::kOk) {
    counters_.add(status);
    return status;
  }
  const double angle = m.bearing + m.station.theta;
  const double c = std::cos(angle);
  const double s = std::sin(angle);
  Eigen::Matrix2d j;
  j << c, -m.range * s,  //
      s, m.range * c;
  Eigen::Matrix2d p_xy = j * m.covariance * j.transpose();
  p_xy += options_.min_position_variance * Eigen::Matrix2d::Identity();
  EkfState init;
  init.mean = Eigen::Vector3d(m.station.x + m.range * c, m.station.y + m.range * s,
                              wrap_angle(options_.initial_heading));
  init.covariance.setZero();
  init.covariance.topLeftCorner<2, 2>() = 0.5 * (p_xy + p_xy.transpose());
  init.covariance(2, 2) = options_.initial_heading_sigma * options_.initial_heading_sigma;
  init.initialized = true;
  if (!init.mean.allFinite() || init.covariance.llt().info() != Eigen::Success) {
    counters_.add(Status::kRejectedNumerical);
    return Status::kRejectedNumerical;
  }
  state_ = init;
  counters_.add(Status::kInitialized);
  return Status::kInitialized;
}

}  // namespace furrow::fusion
