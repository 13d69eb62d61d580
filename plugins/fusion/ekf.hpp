// SPDX-License-Identifier: Apache-2.0
#pragma once
// Extended Kalman filter for the planar pose of the power tiller (thesis chapter 6).
//
// State q = [x, y, theta] in the world frame (eq. 6.1), covariance P (3x3).
// Time propagation (6.0.5, eq. 6.11) is driven by visual-odometry increments u = [dD, dtheta]:
//   q- = f(q+, u)                      eq. 6.1: x + dD cos(theta), y + dD sin(theta), theta +
//   dtheta P- = A P+ A^T + B Gamma B^T + Q     eq. 6.11 with A (eq. 6.2), B (eq. 6.3), Q
//   (eq. 6.7-6.8)
// Measurement update (6.0.6) with one range-bearing fix from the stereo station (eq. 6.4-6.6):
//   z = [range, bearing], h(q) = [|p - s|, atan2(y - y_s, x - x_s) - theta_s]
//   v = z - h(q-) (bearing wrapped to (-pi, pi]),  S = H P- H^T + R (eq. 6.9)
//   NIS = v^T S^-1 v (eq. 6.10) -> gate;  K = P- H^T S^-1 (eq. 6.12);  q+ = q- + K v (eq. 6.13)
//   P+ = (I - K H) P- (I - K H)^T + K R K^T, symmetrized (Joseph form of eq. 6.14; equal to
//   P- - K S K^T in exact arithmetic but stays symmetric positive definite in floating point).
//
// Component order: the thesis writes h = [bearing, range]; Furrow's RangeBearing message and this
// code use [range, bearing] everywhere (z, R, v, S, rows of H).
// The tag (red ball) is assumed to sit on the state's reference point (no lever arm).
//
// No heap allocation after construction; all types are fixed-size Eigen.
// Thread safety: an Ekf is not synchronized; use one instance per thread. The gate it holds is
// immutable and may be shared.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "furrow/angle.hpp"  // furrow::wrap_angle
#include "fusion/gate.hpp"

namespace furrow::fusion {

using Matrix23d = Eigen::Matrix<double, 2, 3>;
using Matrix32d = Eigen::Matrix<double, 3, 2>;

// Pose of the stereo station in the world; the bearing is measured from the station's x axis.
// The thesis puts the station at the origin with its x axis along the world x axis.
struct StationPose {
  double x = 0.0;      // m
  double y = 0.0;      // m
  double theta = 0.0;  // rad
};

// Odometry increment between two frames (the control input u of eq. 6.1).
struct OdometryIncrement {
  double d_distance = 0.0;  // dD, m, along the path
  double d_theta = 0.0;     // dtheta, rad
  // Gamma of eq. 6.11 over [dD, dtheta]; all zero when the odometry gives none (Q alone then).
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();
};

// One absolute fix from the stereo station (eq. 6.4).
struct RangeBearingMeasurement {
  double range = 0.0;                                    // m, >= 0
  double bearing = 0.0;                                  // rad, from the station's x axis
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();  // R over [range, bearing], must be SPD
  StationPose station;
};

// Coefficients of the process error model eq. 6.8 (Chenavier and Crowley):
//   Q11 = k_ss |dD cos(theta)|, Q22 = k_ss |dD sin(theta)|, Q33 = k_stheta |dD| + k_thetatheta
//   |dth|
// The thesis estimates them experimentally but does not print them. The defaults are the
// downward-camera KLT + ICR odometry's drift measured against ground truth on the simulator
// (docs/vo.md: 0.3 % of the distance and 0.2 deg after 10 m straight, 0.94 deg after a square
// loop's 2 pi turned), as the random walk that reaches those errors (docs/fusion.md "Noise
// model"). Characterize a real camera on its own recordings; graphs/tractor_live.yaml keeps the
// conservative real-ground values until then.
struct ProcessNoise {
  double k_ss = 1e-4;          // m^2 of position variance per m travelled (3.2 cm after 10 m)
  double k_stheta = 1.2e-6;    // rad^2 of heading variance per m travelled (0.2 deg after 10 m)
  double k_thetatheta = 4e-5;  // rad^2 of heading variance per rad turned (0.36 deg per rad)
};

enum class InitMode {
  kFromParameters,  // initial_pose / initial_covariance
  kFromFirstFix,    // first valid fix inverted to (x, y); heading from initial_heading
};

struct EkfOptions {
  ProcessNoise process_noise;
  InitMode init_mode = InitMode::kFromParameters;
  Eigen::Vector3d initial_pose = Eigen::Vector3d::Zero();  // [m, m, rad]
  // sigma 0.1 m, 0.1 m, 0.1 rad (fusion.ekf's initial_sigma gives the standard deviations).
  Eigen::Matrix3d initial_covariance = Eigen::Vector3d(0.1, 0.1, 0.1).cwiseAbs2().asDiagonal();
  // kFromFirstFix: the heading cannot be observed from one fix.
  double initial_heading = 0.0;        // rad
  double initial_heading_sigma = 0.5;  // rad
  // A fix with a measured or a predicted range below this is skipped: at the station the
  // bearing is undefined and the Jacobian's 1/r (eq. 6.6) unbounded, and the linearization needs
  // r well above the position sigma (a few cm when fixes come). No station fix is that close.
  double min_range = 0.1;  // m
  // Added to the fix-derived position covariance so it is never singular.
  double min_position_variance = 1e-8;  // m^2
  // Gate lock-out recovery: after this many fixes in a row rejected by the gate the filter is
  // taken to be lost (its prediction, not the station, is wrong: a gate that rejects everything
  // never recovers by itself) and restarts its position from the fix, keeping its heading with
  // at least initial_heading_sigma. 0 = never. 15 is what fusion.ekf always
  // used: it brought the phase-correlation field test back from 4.27 m to 1.47 m (docs/fusion.md).
  int reinit_after_gated = 15;
  std::string validate() const;         // empty when valid, else one problem per line
};

struct EkfState {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  bool initialized = false;
  int gated_in_a_row = 0;  // fixes rejected by the gate since the last accepted one
};

// Outcome of one input. Every value except kOk, kInitialized and kReinitialized leaves the state
// unchanged (kRejectedGate only counts itself in EkfState::gated_in_a_row).
enum class Status : std::uint8_t {
  kOk,                     // increment applied / measurement accepted
  kInitialized,            // measurement used to initialize the state (kFromFirstFix)
  kNotInitialized,         // no state yet (increment before the first fix): ignored
  kRejectedGate,           // failed the validation gate (eq. 6.10)
  kRejectedNonFinite,      // NaN or inf in the values, covariance or station pose
  kRejectedBadCovariance,  // covariance not symmetric, negative, or (R) not positive definite
  kRejectedNegativeRange,  // range < 0
  kSkippedSmallRange,      // measured or predicted range below min_range (at the station)
  kRejectedNumerical,      // S or P+ not positive definite or not finite
  kRejectedTooOld,         // LaggedEkf: older than the history
  kRejectedOutOfOrder,     // LaggedEkf: increment not newer than the previous one
  kRejectedFuture,         // LaggedEkf: further ahead of the odometry than allowed
  kReinitialized,          // gate lock-out: position restarted from this fix (reinit_after_gated)
};
inline constexpr int kStatusCount = 13;
std::string_view to_string(Status status);
inline bool is_rejection(Status status) {
  return status != Status::kOk && status != Status::kInitialized &&
         status != Status::kReinitialized && status != Status::kNotInitialized;
}

// How many inputs ended with each status.
class StatusCounters {
 public:
  void add(Status status) { ++counts_[static_cast<int>(status)]; }
  void move(Status from, Status to) {
    --counts_[static_cast<int>(from)];
    ++counts_[static_cast<int>(to)];
  }
  std::uint64_t count(Status status) const { return counts_[static_cast<int>(status)]; }
  std::uint64_t rejections() const;  // all is_rejection() statuses
  void clear() { counts_.fill(0); }

 private:
  std::array<std::uint64_t, kStatusCount> counts_{};
};

struct UpdateResult {
  Status status = Status::kRejectedNonFinite;
  Eigen::Vector2d innovation = Eigen::Vector2d::Zero();             // v, [m, rad]
  Eigen::Matrix2d innovation_covariance = Eigen::Matrix2d::Zero();  // S
  double nis = 0.0;  // eq. 6.10; NaN when not computed (invalid input, small range, init)
};

// --- Model functions (pure; the filter uses exactly these) ---------------------------------
// eq. 6.1, theta wrapped to (-pi, pi].
Eigen::Vector3d process_model(const Eigen::Vector3d& q, double d_distance, double d_theta);
// eq. 6.2: df/dq.
Eigen::Matrix3d process_jacobian_state(const Eigen::Vector3d& q, double d_distance);
// eq. 6.3: df/du.
Matrix32d process_jacobian_input(const Eigen::Vector3d& q);
// eq. 6.7-6.8 (diagonal).
Eigen::Matrix3d process_noise(const Eigen::Vector3d& q, double d_distance, double d_theta,
                              const ProcessNoise& coefficients);
// eq. 6.4 without noise: [range, bearing], bearing wrapped.
Eigen::Vector2d measurement_model(const Eigen::Vector3d& q, const StationPose& station);
// eq. 6.6 generalized to a station at (x_s, y_s): rows [range, bearing]. Precondition: q is not
// at the station.
Matrix23d measurement_jacobian(const Eigen::Vector3d& q, const StationPose& station);

// Input checks shared by Ekf and LaggedEkf: kOk or the rejection reason.
Status validate_increment(const OdometryIncrement& increment);
Status validate_measurement(const RangeBearingMeasurement& measurement);
// The same increment over a fraction of its interval: dD, dtheta and Gamma scaled by `fraction`
// (noise independent over time, so variances add up to the whole).
OdometryIncrement scale_increment(const OdometryIncrement& increment, double fraction);

class Ekf {
 public:
  // A null gate means ChiSquareGate(0.95). Precondition: options.validate().empty().
  explicit Ekf(const EkfOptions& options = EkfOptions{},
               std::shared_ptr<const Gate> gate = nullptr);

  const EkfOptions& options() const { return options_; }
  const Gate& gate() const { return *gate_; }
  // Precondition: gate != nullptr.
  void set_gate(std::shared_ptr<const Gate> gate);

  const EkfState& state() const { return state_; }
  // Restores a snapshot (used by LaggedEkf to rewind). Precondition: a state this Ekf produced.
  void set_state(const EkfState& state) { state_ = state; }
  // Back to the initial state of the options (uninitialized for kFromFirstFix).
  void reset();
  // Precondition: covariance symmetric positive definite.
  void reset(const Eigen::Vector3d& pose, const Eigen::Matrix3d& covariance);

  // Time propagation eq. 6.1, 6.11.
  Status predict(const OdometryIncrement& increment);
  // Measurement update eq. 6.9-6.14 with gating; initializes instead when kFromFirstFix and no
  // state yet.
  UpdateResult update(const RangeBearingMeasurement& measurement);
  // Inverts the fix: x = x_s + r cos(bearing + theta_s), y likewise; P_xy = J R J^T with
  // J = d(x, y)/d(r, bearing); heading and its sigma from the options, no cross-covariance.
  Status initialize_from_fix(const RangeBearingMeasurement& measurement);
  // Gate lock-out: position (and its covariance) from the fix as above, heading kept with its
  // variance raised to at least initial_heading_sigma^2. kReinitialized, or the failure.
  Status reinitialize_from_fix(const RangeBearingMeasurement& measurement);

  // Every call counted (including LaggedEkf replays; LaggedEkf keeps its own per-input counts).
  const StatusCounters& counters() const { return counters_; }
  void clear_counters() { counters_.clear(); }

 private:
  EkfOptions options_;
  std::shared_ptr<const Gate> gate_;
  EkfState state_;
  StatusCounters counters_;
};

}  // namespace furrow::fusion
