// SPDX-License-Identifier: Apache-2.0
// Behaviour of the power-tiller model (thesis 3.3): kinematics, drive train, steering clutch
// logic of 3.1/3.2, the 3.3.5.2 validation manoeuvre, dissipation, brakes, determinism and exact
// resampling.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "sim/manoeuvre.hpp"
#include "sim/power_tiller_model.hpp"

namespace furrow::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

ActuatorCommand drive(int gear = 3, double throttle = 0.8) {
  ActuatorCommand c = initial_command();  // brake released
  c.gear = gear;
  c.throttle = throttle;
  c.main_clutch = 1.0;
  c.left_clutch = 1.0;
  c.right_clutch = 1.0;
  return c;
}

// Runs `cmd` for `seconds` in 10 ms calls and records the state after each call.
std::vector<State> run(PowerTillerModel& model, const ActuatorCommand& cmd, double seconds) {
  std::vector<State> out;
  const int n = static_cast<int>(std::lround(seconds / 0.01));
  for (int i = 0; i < n; ++i) {
    model.step(cmd, 0.01);
    out.push_back(model.state());
  }
  return out;
}

// A model cruising straight at steady state in third gear (from rest, 10 s).
PowerTillerModel cruising(const PowerTillerParams& params = {}) {
  PowerTillerModel model(params);
  model.reset(State{});
  run(model, drive(), 10.0);
  return model;
}

TEST(PowerTillerParams, DefaultsAreValidAndFollowThesis) {
  const PowerTillerParams p;
  EXPECT_TRUE(p.validate().empty());
  EXPECT_DOUBLE_EQ(p.mass, 350.0);
  EXPECT_DOUBLE_EQ(p.yaw_inertia, 100.0);
  EXPECT_DOUBLE_EQ(p.wheel_inertia_left + p.wheel_inertia_right, 50.0);
  EXPECT_DOUBLE_EQ(p.wheel_radius, 0.3);
  EXPECT_DOUBLE_EQ(p.cg_ahead_of_axle, 0.3);
  EXPECT_DOUBLE_EQ(p.track_width, 0.6);
  EXPECT_DOUBLE_EQ(p.rolling_resistance_coeff, 0.05);
  EXPECT_DOUBLE_EQ(p.integration_step, 1e-3);
}

TEST(PowerTillerParams, InvalidParamsAreAllReported) {
  PowerTillerParams p;
  p.mass = -1.0;
  p.transmission_efficiency = 1.5;
  p.engine_speed_table = {0.0, 10.0, 5.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0};
  EXPECT_EQ(p.validate().size(), 3u);
  EXPECT_THROW(PowerTillerModel{p}, std::invalid_argument);
}

TEST(PowerTillerParams, Table31WheelInertiaByClutchState) {
  const PowerTillerParams p;
  EXPECT_DOUBLE_EQ(p.effective_wheel_inertia(true, false), p.wheel_inertia_left);
  EXPECT_DOUBLE_EQ(p.effective_wheel_inertia(false, true), p.wheel_inertia_right);
  EXPECT_DOUBLE_EQ(p.effective_wheel_inertia(true, true), 50.0);
  EXPECT_DOUBLE_EQ(p.effective_wheel_inertia(false, false), 0.0);
}

TEST(PowerTillerParams, EngineTableInterpolatesAndGearsAreSigned) {
  const PowerTillerParams p;
  EXPECT_DOUBLE_EQ(p.max_engine_torque(230.383), 38.5);  // rated point, 12 hp at 2200 rpm
  EXPECT_NEAR(p.max_engine_torque((178.024 + 209.440) / 2.0), (45.0 + 42.5) / 2.0, 1e-9);
  EXPECT_DOUBLE_EQ(p.max_engine_torque(1000.0), 0.0);  // beyond governor run-out
  EXPECT_NEAR(38.5 * 230.383 / 745.7, 11.9, 0.05);     // rated power in hp
  EXPECT_DOUBLE_EQ(p.overall_ratio(0), 0.0);
  EXPECT_DOUBLE_EQ(p.overall_ratio(3), 4.8 * 12.0);
  EXPECT_DOUBLE_EQ(p.overall_ratio(-1), -18.9 * 12.0);
  EXPECT_FALSE(p.is_valid_gear(7));
  EXPECT_FALSE(p.is_valid_gear(-3));
}

TEST(Kinematics, Equations31To33) {
  const PowerTillerParams p;
  const KinematicVelocity k = kinematic_body_velocity(p, 4.0, 5.0);
  EXPECT_DOUBLE_EQ(k.u, (5.0 + 4.0) * 0.3 / 2.0);
  EXPECT_DOUBLE_EQ(k.r, (5.0 - 4.0) * 0.3 / 0.6);
  EXPECT_DOUBLE_EQ(k.v, (5.0 - 4.0) * 0.3 * 0.3 / 0.6);
}

TEST(PowerTillerModel, RejectsBadCommandsAndSteps) {
  PowerTillerModel model;
  ActuatorCommand bad = drive();
  bad.throttle = 1.2;
  EXPECT_THROW(model.step(bad, 0.01), std::invalid_argument);
  bad = drive(9);
  EXPECT_THROW(model.step(bad, 0.01), std::invalid_argument);
  EXPECT_THROW(model.step(drive(), -0.1), std::invalid_argument);
}

TEST(PowerTillerModel, StraightRunSpeedMatchesWheelSpeedWithinSlip) {
  const PowerTillerParams p;
  PowerTillerModel model = cruising(p);
  const State& s = model.state();
  const double rim = s.omega_left * p.wheel_radius;
  // Driving needs positive slip (rim faster than the ground) to overcome Crr * m * g; with
  // C_s = 6 that slip is about Crr / C_s = 0.8 %.
  EXPECT_GT(rim, s.u);
  EXPECT_NEAR(s.u / rim, 1.0, 0.02);
  const KinematicVelocity k = kinematic_body_velocity(p, s.omega_left, s.omega_right);
  EXPECT_NEAR(s.u, k.u, 0.02 * k.u);
  EXPECT_EQ(s.r, 0.0);  // symmetric inputs: exactly straight
  EXPECT_EQ(s.y, 0.0);
  // Third gear is 4.3 km/h at 2200 rpm; the lightly loaded engine runs near high idle.
  EXPECT_GT(s.u, 1.15);
  EXPECT_LT(s.u, 1.40);
  EXPECT_NEAR(s.omega_engine, p.overall_ratio(3) * s.omega_left, 1e-9);
  EXPECT_DOUBLE_EQ(s.omega_left, s.omega_right);
  EXPECT_DOUBLE_EQ(s.omega_left, s.omega_shaft);
}

// Eq. 3.20 with Table 3.1 and the efficiency: Fx = eta Te Nt / r - ((Ie + It) Nt^2 + Iw) w' / r,
// where Iw also holds the drive-shaft inertia.
TEST(PowerTillerModel, DriveModelSatisfiesEquation320WhenLocked) {
  const PowerTillerParams p;
  State s;
  s.u = 0.6;  // accelerating from low speed: large slip, large traction
  const double nt = p.overall_ratio(3);
  s.omega_shaft = s.omega_left = s.omega_right = 200.0 / nt;
  s.omega_engine = 200.0;
  for (const bool left_engaged : {true, false}) {
    ActuatorCommand cmd = drive();
    cmd.left_clutch = left_engaged ? 1.0 : 0.0;
    const Evaluation e = evaluate(p, s, cmd);
    const double iw = p.drive_shaft_inertia + p.effective_wheel_inertia(left_engaged, true);
    const double wdot = e.derivative.omega_right;
    const double fx_locked = e.traction[1] + (left_engaged ? e.traction[0] : 0.0);
    const double fx_320 =
        p.transmission_efficiency * e.engine_torque * nt / p.wheel_radius -
        ((p.engine_inertia + p.transmission_inertia) * nt * nt + iw) * wdot / p.wheel_radius;
    EXPECT_NEAR(fx_locked, fx_320, 1e-9 * std::abs(fx_320) + 1e-9) << left_engaged;
    EXPECT_GT(fx_locked, 0.0);
    // Eq. 3.16: Tc = Te - Ie * alpha_e, and eq. 3.19: alpha_e = Nt * w'.
    EXPECT_NEAR(e.derivative.omega_engine, nt * wdot, 1e-12);
    EXPECT_NEAR(e.main_clutch_torque, e.engine_torque - p.engine_inertia * nt * wdot, 1e-12);
  }
}

struct TurnResult {
  double heading_change = 0.0;
  double min_wheel_speed_right = 1e9;
  double min_wheel_speed_left = 1e9;
};

TurnResult turn_for(double seconds, double left, double right, double brake) {
  PowerTillerModel model = cruising();
  const double theta0 = model.state().theta;
  ActuatorCommand cmd = drive();
  cmd.left_clutch = left;
  cmd.right_clutch = right;
  cmd.brake = brake;
  TurnResult out;
  for (const State& s : run(model, cmd, seconds)) {
    out.min_wheel_speed_left = std::min(out.min_wheel_speed_left, std::abs(s.omega_left));
    out.min_wheel_speed_right = std::min(out.min_wheel_speed_right, std::abs(s.omega_right));
  }
  out.heading_change = model.state().theta - theta0;
  return out;
}

// Thesis 3.1: "for right maneuvers ... engaging left clutch and disengaging right clutch".
TEST(SteeringClutchLogic, RightClutchOutTurnsRight) {
  const TurnResult t = turn_for(2.0, 1.0, 0.0, 0.0);
  EXPECT_LT(t.heading_change, -5.0 * kDeg);  // clockwise = right, theta CCW positive
}

TEST(SteeringClutchLogic, LeftClutchOutTurnsLeftAndMirrorsRight) {
  const TurnResult left = turn_for(2.0, 0.0, 1.0, 0.0);
  const TurnResult right = turn_for(2.0, 1.0, 0.0, 0.0);
  EXPECT_GT(left.heading_change, 5.0 * kDeg);
  EXPECT_NEAR(left.heading_change, -right.heading_change, 1e-9);
}

// Thesis 3.2: a released wheel "passively keeps moving with almost the same speed"; the disc brake
// stops it and makes the turn accurate (sharp).
TEST(SteeringClutchLogic, BrakeOnReleasedWheelStopsItAndSharpensTheTurn) {
  const TurnResult coast = turn_for(2.0, 1.0, 0.0, 0.0);
  const TurnResult braked = turn_for(2.0, 1.0, 0.0, 1.0);
  EXPECT_GT(coast.min_wheel_speed_right, 0.5 * cruising().state().omega_right);
  EXPECT_LT(braked.min_wheel_speed_right, 0.05);                 // [rad/s] wheel held almost still
  EXPECT_LT(braked.heading_change, 2.0 * coast.heading_change);  // both negative
  EXPECT_LT(braked.heading_change, -60.0 * kDeg);
}

TEST(SteeringClutchLogic, BrakeDoesNothingWhileBothSteeringClutchesAreEngaged) {
  PowerTillerModel a = cruising();
  PowerTillerModel b = cruising();
  ActuatorCommand cmd = drive();
  run(a, cmd, 2.0);
  cmd.brake = 1.0;
  run(b, cmd, 2.0);
  EXPECT_EQ(a.state(), b.state());
}

TEST(ValidationManoeuvre, HeadingAndStraightness) {
  const PowerTillerParams p;
  const Manoeuvre m = thesis_validation_manoeuvre();
  ASSERT_EQ(m.segments.size(), 3u);
  EXPECT_EQ(m.end_ns, 50'000'000'000);
  const auto stamps = regular_stamps(m.end_ns, 10'000'000);
  const auto states = sample_states(p, State{}, m.segments, stamps);
  auto at = [&](double t) { return states[static_cast<std::size_t>(std::lround(t * 100.0))]; };

  // Segment 1 (0-20 s): exactly straight along world X.
  for (std::size_t i = 0; i <= 2000; ++i) {
    ASSERT_EQ(states[i].theta, 0.0);
    ASSERT_EQ(states[i].y, 0.0);
  }
  EXPECT_GT(at(20.0).x, 23.0);  // about 1.29 m/s after a short take-off

  // Segment 2 (20-25 s): right clutch out turns right by a plausible amount.
  const double turn = at(25.0).theta - at(20.0).theta;
  EXPECT_LT(turn, -30.0 * kDeg);
  EXPECT_GT(turn, -120.0 * kDeg);
  for (std::size_t i = 2001; i <= 2500; ++i) ASSERT_LE(states[i].r, 0.0);

  // Segment 3 (25-50 s): once the yaw transient of the lock-up has died out (2 s), heading is
  // constant and the path is a straight line along that heading.
  const double heading = at(27.0).theta;
  EXPECT_NEAR(at(50.0).theta, heading, 0.01 * kDeg);
  const State& s0 = at(27.0);
  double max_lateral = 0.0;
  for (std::size_t i = 2700; i <= 5000; ++i) {
    const double dx = states[i].x - s0.x;
    const double dy = states[i].y - s0.y;
    max_lateral = std::max(max_lateral, std::abs(-std::sin(heading) * dx + std::cos(heading) * dy));
  }
  EXPECT_LT(max_lateral, 0.01);                             // [m] over about 30 m
  EXPECT_NEAR(at(50.0).theta, at(25.0).theta, 5.0 * kDeg);  // little heading added after 25 s
}

TEST(Dissipation, CoastingWithMainClutchOutDeceleratesAndStopsNeverReverses) {
  const PowerTillerParams p;
  PowerTillerModel model = cruising(p);
  ActuatorCommand cmd = drive();
  cmd.main_clutch = 0.0;
  double previous_u = model.state().u;
  double previous_energy = mechanical_energy(p, model.state(), cmd.gear) -
                           0.5 * p.engine_inertia * std::pow(model.state().omega_engine, 2);
  double min_u = previous_u;
  for (const State& s : run(model, cmd, 60.0)) {
    ASSERT_LE(s.u, previous_u + 1e-12);
    // Engine excluded: it is disconnected and its own throttle feeds it.
    const double energy = mechanical_energy(p, s, cmd.gear) -
                          0.5 * p.engine_inertia * s.omega_engine * s.omega_engine;
    ASSERT_LE(energy, previous_energy + 1e-9);
    previous_u = s.u;
    previous_energy = energy;
    min_u = std::min(min_u, s.u);
  }
  EXPECT_GE(min_u, 0.0);
  EXPECT_LT(model.state().u, 0.01);
  EXPECT_EQ(model.state().theta, 0.0);
}

TEST(Dissipation, ReleasedWheelsAndBrakeStopTheVehicle) {
  const PowerTillerParams p;
  PowerTillerModel model = cruising(p);
  const double x0 = model.state().x;
  ActuatorCommand cmd = drive();
  cmd.main_clutch = 0.0;
  cmd.left_clutch = 0.0;
  cmd.right_clutch = 0.0;
  cmd.brake = 1.0;
  double stop_time = -1.0;
  double min_u = 1e9;
  const auto states = run(model, cmd, 5.0);
  for (std::size_t i = 0; i < states.size(); ++i) {
    min_u = std::min(min_u, states[i].u);
    if (stop_time < 0.0 && std::abs(states[i].u) < 0.01) stop_time = 0.01 * (i + 1);
  }
  EXPECT_GT(stop_time, 0.0);
  EXPECT_LT(stop_time, 1.5);             // [s] from 1.29 m/s, tyre-limited near mu * g
  EXPECT_LT(model.state().x - x0, 1.5);  // [m]
  EXPECT_GT(min_u, -1e-3);
  EXPECT_LT(std::abs(model.state().u), 1e-3);
  EXPECT_LT(std::abs(model.state().omega_left), 1e-3);
}

TEST(Determinism, TwoRunsAreBitIdentical) {
  const Manoeuvre m = thesis_validation_manoeuvre();
  const auto stamps = regular_stamps(m.end_ns, 33'333'333);
  const auto a = sample_states({}, State{}, m.segments, stamps);
  const auto b = sample_states({}, State{}, m.segments, stamps);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i], b[i]) << i;
}

TEST(Resampling, RequestedStampsNeverPerturbTheTrajectory) {
  const Manoeuvre m = thesis_validation_manoeuvre();
  auto stamps = regular_stamps(m.end_ns, 33'333'333);  // 30 Hz, off the 1 ms grid
  stamps.push_back(m.end_ns);
  const auto dense = sample_states({}, State{}, m.segments, stamps);
  const auto sparse = sample_states({}, State{}, m.segments, {m.end_ns});
  EXPECT_EQ(dense.back(), sparse.back());
}

TEST(Resampling, OffGridStampIsExactNotInterpolated) {
  const PowerTillerParams p;
  const Manoeuvre m = thesis_validation_manoeuvre();
  const std::int64_t t = 21'234'567'891;  // mid-turn, between 1 ms grid points
  const auto sampled = sample_states(p, State{}, m.segments, {t})[0];
  // Reference: a model stepped straight to t with a 10x finer step.
  PowerTillerParams fine = p;
  fine.integration_step = 1e-4;
  const auto reference = sample_states(fine, State{}, m.segments, {t})[0];
  EXPECT_NEAR(sampled.theta, reference.theta, 1e-7);
  EXPECT_NEAR(sampled.x, reference.x, 1e-7);
  EXPECT_NEAR(sampled.y, reference.y, 1e-7);
  // And it lies between its grid neighbours (the path is monotone there).
  const auto around = sample_states(p, State{}, m.segments, {21'234'000'000, 21'235'000'000});
  EXPECT_LT(sampled.theta, around[0].theta);
  EXPECT_GT(sampled.theta, around[1].theta);
}

TEST(Resampling, RejectsUnsortedStamps) {
  const Manoeuvre m = thesis_validation_manoeuvre();
  EXPECT_THROW(sample_states({}, State{}, m.segments, {2, 1}), std::invalid_argument);
}

}  // namespace
}  // namespace furrow::sim
