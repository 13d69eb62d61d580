// SPDX-License-Identifier: Apache-2.0
#include "vo/odometry.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace furrow::vo {

OdometryIntegrator::OdometryIntegrator(IntegrationModel model, const Pose2D& start,
                                       const Eigen::Matrix3d& start_covariance)
    : model_(model), pose_(start), covariance_(start_covariance) {}

void OdometryIntegrator::reset(const Pose2D& start, const Eigen::Matrix3d& start_covariance) {
  pose_ = start;
  covariance_ = start_covariance;
  distance_ = 0.0;
}

bool OdometryIntegrator::integrate(const OdometryIncrement& inc) {
  if (!std::isfinite(inc.ds) || !std::isfinite(inc.dtheta) || !inc.covariance.allFinite()) {
    return false;
  }
  const double ds = inc.ds, dt = inc.dtheta;
  // Position step: length L(ds, dt) along heading theta + alpha * dt.
  double len = ds, len_ds = 1.0, len_dt = 0.0, alpha = 1.0;
  if (model_ == IntegrationModel::kMidpoint) {
    alpha = 0.5;
  } else if (model_ == IntegrationModel::kExactArc) {
    alpha = 0.5;
    const double h = 0.5 * dt;
    double k, dk;  // k = sin(h)/h, dk = d k / d dt
    if (std::fabs(h) < 1e-4) {
      k = 1.0 - h * h / 6.0;
      dk = -h / 6.0;
    } else {
      k = std::sin(h) / h;
      dk = 0.5 * (h * std::cos(h) - std::sin(h)) / (h * h);
    }
    len = ds * k;
    len_ds = k;
    len_dt = ds * dk;
  }
  const double phi = pose_.theta + alpha * dt;
  const double c = std::cos(phi), s = std::sin(phi);

  Eigen::Matrix3d f = Eigen::Matrix3d::Identity();
  f(0, 2) = -len * s;
  f(1, 2) = len * c;
  Eigen::Matrix<double, 3, 2> g;
  g << len_ds * c, len_dt * c - alpha * len * s,  //
      len_ds * s, len_dt * s + alpha * len * c,   //
      0.0, 1.0;

  pose_.x += len * c;
  pose_.y += len * s;
  pose_.theta = wrap_angle(pose_.theta + dt);
  covariance_ = f * covariance_ * f.transpose() + g * inc.covariance * g.transpose();
  covariance_ = 0.5 * (covariance_ + covariance_.transpose());
  distance_ += std::fabs(ds);
  return true;
}

bool OdometryIntegrator::integrate_body(const Eigen::Vector3d& delta,
                                        const Eigen::Matrix3d& covariance) {
  if (!delta.allFinite() || !covariance.allFinite()) return false;
  const double c = std::cos(pose_.theta), s = std::sin(pose_.theta);
  Eigen::Matrix3d f = Eigen::Matrix3d::Identity();
  f(0, 2) = -s * delta.x() - c * delta.y();
  f(1, 2) = c * delta.x() - s * delta.y();
  Eigen::Matrix3d g = Eigen::Matrix3d::Identity();
  g.topLeftCorner<2, 2>() << c, -s, s, c;
  pose_.x += c * delta.x() - s * delta.y();
  pose_.y += s * delta.x() + c * delta.y();
  pose_.theta = wrap_angle(pose_.theta + delta.z());
  covariance_ = f * covariance_ * f.transpose() + g * covariance * g.transpose();
  covariance_ = 0.5 * (covariance_ + covariance_.transpose());
  distance_ += delta.head<2>().norm();
  return true;
}

}  // namespace furrow::vo
