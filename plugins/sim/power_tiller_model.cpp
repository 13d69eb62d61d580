// SPDX-License-Identifier: Apache-2.0
#include "sim/power_tiller_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace furrow::sim {
namespace {

// Rotating parts of the power train (Figure 3.8), indices into the arrays below.
constexpr int kEngine = 0;
constexpr int kShaft = 1;
constexpr int kLeft = 2;
constexpr int kRight = 3;
constexpr int kParts = 4;

// Engagement at which a clutch is treated as locked (rigid), Table 3.1's "1 = engaged".
constexpr double kLockedEngagement = 1.0;
// Friction couplings are regularised with tanh(slip / width). The width is widened where a small
// inertia would make the coupling stiffer than |lambda| * h = kMaxStiffnessPerStep, which keeps
// the fixed-step RK4 well inside its stability limit (|lambda| * h < 2.78).
constexpr double kMaxStiffnessPerStep = 0.5;
// Width of the tanh that gives the engine drag its sign [rad/s].
constexpr double kEngineDragSlipSpeed = 1.0;

bool locked(double engagement) { return engagement >= kLockedEngagement; }

// Power-train topology for one command: which parts move rigidly with the drive shaft and at
// which ratio. The train is a star around the shaft, so only the shaft's group has more than one
// member; every other part is on its own.
struct Topology {
  double nt = 0.0;  // signed overall ratio engine / shaft (eq. 3.17 Nt), 0 in neutral
  double eta = 1.0;
  bool in_gear = false;
  std::array<double, kParts> inertia{};   // own inertia of each part
  std::array<bool, kParts> with_shaft{};  // member of the drive shaft's rigid group
  std::array<double, kParts> ratio{};     // part speed / shaft speed for members
  double group_inertia = 0.0;             // sum I_i k_i^2 (eq. 3.20 bracket with Table 3.1)

  Topology(const PowerTillerParams& p, const ActuatorCommand& cmd) {
    in_gear = cmd.gear != 0;
    nt = p.overall_ratio(cmd.gear);
    eta = p.transmission_efficiency;
    inertia[kEngine] = p.engine_inertia;
    // The transmission sits after the main clutch (eq. 3.17), so it turns with the drive shaft;
    // its inertia It is given on the engine side and reflects by Nt^2.
    inertia[kShaft] = p.drive_shaft_inertia + (in_gear ? p.transmission_inertia * nt * nt : 0.0);
    inertia[kLeft] = p.wheel_inertia_left;
    inertia[kRight] = p.wheel_inertia_right;
    with_shaft = {in_gear && locked(cmd.main_clutch), true, locked(cmd.left_clutch),
                  locked(cmd.right_clutch)};
    ratio = {nt, 1.0, 1.0, 1.0};
    // Table 3.1 is the wheel part of this sum: ILw, IRw, both or none depending on the clutches.
    group_inertia = inertia[kShaft] +
                    p.effective_wheel_inertia(with_shaft[kLeft], with_shaft[kRight]) +
                    (with_shaft[kEngine] ? inertia[kEngine] * nt * nt : 0.0);
  }

  // Inertia of the rigid body that part i belongs to, in part i's own speed units.
  double inertia_seen_by(int i) const {
    return with_shaft[i] ? group_inertia / (ratio[i] * ratio[i]) : inertia[i];
  }

  // Sets every member of the shaft's group to the speed that keeps their total angular momentum
  // (least squares in the inertia metric), which is also a no-op on already consistent speeds.
  void merge(std::array<double, kParts>& omega) const {
    double momentum = 0.0;
    for (int i = 0; i < kParts; ++i) {
      if (with_shaft[i]) momentum += inertia[i] * ratio[i] * omega[i];
    }
    const double shaft = momentum / group_inertia;
    for (int i = 0; i < kParts; ++i) {
      if (with_shaft[i]) omega[i] = ratio[i] * shaft;
    }
  }
};

std::array<double, kParts> part_speeds(const State& s) {
  return {s.omega_engine, s.omega_shaft, s.omega_left, s.omega_right};
}

void set_part_speeds(State& s, const std::array<double, kParts>& omega) {
  s.omega_engine = omega[kEngine];
  s.omega_shaft = omega[kShaft];
  s.omega_left = omega[kLeft];
  s.omega_right = omega[kRight];
}

// Regularised Coulomb friction torque of a clutch or brake carrying up to `capacity`, slipping at
// `slip` [rad/s]; `inverse_inertia` is the sum of 1/I seen across the element.
double friction_torque(double capacity, double slip, double width, double inverse_inertia,
                       double h) {
  if (capacity <= 0.0) return 0.0;
  const double stable_width = capacity * inverse_inertia * h / kMaxStiffnessPerStep;
  return capacity * std::tanh(slip / std::max(width, stable_width));
}

State add_scaled(const State& s, const State& d, double h) {
  State out;
  out.x = s.x + h * d.x;
  out.y = s.y + h * d.y;
  out.theta = s.theta + h * d.theta;
  out.u = s.u + h * d.u;
  out.v = s.v + h * d.v;
  out.r = s.r + h * d.r;
  out.omega_left = s.omega_left + h * d.omega_left;
  out.omega_right = s.omega_right + h * d.omega_right;
  out.omega_shaft = s.omega_shaft + h * d.omega_shaft;
  out.omega_engine = s.omega_engine + h * d.omega_engine;
  return out;
}

double rk4_combine(double y, double k1, double k2, double k3, double k4, double h) {
  return y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

bool finite(double x) { return std::isfinite(x); }

}  // namespace

bool State::operator==(const State& o) const {
  return x == o.x && y == o.y && theta == o.theta && u == o.u && v == o.v && r == o.r &&
         omega_left == o.omega_left && omega_right == o.omega_right &&
         omega_shaft == o.omega_shaft && omega_engine == o.omega_engine;
}

std::vector<std::string> PowerTillerParams::validate() const {
  std::vector<std::string> errors;
  auto positive = [&errors](const char* name, double value) {
    if (!(value > 0.0) || !finite(value)) {
      errors.push_back(std::string(name) + " must be > 0 (got " + std::to_string(value) + ")");
    }
  };
  auto non_negative = [&errors](const char* name, double value) {
    if (!(value >= 0.0) || !finite(value)) {
      errors.push_back(std::string(name) + " must be >= 0 (got " + std::to_string(value) + ")");
    }
  };
  positive("mass", mass);
  positive("yaw_inertia", yaw_inertia);
  positive("wheel_radius", wheel_radius);
  non_negative("cg_ahead_of_axle", cg_ahead_of_axle);
  positive("track_width", track_width);
  non_negative("rolling_resistance_coeff", rolling_resistance_coeff);
  positive("wheel_inertia_left", wheel_inertia_left);
  positive("wheel_inertia_right", wheel_inertia_right);
  positive("gravity", gravity);
  non_negative("engine_drag_torque", engine_drag_torque);
  non_negative("engine_drag_viscous", engine_drag_viscous);
  positive("engine_inertia", engine_inertia);
  non_negative("transmission_inertia", transmission_inertia);
  positive("drive_shaft_inertia", drive_shaft_inertia);
  positive("final_drive_ratio", final_drive_ratio);
  if (!(transmission_efficiency > 0.0 && transmission_efficiency <= 1.0)) {
    errors.push_back("transmission_efficiency must be in (0, 1]");
  }
  non_negative("main_clutch_capacity", main_clutch_capacity);
  positive("main_clutch_slip_speed", main_clutch_slip_speed);
  non_negative("steering_clutch_capacity", steering_clutch_capacity);
  positive("steering_clutch_slip_speed", steering_clutch_slip_speed);
  non_negative("brake_torque_max", brake_torque_max);
  positive("brake_slip_speed", brake_slip_speed);
  positive("traction_coeff_max", traction_coeff_max);
  positive("slip_stiffness", slip_stiffness);
  positive("cornering_stiffness", cornering_stiffness);
  positive("lateral_friction_coeff", lateral_friction_coeff);
  positive("slip_reference_speed", slip_reference_speed);
  positive("rolling_resistance_speed", rolling_resistance_speed);
  positive("integration_step", integration_step);
  if (engine_speed_table.size() < 2 || engine_speed_table.size() != engine_torque_table.size()) {
    errors.push_back("engine_speed_table and engine_torque_table must have the same size >= 2");
  } else {
    for (std::size_t i = 1; i < engine_speed_table.size(); ++i) {
      if (!(engine_speed_table[i] > engine_speed_table[i - 1])) {
        errors.push_back("engine_speed_table must be strictly increasing");
        break;
      }
    }
  }
  if (forward_gear_ratios.empty()) errors.push_back("forward_gear_ratios must not be empty");
  for (double g : forward_gear_ratios) positive("forward_gear_ratios[i]", g);
  for (double g : reverse_gear_ratios) positive("reverse_gear_ratios[i]", g);
  return errors;
}

bool PowerTillerParams::is_valid_gear(int gear) const {
  return gear >= -static_cast<int>(reverse_gear_ratios.size()) &&
         gear <= static_cast<int>(forward_gear_ratios.size());
}

double PowerTillerParams::overall_ratio(int gear) const {
  if (!is_valid_gear(gear)) throw std::invalid_argument("invalid gear " + std::to_string(gear));
  if (gear == 0) return 0.0;
  if (gear > 0) return forward_gear_ratios[static_cast<std::size_t>(gear - 1)] * final_drive_ratio;
  return -reverse_gear_ratios[static_cast<std::size_t>(-gear - 1)] * final_drive_ratio;
}

double PowerTillerParams::effective_wheel_inertia(bool left_engaged, bool right_engaged) const {
  // Table 3.1 row by row.
  return (left_engaged ? wheel_inertia_left : 0.0) + (right_engaged ? wheel_inertia_right : 0.0);
}

double PowerTillerParams::max_engine_torque(double engine_speed) const {
  const auto& w = engine_speed_table;
  const auto& t = engine_torque_table;
  if (engine_speed <= w.front()) return t.front();
  if (engine_speed >= w.back()) return t.back();
  const auto hi =
      static_cast<std::size_t>(std::upper_bound(w.begin(), w.end(), engine_speed) - w.begin());
  const std::size_t lo = hi - 1;
  const double a = (engine_speed - w[lo]) / (w[hi] - w[lo]);
  return t[lo] + a * (t[hi] - t[lo]);
}

std::vector<std::string> validate_command(const PowerTillerParams& params,
                                          const ActuatorCommand& cmd) {
  std::vector<std::string> errors;
  auto unit = [&errors](const char* name, double value) {
    if (!(value >= 0.0 && value <= 1.0)) {
      errors.push_back(std::string(name) + " must be in [0, 1] (got " + std::to_string(value) +
                       ")");
    }
  };
  unit("left_clutch", cmd.left_clutch);
  unit("right_clutch", cmd.right_clutch);
  unit("main_clutch", cmd.main_clutch);
  unit("brake", cmd.brake);
  unit("throttle", cmd.throttle);
  if (!params.is_valid_gear(cmd.gear)) {
    errors.push_back("gear must be in [-" + std::to_string(params.reverse_gear_ratios.size()) +
                     ", " + std::to_string(params.forward_gear_ratios.size()) + "] (got " +
                     std::to_string(cmd.gear) + ")");
  }
  return errors;
}

KinematicVelocity kinematic_body_velocity(const PowerTillerParams& p, double omega_left,
                                          double omega_right) {
  KinematicVelocity k;
  k.u = (omega_right + omega_left) * p.wheel_radius / 2.0;            // eq. 3.1
  k.r = (omega_right - omega_left) * p.wheel_radius / p.track_width;  // eq. 3.2
  k.v = (omega_right - omega_left) * p.cg_ahead_of_axle * p.wheel_radius / p.track_width;  // 3.3
  return k;
}

Evaluation evaluate(const PowerTillerParams& p, const State& s, const ActuatorCommand& cmd) {
  Evaluation e;
  const Topology topo(p, cmd);
  const double h = p.integration_step;
  const std::array<double, kParts> omega = part_speeds(s);

  // ---- Dynamic model (3.3.2): tyre forces at the two contact points ----
  // Contacts are Lf behind P, Tf/2 to each side; the caster carries no significant load.
  const double normal = p.mass * p.gravity / 2.0;  // Nf per wheel (eq. 3.11)
  const std::array<double, 2> contact_y = {p.track_width / 2.0, -p.track_width / 2.0};
  const std::array<double, 2> wheel_omega = {s.omega_left, s.omega_right};
  const double contact_x = -p.cg_ahead_of_axle;
  const double lateral_velocity = s.v + s.r * contact_x;  // same at both contacts
  double force_x = 0.0;
  double force_y = 0.0;
  double moment = 0.0;
  for (int i = 0; i < 2; ++i) {
    const double vx = s.u - s.r * contact_y[i];  // contact point's forward ground speed
    const double rim = wheel_omega[i] * p.wheel_radius;
    // Slip ratio with a floor on the denominator so it stays finite at standstill.
    const double scale = std::max({std::abs(rim), std::abs(vx), p.slip_reference_speed});
    e.slip[i] = (rim - vx) / scale;
    // Traction: linear at small slip with stiffness C_s * N, saturating at mu_x * N.
    e.traction[i] = p.traction_coeff_max * normal *
                    std::tanh(p.slip_stiffness * e.slip[i] / p.traction_coeff_max);
    // Rolling resistance Crr * Nf (eq. 3.11). The tanh gives it the sign of the motion and fades
    // it out at standstill, so it brakes the vehicle to rest but can never push it backwards.
    e.rolling[i] = p.rolling_resistance_coeff * normal * std::tanh(vx / p.rolling_resistance_speed);
    // Lateral force C_alpha * alpha (eq. 3.12), alpha the slip angle, saturating at mu_y * N.
    const double alpha =
        std::atan2(lateral_velocity, std::max(std::abs(vx), p.slip_reference_speed));
    const double limit = p.lateral_friction_coeff * normal;
    e.lateral[i] = -limit * std::tanh(p.cornering_stiffness * alpha / limit);

    const double fx = e.traction[i] - e.rolling[i];
    force_x += fx;
    force_y += e.lateral[i];
    moment += contact_x * e.lateral[i] - contact_y[i] * fx;
  }
  e.yaw_moment = moment;
  // Eq. 3.13-3.15 solved for the accelerations: m(u' - v r) = F1 + F2 - FS1 - FS2, etc.
  e.derivative.u = force_x / p.mass + s.v * s.r;
  e.derivative.v = force_y / p.mass - s.u * s.r;
  e.derivative.r = moment / p.yaw_inertia;

  // ---- Kinematic model (3.3.1): eq. 3.4-3.7 ----
  const double c = std::cos(s.theta);
  const double sn = std::sin(s.theta);
  e.derivative.x = c * s.u - sn * s.v;
  e.derivative.y = sn * s.u + c * s.v;
  e.derivative.theta = s.r;

  // ---- Drive model (3.3.3) ----
  // Engine: look-up table scaled by the throttle; a closed throttle leaves the motoring drag.
  const double drag = p.engine_drag_torque * std::tanh(s.omega_engine / kEngineDragSlipSpeed) +
                      p.engine_drag_viscous * s.omega_engine;
  e.engine_torque =
      cmd.throttle * p.max_engine_torque(s.omega_engine) - (1.0 - cmd.throttle) * drag;

  std::array<double, kParts> torque{};  // external torque on each part, locked couplings excluded
  torque[kEngine] = e.engine_torque;
  // Main clutch (eq. 3.16) when slipping: engine side torque Tc, shaft side eta * Nt * Tc.
  if (topo.in_gear && !topo.with_shaft[kEngine]) {
    const double inv = 1.0 / topo.inertia_seen_by(kEngine) +
                       topo.eta * topo.nt * topo.nt / topo.inertia_seen_by(kShaft);
    const double tc =
        friction_torque(cmd.main_clutch * p.main_clutch_capacity,
                        s.omega_engine - topo.nt * s.omega_shaft, p.main_clutch_slip_speed, inv, h);
    e.main_clutch_torque = tc;
    torque[kEngine] -= tc;
    torque[kShaft] += topo.eta * topo.nt * tc;
  }
  // Steering clutches and disc brakes per side (3.1, 3.2).
  const std::array<int, 2> wheel_part = {kLeft, kRight};
  const std::array<double, 2> side_clutch = {cmd.left_clutch, cmd.right_clutch};
  for (int i = 0; i < 2; ++i) {
    const int w = wheel_part[i];
    torque[w] -= e.traction[i] * p.wheel_radius;  // eq. 3.18: ground reaction on the wheel
    if (topo.with_shaft[w]) continue;             // locked: rigid with the shaft, no brake
    const double inv = 1.0 / topo.inertia_seen_by(w) + 1.0 / topo.inertia_seen_by(kShaft);
    const double tclutch =
        friction_torque(side_clutch[i] * p.steering_clutch_capacity, s.omega_shaft - omega[w],
                        p.steering_clutch_slip_speed, inv, h);
    torque[w] += tclutch;
    torque[kShaft] -= tclutch;
    e.brake_torque[i] =
        friction_torque(cmd.brake * (1.0 - side_clutch[i]) * p.brake_torque_max, omega[w],
                        p.brake_slip_speed, 1.0 / topo.inertia_seen_by(w), h);
    torque[w] -= e.brake_torque[i];
  }

  // Rigid group around the shaft: eq. 3.16-3.20 with Table 3.1's inertia, i.e.
  // (sum I_i k_i^2) * shaft' = eta * Nt * Te + (clutch torques) - (F1 + F2) Rt for what is locked.
  std::array<double, kParts> accel{};
  double generalized = 0.0;
  for (int i = 0; i < kParts; ++i) {
    if (!topo.with_shaft[i]) {
      accel[i] = torque[i] / topo.inertia[i];
    } else {
      generalized += topo.ratio[i] * (i == kEngine ? topo.eta : 1.0) * torque[i];
    }
  }
  const double shaft_accel = generalized / topo.group_inertia;
  for (int i = 0; i < kParts; ++i) {
    if (topo.with_shaft[i]) accel[i] = topo.ratio[i] * shaft_accel;
  }
  if (topo.with_shaft[kEngine]) {
    e.main_clutch_torque = e.engine_torque - topo.inertia[kEngine] * accel[kEngine];  // eq. 3.16
  }
  e.derivative.omega_engine = accel[kEngine];
  e.derivative.omega_shaft = accel[kShaft];
  e.derivative.omega_left = accel[kLeft];
  e.derivative.omega_right = accel[kRight];
  return e;
}

double mechanical_energy(const PowerTillerParams& p, const State& s, int gear) {
  const double nt = p.overall_ratio(gear);
  const double shaft_inertia = p.drive_shaft_inertia + p.transmission_inertia * nt * nt;
  return 0.5 * p.mass * (s.u * s.u + s.v * s.v) + 0.5 * p.yaw_inertia * s.r * s.r +
         0.5 * p.engine_inertia * s.omega_engine * s.omega_engine +
         0.5 * shaft_inertia * s.omega_shaft * s.omega_shaft +
         0.5 * p.wheel_inertia_left * s.omega_left * s.omega_left +
         0.5 * p.wheel_inertia_right * s.omega_right * s.omega_right;
}

PowerTillerModel::PowerTillerModel(PowerTillerParams params) : params_(std::move(params)) {
  const auto errors = params_.validate();
  if (!errors.empty()) {
    std::ostringstream msg;
    msg << "invalid PowerTillerParams:";
    for (const auto& err : errors) msg << "\n  " << err;
    throw std::invalid_argument(msg.str());
  }
}

void PowerTillerModel::reset(const State& state) { state_ = state; }

void PowerTillerModel::step(const ActuatorCommand& cmd, double dt) {
  if (!(dt >= 0.0) || !finite(dt)) {
    throw std::invalid_argument("PowerTillerModel::step: dt must be finite and >= 0");
  }
  const auto errors = validate_command(params_, cmd);
  if (!errors.empty()) {
    std::string msg = "PowerTillerModel::step: bad ActuatorCommand:";
    for (const auto& err : errors) msg += " " + err + ";";
    throw std::invalid_argument(msg);
  }
  if (dt == 0.0) return;
  // The relative tolerance absorbs dt values that are a whole number of steps up to rounding.
  const auto n = static_cast<long>(std::ceil(dt / params_.integration_step - 1e-9));
  const double h = dt / static_cast<double>(std::max(n, 1L));
  for (long i = 0; i < std::max(n, 1L); ++i) rk4(cmd, h);
}

void PowerTillerModel::rk4(const ActuatorCommand& cmd, double h) {
  const Topology topo(params_, cmd);
  auto omega = part_speeds(state_);
  topo.merge(omega);  // lock-up of newly engaged clutches; no-op otherwise
  set_part_speeds(state_, omega);

  const State& s = state_;
  const State k1 = evaluate(params_, s, cmd).derivative;
  const State k2 = evaluate(params_, add_scaled(s, k1, h / 2.0), cmd).derivative;
  const State k3 = evaluate(params_, add_scaled(s, k2, h / 2.0), cmd).derivative;
  const State k4 = evaluate(params_, add_scaled(s, k3, h), cmd).derivative;
  State n;
  n.x = rk4_combine(s.x, k1.x, k2.x, k3.x, k4.x, h);
  n.y = rk4_combine(s.y, k1.y, k2.y, k3.y, k4.y, h);
  n.theta = rk4_combine(s.theta, k1.theta, k2.theta, k3.theta, k4.theta, h);
  n.u = rk4_combine(s.u, k1.u, k2.u, k3.u, k4.u, h);
  n.v = rk4_combine(s.v, k1.v, k2.v, k3.v, k4.v, h);
  n.r = rk4_combine(s.r, k1.r, k2.r, k3.r, k4.r, h);
  n.omega_left =
      rk4_combine(s.omega_left, k1.omega_left, k2.omega_left, k3.omega_left, k4.omega_left, h);
  n.omega_right =
      rk4_combine(s.omega_right, k1.omega_right, k2.omega_right, k3.omega_right, k4.omega_right, h);
  n.omega_shaft =
      rk4_combine(s.omega_shaft, k1.omega_shaft, k2.omega_shaft, k3.omega_shaft, k4.omega_shaft, h);
  n.omega_engine = rk4_combine(s.omega_engine, k1.omega_engine, k2.omega_engine, k3.omega_engine,
                               k4.omega_engine, h);
  // Remove the rounding drift between rigidly coupled speeds.
  omega = part_speeds(n);
  topo.merge(omega);
  set_part_speeds(n, omega);
  state_ = n;
}

std::vector<State> sample_states(const PowerTillerParams& params, const State& initial,
                                 const std::vector<CommandSegment>& commands,
                                 const std::vector<std::int64_t>& stamps_ns) {
  for (std::size_t i = 1; i < commands.size(); ++i) {
    if (commands[i].start_ns < commands[i - 1].start_ns) {
      throw std::invalid_argument("sample_states: command segments must be sorted by start");
    }
  }
  for (std::size_t i = 0; i < stamps_ns.size(); ++i) {
    if (stamps_ns[i] < 0 || (i > 0 && stamps_ns[i] < stamps_ns[i - 1])) {
      throw std::invalid_argument("sample_states: stamps must be >= 0 and non-decreasing");
    }
  }
  PowerTillerModel model(params);
  model.reset(initial);
  const auto h_ns = static_cast<std::int64_t>(std::llround(params.integration_step * 1e9));
  if (h_ns <= 0) throw std::invalid_argument("sample_states: integration_step below 1 ns");

  constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();
  std::size_t next = 0;  // first segment not yet started
  ActuatorCommand cmd = initial_command();  // before the first segment
  std::int64_t t = 0;
  auto advance_commands = [&]() {
    while (next < commands.size() && commands[next].start_ns <= t) cmd = commands[next++].command;
  };
  std::vector<State> out;
  out.reserve(stamps_ns.size());
  for (const std::int64_t stamp : stamps_ns) {
    advance_commands();
    while (t < stamp) {
      const std::int64_t next_switch = next < commands.size() ? commands[next].start_ns : kNever;
      const std::int64_t t_next = std::min((t / h_ns + 1) * h_ns, next_switch);
      if (t_next > stamp) break;
      model.step(cmd, static_cast<double>(t_next - t) * 1e-9);
      t = t_next;
      advance_commands();
    }
    if (t == stamp) {
      out.push_back(model.state());
    } else {
      PowerTillerModel probe = model;  // off-grid stamp: exact partial step on a copy
      probe.step(cmd, static_cast<double>(stamp - t) * 1e-9);
      out.push_back(probe.state());
    }
  }
  return out;
}

}  // namespace furrow::sim
