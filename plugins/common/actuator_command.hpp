// SPDX-License-Identifier: Apache-2.0
#pragma once
// The power tiller's actuator command (thesis 3.2) as a plain struct, for code without framework
// types (actuation's frame codec and fail-safe; other cores may share it): the same fields and
// convention as msg::ActuatorCommand, engagement 0..1 with 1 = clutch engaged / brake applied.
// Header-only.
namespace furrow::common {

struct ActuatorCommand {
  double left_clutch = 1.0;
  double right_clutch = 1.0;
  double main_clutch = 0.0;
  double brake = 1.0;
  double throttle = 0.0;
  int gear = 0;

  // Main clutch out, brake on, idle, gear 0 and both steering clutches out (the disc brake holds a
  // wheel only once its steering clutch is released, 3.2). Equal to msg::ActuatorCommand::safe().
  static ActuatorCommand safe() { return ActuatorCommand{0.0, 0.0, 0.0, 1.0, 0.0, 0}; }

  bool operator==(const ActuatorCommand& o) const {
    return left_clutch == o.left_clutch && right_clutch == o.right_clutch &&
           main_clutch == o.main_clutch && brake == o.brake && throttle == o.throttle &&
           gear == o.gear;
  }
  bool operator!=(const ActuatorCommand& o) const { return !(*this == o); }
};

// Copies the six fields between any two command types that have them (msg::ActuatorCommand, this
// struct, sim::ActuatorCommand): to_message / from_message without writing the list again.
template <class To, class From>
To copy_actuator_fields(const From& f) {
  To t;
  t.left_clutch = f.left_clutch;
  t.right_clutch = f.right_clutch;
  t.main_clutch = f.main_clutch;
  t.brake = f.brake;
  t.throttle = f.throttle;
  t.gear = f.gear;
  return t;
}

}  // namespace furrow::common
