// SPDX-License-Identifier: Apache-2.0
#pragma once
// The message types that nodes exchange. Their names (second argument of FURROW_MESSAGE_TYPE) are
// stable: they appear in YAML error messages, `furrow nodes` and recorded datasets. Units are SI
// (m, rad, s); frames follow the thesis: world x-y on the field plane, vehicle body frame x forward,
// y left, z up, origin at the axle centre on the ground. The timestamp lives on the Packet.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "furrow/packet.hpp"

namespace furrow::msg {

// One camera image. `image` is never modified after the packet is made.
struct ImageFrame {
  std::string camera;      // camera id from the dataset or the capture node, e.g. "down"
  std::int64_t index = 0;  // frame number in its stream
  cv::Mat image;
};

// Two images grabbed together (stereo station), rectified or raw.
struct ImagePair {
  ImageFrame left;
  ImageFrame right;
};

// One tracked feature between two frames, in pixels of the current frame's camera.
struct Track {
  cv::Point2f prev;
  cv::Point2f cur;
  float quality = 0.f;  // 0..1, larger is better (from forward-backward and residual checks)
  std::int64_t id = 0;
  int age = 0;  // frames this feature has been tracked
};

// Flow field between consecutive frames of one camera.
struct FlowField {
  std::string camera;
  cv::Size image_size;
  double dt = 0.0;  // seconds between the two frames
  std::vector<Track> tracks;
  double confidence = 0.0;  // 0..1 for the whole field
};

// Planar displacement of the vehicle body between two frames, from one camera (body frame, m/rad).
struct GroundDisplacement {
  std::string camera;
  double dx = 0.0, dy = 0.0, dtheta = 0.0;
  double var_dx = 0.0, var_dy = 0.0, var_dtheta = 0.0;
  double confidence = 0.0;  // 0 = no information (the increment must be ignored)
};

// Odometry increment consumed by the EKF (eq. 4.6, 6.11): distance along the path and heading
// change, with their 2x2 covariance.
struct MotionIncrement {
  double d_distance = 0.0;  // dD, m
  double d_theta = 0.0;     // rad
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();
  double dt = 0.0;          // s covered by this increment
  double confidence = 0.0;  // 0..1
};

// Tag (red ball) seen by the stereo station.
struct TagObservation {
  bool found = false;
  double confidence = 0.0;
  cv::Point2d left_px, right_px;  // pixel of the tag centre in each image
  double disparity = 0.0;         // px
  double match_score = 0.0;
  double pan_angle = 0.0;         // rad, pan platform angle when the pair was taken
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

// Full simulator state (ground truth), world frame.
struct VehicleState {
  double x = 0.0, y = 0.0, theta = 0.0;
  double v_forward = 0.0, v_lateral = 0.0, yaw_rate = 0.0;
  double wheel_speed_left = 0.0, wheel_speed_right = 0.0;  // rad/s
  double engine_speed = 0.0;                                // rad/s
};

// Pan servo command of the stereo station.
struct ServoCommand {
  double pan_angle = 0.0;          // rad, commanded
  double applied_pan_angle = 0.0;  // rad, estimated angle the servo has reached
};

// Actuator command of the power tiller (3.2): engagement 0..1, 1 = clutch engaged / brake applied.
struct ActuatorCommand {
  double left_clutch = 1.0;
  double right_clutch = 1.0;
  double main_clutch = 0.0;
  double brake = 1.0;
  double throttle = 0.0;
  int gear = 0;
  // The safe state: main clutch disengaged, brake on, idle, and both steering clutches released,
  // because the disc brake holds a wheel only once its steering clutch is out (3.2); with them
  // engaged the "stopped" tractor coasts about 8 m in the simulator.
  static ActuatorCommand safe() {
    ActuatorCommand c;
    c.left_clutch = 0.0;
    c.right_clutch = 0.0;
    c.main_clutch = 0.0;
    c.brake = 1.0;
    c.throttle = 0.0;
    return c;
  }
};

// Free-form diagnostics a node publishes about itself.
struct Diagnostics {
  enum class Level { kOk, kWarn, kError };
  std::string source;  // node id
  Level level = Level::kOk;
  std::string message;
  std::map<std::string, double> values;
};

// A plain number: for test graphs, thresholds, simple sensors.
struct Scalar {
  double value = 0.0;
};

}  // namespace furrow::msg

FURROW_MESSAGE_TYPE(furrow::msg::ImageFrame, "ImageFrame")
FURROW_MESSAGE_TYPE(furrow::msg::ImagePair, "ImagePair")
FURROW_MESSAGE_TYPE(furrow::msg::FlowField, "FlowField")
FURROW_MESSAGE_TYPE(furrow::msg::GroundDisplacement, "GroundDisplacement")
FURROW_MESSAGE_TYPE(furrow::msg::MotionIncrement, "MotionIncrement")
FURROW_MESSAGE_TYPE(furrow::msg::TagObservation, "TagObservation")
FURROW_MESSAGE_TYPE(furrow::msg::RangeBearing, "RangeBearing")
FURROW_MESSAGE_TYPE(furrow::msg::Pose2D, "Pose2D")
FURROW_MESSAGE_TYPE(furrow::msg::VehicleState, "VehicleState")
FURROW_MESSAGE_TYPE(furrow::msg::ServoCommand, "ServoCommand")
FURROW_MESSAGE_TYPE(furrow::msg::ActuatorCommand, "ActuatorCommand")
FURROW_MESSAGE_TYPE(furrow::msg::Diagnostics, "Diagnostics")
FURROW_MESSAGE_TYPE(furrow::msg::Scalar, "Scalar")
