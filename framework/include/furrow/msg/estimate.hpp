// SPDX-License-Identifier: Apache-2.0
#pragma once
// The message types that carry a covariance (Eigen, header-only; no OpenCV): what fusion and
// control exchange. Includes furrow/msg/plain.hpp. Conventions: furrow/messages.hpp.
#include <Eigen/Core>

#include "furrow/msg/plain.hpp"

namespace furrow::msg {

// Odometry increment consumed by the EKF (eq. 4.6, 6.11): distance along the path and heading
// change, with their 2x2 covariance.
struct MotionIncrement {
  double d_distance = 0.0;  // dD, m
  double d_theta = 0.0;     // rad
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();
  double dt = 0.0;          // s covered by this increment
  double confidence = 0.0;  // 0..1
};

// Range and bearing of the vehicle from the stereo station (eq. 5.12-5.13, 6.4).
struct RangeBearing {
  bool valid = false;
  double range = 0.0;    // m
  double bearing = 0.0;  // rad, in the world frame, from the station's x axis
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();
  double station_x = 0.0, station_y = 0.0, station_theta = 0.0;  // station pose in the world
  double world_x = 0.0, world_y = 0.0;  // the tag position this implies (eq. 5.13)
};

// Planar pose with 3x3 covariance over (x, y, theta): world_T_body.
struct Pose2D {
  double x = 0.0, y = 0.0, theta = 0.0;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  bool degraded = false;  // the estimator says this pose must not be trusted for control
};

}  // namespace furrow::msg

FURROW_MESSAGE_TYPE(furrow::msg::MotionIncrement, "MotionIncrement")
FURROW_MESSAGE_TYPE(furrow::msg::RangeBearing, "RangeBearing")
FURROW_MESSAGE_TYPE(furrow::msg::Pose2D, "Pose2D")
