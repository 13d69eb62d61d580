// SPDX-License-Identifier: Apache-2.0
#pragma once
// The message types made of plain numbers and strings: no OpenCV, no Eigen, so a plugin that
// does not touch images or covariances (actuation, a CSV sink, the vehicle model) includes only
// the C++ standard library through this. Conventions of all message types: furrow/messages.hpp.
#include <cstdint>
#include <map>
#include <string>

#include "furrow/packet.hpp"

namespace furrow::msg {

// Planar displacement of the vehicle body between two frames, from one camera (body frame, m/rad).
struct GroundDisplacement {
  std::string camera;
  double dx = 0.0, dy = 0.0, dtheta = 0.0;
  double var_dx = 0.0, var_dy = 0.0, var_dtheta = 0.0;
  double confidence = 0.0;  // 0 = no information (the increment must be ignored)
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
// The only command type: the nodes, actuation's frame codec and fail-safe, the path follower and
// the vehicle model (sim::initial_command() is the model's brake-off start) all use it.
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
  static ActuatorCommand safe() { return ActuatorCommand{0.0, 0.0, 0.0, 1.0, 0.0, 0}; }

  bool operator==(const ActuatorCommand& o) const {
    return left_clutch == o.left_clutch && right_clutch == o.right_clutch &&
           main_clutch == o.main_clutch && brake == o.brake && throttle == o.throttle &&
           gear == o.gear;
  }
  bool operator!=(const ActuatorCommand& o) const { return !(*this == o); }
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

FURROW_MESSAGE_TYPE(furrow::msg::GroundDisplacement, "GroundDisplacement")
FURROW_MESSAGE_TYPE(furrow::msg::VehicleState, "VehicleState")
FURROW_MESSAGE_TYPE(furrow::msg::ServoCommand, "ServoCommand")
FURROW_MESSAGE_TYPE(furrow::msg::ActuatorCommand, "ActuatorCommand")
FURROW_MESSAGE_TYPE(furrow::msg::Diagnostics, "Diagnostics")
FURROW_MESSAGE_TYPE(furrow::msg::Scalar, "Scalar")
