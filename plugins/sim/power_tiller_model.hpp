// SPDX-License-Identifier: Apache-2.0
#pragma once

// Power-tiller (two-wheel walking tractor) vehicle model, thesis section 3.3.
//
// Plain math, no framework types but the plain ActuatorCommand message: the sim.power_tiller node wraps this class, tools and tests call
// it directly. Three sub-models as in the thesis (Figure 3.10):
//   - drive model   (3.3.3, eq. 3.16-3.20, Table 3.1): engine torque look-up table scaled by the
//     throttle, main clutch, gearbox + final drive, steering clutches, disc brakes;
//   - dynamic model (3.3.2, eq. 3.8-3.15): traction from tyre slip, rolling resistance Crr*N
//     (eq. 3.11), lateral tyre force C_alpha*alpha (eq. 3.12), rigid-body equations in the body
//     frame;
//   - kinematic model (3.3.1, eq. 3.1-3.7): body velocities to the world frame and integration.
//
// Frames and units: SI everywhere (m, s, rad, N, N m, kg m^2). World frame E is a right-handed
// ground plane, theta is the heading of the body x axis from world X, counter-clockwise positive
// (so a right turn makes theta decrease). Body frame: origin at the centre of gravity P, x forward,
// y to the left. The drive axle is Lf behind P (eq. 3.3 puts P ahead of the axle: v = r * Lf).
//
// Thread safety: a PowerTillerModel is a plain value; distinct instances may be used concurrently,
// one instance must not be used from two threads at once. Free functions are pure.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "furrow/msg/plain.hpp"

namespace furrow::sim {

// One actuator command (msg::ActuatorCommand, the one command type), held constant over a step.
// Engagements are in [0, 1] where 1 = engaged
// (the thesis' Table 3.1 convention: 1 = engaged clutch, 0 = disengaged clutch).
//   left_clutch, right_clutch: steering clutches between the drive shaft and each wheel (3.1).
//     Exactly 1.0 is a locked clutch (rigid, Table 3.1 inertia lumping); 0 < e < 1 is a slipping
//     friction clutch with capacity e * steering_clutch_capacity; 0 frees the wheel.
//   main_clutch: between engine and gearbox (3.2: disengaging it stops the tractor). Same rule.
//   brake: disc-brake actuator (3.2, Figure 3.2: "these brakes completely stop wheels when the
//     clutch is disengaged"). It acts on a wheel in proportion to how far that wheel's steering
//     clutch is released: torque = brake * (1 - side_clutch) * brake_torque_max. So steering clutch
//     + brake together make the sharp turn of 3.2, and a brake with both clutches engaged does
//     nothing (it would only fight the engine).
//   throttle: fraction of the maximum engine torque at the current engine speed (3.3.3).
//   gear: 0 = neutral, 1..N forward (PowerTillerParams::forward_gear_ratios), -1..-M reverse.
using ActuatorCommand = msg::ActuatorCommand;
// The model's command before any is given, and what a manoeuvre's first segment starts from:
// engine disconnected (main clutch out, neutral), steering clutches engaged, brake released. (A
// default-constructed ActuatorCommand has the brake on, which does nothing with both steering
// clutches engaged, but it would act on the first segment that releases one.)
inline ActuatorCommand initial_command() {
  ActuatorCommand c;
  c.brake = 0.0;
  return c;
}

// Vehicle parameters. Values marked "thesis" are from 3.3.4; the others are assumptions for a
// 12 hp (8.9 kW) single-cylinder diesel walking tractor, explained in docs/simulator.md.
struct PowerTillerParams {
  // --- Body (thesis 3.3.4) ---
  double mass = 350.0;                     // m [kg], thesis
  double yaw_inertia = 100.0;              // J [kg m^2], thesis (printed "Kg/m2", a unit typo)
  double wheel_radius = 0.3;               // Rt [m], thesis
  double cg_ahead_of_axle = 0.3;           // Lf [m], thesis: axle to centre of gravity
  double track_width = 0.6;                // Tf [m], thesis: distance between the driving wheels
  double rolling_resistance_coeff = 0.05;  // Crr [-], thesis eq. 3.11
  // Iw = 50 kg m^2 in the thesis is the *total* of both wheels (eq. 3.18 and Table 3.1 with both
  // clutches engaged: ILw + IRw), so 25 each. Printed "Kg/m2"; kg m^2 is meant.
  double wheel_inertia_left = 25.0;   // ILw [kg m^2], thesis Iw / 2
  double wheel_inertia_right = 25.0;  // IRw [kg m^2], thesis Iw / 2
  double gravity = 9.81;              // [m/s^2]

  // --- Engine (3.3.3: speed-torque look-up table, throttle scales it) ---
  // Full-load brake-torque curve of a 12 hp / 2200 rpm single-cylinder diesel with its governor
  // run-out to high idle (assumption). Linear interpolation, held at the ends. Speeds are
  // 0, 600, 1000, 1400, 1700, 2000, 2200, 2300, 2400 rpm.
  std::vector<double> engine_speed_table = {0.0,     62.832,  104.720, 146.608, 178.024,
                                            209.440, 230.383, 240.855, 251.327};  // [rad/s]
  std::vector<double> engine_torque_table = {0.0,  30.0, 40.0, 44.5, 45.0,
                                             42.5, 38.5, 20.0, 0.0};  // [N m]
  // Motoring drag when the throttle is closed: (1 - throttle) * (c * sign(Omega) + d * Omega).
  // Assumption, about 6 % of rated torque at rated speed.
  double engine_drag_torque = 1.5;     // c [N m]
  double engine_drag_viscous = 0.004;  // d [N m s/rad]
  double engine_inertia = 0.6;         // Ie [kg m^2], engine + flywheel (assumption)
  double transmission_inertia = 0.02;  // It [kg m^2], seen from the engine side (assumption)
  double drive_shaft_inertia = 0.5;    // [kg m^2] at wheel speed; keeps the shaft non-singular

  // --- Transmission (assumption: 6 forward + 2 reverse gearbox, chain final drive) ---
  // Road speeds at 2200 rpm with Rt = 0.3 m: 1.5, 2.6, 4.3, 5.5, 9.2, 15.5 km/h; R 1.1, 3.6 km/h.
  std::vector<double> forward_gear_ratios = {13.8, 8.0, 4.8, 3.8, 2.25, 1.34};  // [-]
  std::vector<double> reverse_gear_ratios = {18.9, 5.8};                        // [-], magnitudes
  double final_drive_ratio = 12.0;                                              // [-]
  double transmission_efficiency = 0.85;  // eta [-], gears + chain

  // --- Clutches and brakes ---
  double main_clutch_capacity = 90.0;        // [N m] at engine side, 2x peak engine torque
  double main_clutch_slip_speed = 4.0;       // [rad/s] friction regularisation (tanh width)
  double steering_clutch_capacity = 3000.0;  // [N m] at wheel side, per clutch
  double steering_clutch_slip_speed = 0.2;   // [rad/s]
  double brake_torque_max = 600.0;           // [N m] per wheel; ~2x the peak tyre torque mu*N*Rt
  double brake_slip_speed = 0.05;            // [rad/s]

  // --- Tyre-soil contact (assumptions for agricultural tyres on firm soil) ---
  double traction_coeff_max = 0.6;         // mu_x [-], F_x saturates at mu_x * N
  double slip_stiffness = 6.0;             // C_s [-], dF_x/d(slip) / N at zero slip
  double cornering_stiffness = 15000.0;    // C_alpha [N/rad] per tyre, eq. 3.12
  double lateral_friction_coeff = 0.6;     // mu_y [-], F_y saturates at mu_y * N
  double slip_reference_speed = 0.2;       // [m/s] lower bound of the slip denominators
  double rolling_resistance_speed = 0.02;  // [m/s] tanh width so Crr*N never reverses the vehicle

  // --- Integrator ---
  double integration_step = 1e-3;  // [s] fixed RK4 step

  // Every violated constraint, one message each; empty when valid.
  std::vector<std::string> validate() const;
  // Signed overall ratio Nt = gearbox * final drive for `gear` (0 for neutral).
  // Precondition: is_valid_gear(gear).
  double overall_ratio(int gear) const;
  bool is_valid_gear(int gear) const;
  // Table 3.1: total wheel inertia seen by the drive shaft for the given clutch states.
  double effective_wheel_inertia(bool left_engaged, bool right_engaged) const;
  // Maximum engine torque at `engine_speed` [rad/s] from the look-up table (3.3.3).
  double max_engine_torque(double engine_speed) const;
};

// Full model state. Speeds of rigidly coupled parts are kept consistent by the model.
struct State {
  double x = 0.0;            // [m] world position of the centre of gravity P (eq. 3.6)
  double y = 0.0;            // [m] (eq. 3.7)
  double theta = 0.0;        // [rad] heading, CCW positive, not wrapped (eq. 3.5)
  double u = 0.0;            // [m/s] forward body velocity
  double v = 0.0;            // [m/s] lateral body velocity (left positive)
  double r = 0.0;            // [rad/s] yaw rate
  double omega_left = 0.0;   // [rad/s] left wheel
  double omega_right = 0.0;  // [rad/s] right wheel
  double omega_shaft = 0.0;  // [rad/s] drive shaft after the final drive (wheel-speed units)
  // Engine running at its 2200 rpm rated speed, so a default State is "parked, engine on".
  double omega_engine = 230.383;  // [rad/s]

  bool operator==(const State& other) const;  // exact, for determinism checks
};

// Everything the right-hand side computes, for diagnostics, tests and the node's outputs.
struct Evaluation {
  State derivative;                  // d/dt of every State field
  double engine_torque = 0.0;        // Te [N m], table * throttle minus drag
  double main_clutch_torque = 0.0;   // Tc [N m], engine side; locked clutches report the reaction
  std::array<double, 2> traction{};  // F1, F2 [N] (left, right) tyre longitudinal force
  std::array<double, 2> rolling{};   // FS1, FS2 [N] rolling resistance (opposes motion)
  std::array<double, 2> lateral{};   // tyre lateral force along body y [N] (= -FL of eq. 3.14)
  std::array<double, 2> brake_torque{};  // [N m] applied at each wheel
  std::array<double, 2> slip{};          // longitudinal slip ratio per wheel
  double yaw_moment = 0.0;               // N [N m], eq. 3.15
};

// Kinematic model eq. 3.1-3.3: body velocities of a no-slip differential drive.
struct KinematicVelocity {
  double u = 0.0;  // eq. 3.1
  double r = 0.0;  // eq. 3.2
  double v = 0.0;  // eq. 3.3
};
KinematicVelocity kinematic_body_velocity(const PowerTillerParams& params, double omega_left,
                                          double omega_right);

// Right-hand side of the full model (eq. 3.1-3.20) for a state whose rigidly coupled speeds are
// consistent with `cmd`. Precondition: params valid, cmd within range.
Evaluation evaluate(const PowerTillerParams& params, const State& state,
                    const ActuatorCommand& cmd);

// Total mechanical energy: body translation + yaw + every rotating part [J]; `gear` decides
// whether the transmission inertia turns with the drive shaft. Tests use it to check the model
// only dissipates when no engine power enters.
double mechanical_energy(const PowerTillerParams& params, const State& state, int gear);

// Empty when `cmd` is usable with `params`, otherwise one message per bad field.
std::vector<std::string> validate_command(const PowerTillerParams& params,
                                          const ActuatorCommand& cmd);

// Deterministic fixed-step RK4 integration of the model.
class PowerTillerModel {
 public:
  // Throws std::invalid_argument listing every problem if `params` is invalid.
  explicit PowerTillerModel(PowerTillerParams params = {});

  void reset(const State& state);
  // Advances by `dt` seconds with `cmd` held constant, in ceil(dt / integration_step) equal RK4
  // steps, so the state lands exactly at t + dt. When `cmd` locks a clutch whose two sides turn at
  // different speeds, the parts are first merged at their common momentum (an instantaneous,
  // lossy lock-up, which is what a fully engaged friction clutch does).
  // Throws std::invalid_argument for dt < 0 or a bad command.
  void step(const ActuatorCommand& cmd, double dt);

  const State& state() const { return state_; }
  const PowerTillerParams& params() const { return params_; }

 private:
  void rk4(const ActuatorCommand& cmd, double h);

  PowerTillerParams params_;
  State state_;
};

// A command that applies from `start_ns` until the next segment's start.
struct CommandSegment {
  std::int64_t start_ns = 0;
  ActuatorCommand command;
};

// Integrates from `initial` at t = 0 under the piecewise-constant `commands` (sorted by start;
// before the first start initial_command() applies) and returns the state exactly at
// each of `stamps_ns` (non-decreasing, >= 0).
// The trajectory is integrated on the fixed grid k * integration_step, broken additionally at every
// command switch; a requested stamp between grid points is reached by one extra RK4 step of the
// remaining length on a copy of the state. So the samples are exact to RK4 accuracy (no
// interpolation) and asking for more or different stamps never changes the trajectory.
// Throws std::invalid_argument for unsorted stamps or segments, or an invalid command.
std::vector<State> sample_states(const PowerTillerParams& params, const State& initial,
                                 const std::vector<CommandSegment>& commands,
                                 const std::vector<std::int64_t>& stamps_ns);

}  // namespace furrow::sim
