// SPDX-License-Identifier: Apache-2.0
#pragma once
// Dead reckoning from (dD, dtheta) increments (thesis 4.3.2, eq. 4.6) with first-order covariance
// propagation: P' = F P F^T + G Q G^T.
#include <Eigen/Core>

#include "furrow/angle.hpp"  // furrow::wrap_angle

namespace furrow::vo {

enum class IntegrationModel {
  kThesis,    // eq. 4.6: rotate, then move ds along the new heading (theta + dtheta)
  kMidpoint,  // move ds along theta + dtheta / 2
  kExactArc,  // move the chord of the arc of length ds along theta + dtheta / 2 (exact for arcs)
};

struct Pose2D {
  double x = 0.0, y = 0.0;  // m, world frame
  double theta = 0.0;       // rad, wrapped to (-pi, pi]
};

struct OdometryIncrement {
  double ds = 0.0;                                       // m travelled by the body origin
  double dtheta = 0.0;                                   // rad
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();  // of (ds, dtheta)
};

// Thread safety: one instance per stream.
class OdometryIntegrator {
 public:
  explicit OdometryIntegrator(IntegrationModel model = IntegrationModel::kThesis,
                              const Pose2D& start = {},
                              const Eigen::Matrix3d& start_covariance = Eigen::Matrix3d::Zero());

  // Non-finite increments are ignored (returns false); the pose is never NaN.
  bool integrate(const OdometryIncrement& increment);

  // Body-frame displacement (dx forward, dy left, dtheta) with a 3x3 covariance, for sources that
  // measure lateral slip too: pose' = pose (+) (dx, dy, dtheta).
  bool integrate_body(const Eigen::Vector3d& delta, const Eigen::Matrix3d& covariance);

  const Pose2D& pose() const { return pose_; }
  const Eigen::Matrix3d& covariance() const { return covariance_; }
  double distance() const { return distance_; }
  void reset(const Pose2D& start = {},
             const Eigen::Matrix3d& start_covariance = Eigen::Matrix3d::Zero());

 private:
  IntegrationModel model_;
  Pose2D pose_;
  Eigen::Matrix3d covariance_;
  double distance_ = 0.0;
};

}  // namespace furrow::vo
