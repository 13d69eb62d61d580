// SPDX-License-Identifier: Apache-2.0
#pragma once
// EKF with a bounded history for delayed (lagged) measurements.
//
// The stereo station's fixes reach the filter later than the odometry (image transfer, stereo
// matching, a second computer). LaggedEkf keeps, in a preallocated ring, every input of the last
// `history_window_ns` (increments with their time interval, measurements with their stamp) in
// timestamp order, each with the filter state after it. A measurement is applied at its own
// timestamp: the filter rewinds to the state just before it, the odometry increment that spans
// the measurement time is split in proportion to time (dD, dtheta and Gamma scaled by the
// fraction, so the two parts add up to the whole), the measurement is applied, and every later
// input is replayed (the robot_localization scheme for lagged data).
//
// Time semantics (all stamps int64 ns on the sensor clock):
//  - add_increment(t, u): u covers (t_prev, t], t_prev = stamp of the previous increment (or of
//    set_start_time / the first input). The first increment without a start time covers [t, t].
//    Increments must arrive with strictly increasing stamps; otherwise kRejectedOutOfOrder.
//  - add_measurement(t, z): t >= oldest_time_ns() is inserted and applied at t; older is
//    kRejectedTooOld. A measurement newer than the latest increment ("future", e.g. delivered in
//    order between two odometry frames) is applied at once to the latest state (zero motion
//    assumed) and re-applied at its exact time when the increment covering it arrives, so
//    in-order and delayed delivery give the same estimate. At most kMaxPendingFuture of these,
//    none more than max_future_ns ahead (else kRejectedFuture). Its result is `provisional`:
//    the status and NIS the state ends up using are those of the exact-time update, reported in
//    the `settled` list of the add_increment() call whose increment covers it.
//  - Entries at or before (latest increment - history_window_ns) are dropped, as are the oldest
//    when the ring is full; so any measurement not older than the window is accepted provided the
//    window's inputs fit in history_capacity.
// Measurement statuses may change when a replay re-evaluates the gate; the measurement counters
// follow the latest outcome of each measurement. The NIS monitor sees each accepted
// measurement once, with the NIS of the update the state used: at once for a measurement at or
// behind the odometry, when it is settled for one ahead of it.
//
// Not synchronized (one instance per node, serial); no allocation after construction.
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "fusion/consistency.hpp"
#include "fusion/ekf.hpp"
#include "fusion/gate.hpp"

namespace furrow::fusion {

namespace detail {

// Fixed-capacity ring with O(distance to end) insertion; storage allocated once.
template <typename T>
class Ring {
 public:
  explicit Ring(int capacity) : storage_(static_cast<std::size_t>(capacity)) {}
  int capacity() const { return static_cast<int>(storage_.size()); }
  int size() const { return size_; }
  bool empty() const { return size_ == 0; }
  T& operator[](int i) { return storage_[slot(i)]; }
  const T& operator[](int i) const { return storage_[slot(i)]; }
  T& back() { return (*this)[size_ - 1]; }
  const T& back() const { return (*this)[size_ - 1]; }
  // Precondition: size() < capacity(), 0 <= index <= size().
  void insert(int index, const T& value) {
    for (int k = size_; k > index; --k) (*this)[k] = (*this)[k - 1];
    ++size_;
    (*this)[index] = value;
  }
  // Precondition: !empty().
  void pop_front() {
    head_ = (head_ + 1) % capacity();
    --size_;
  }
  void clear() {
    head_ = 0;
    size_ = 0;
  }

 private:
  std::size_t slot(int i) const { return static_cast<std::size_t>((head_ + i) % capacity()); }
  std::vector<T> storage_;
  int head_ = 0;
  int size_ = 0;
};

}  // namespace detail

// When the estimate should not be trusted by a controller (docs/fusion.md, "Degraded rule").
struct DiagnosticsOptions {
  double max_position_sigma = 1.0;                    // m, sqrt of largest eigenvalue of P_xy
  std::int64_t max_time_without_fix_ns = 5000000000;  // 5 s since the last accepted fix
  int nis_window = 50;                                // accepted fixes in the NIS mean
  double nis_band_probability = 0.95;                 // two-sided band of the mean
  bool degrade_on_nis_too_high = true;                // overconfident filter -> degraded
  // Gate starvation: this many fixes in a row rejected by the gate (0 disables the rule).
  int max_gate_rejections_since_fix = 10;
};

struct LaggedEkfOptions {
  EkfOptions ekf;
  int history_capacity = 512;                   // entries (increments, fixes, split parts); >= 64
  std::int64_t history_window_ns = 2000000000;  // 2 s of inputs kept for replay
  std::int64_t max_future_ns = 500000000;       // fix at most 0.5 s ahead of the odometry
  DiagnosticsOptions diagnostics;
  std::string validate() const;  // empty when valid, else one problem per line
};

// Bit flags of FusionDiagnostics::degraded_reasons.
enum DegradedReason : std::uint32_t {
  kDegradedNone = 0,
  kDegradedNotInitialized = 1u << 0,
  kDegradedPositionSigma = 1u << 1,  // position_sigma > max_position_sigma
  kDegradedNoFix = 1u << 2,          // no accepted fix for max_time_without_fix_ns
  kDegradedNisTooHigh = 1u << 3,     // full NIS window with mean above the band
  kDegradedGateStarved = 1u << 4,    // max_gate_rejections_since_fix fixes gated in a row
};

struct FusionDiagnostics {
  bool initialized = false;
  double position_sigma = 0.0;     // m, sqrt(max eigenvalue of P_xy); inf if not initialized
  double heading_sigma = 0.0;      // rad
  double sqrt_det_position = 0.0;  // m^2, sqrt(det P_xy): area of the 1-sigma ellipse / pi
  // Covariance growth since the last accepted fix (or since the start if none yet):
  double sqrt_det_growth = 1.0;       // sqrt_det_position now / right after that fix
  double trace_growth = 0.0;          // trace(P) now - trace(P) right after that fix
  bool has_fix = false;               // an accepted fix exists (in or before the history)
  double seconds_since_fix = 0.0;     // since the last accepted fix, or since the start
  int gate_rejections_since_fix = 0;  // fixes rejected by the gate after the last accepted one
  NisConsistency nis;
  bool degraded = true;
  std::uint32_t degraded_reasons = kDegradedNotInitialized;
};

// Measurements ahead of the odometry that may wait for their covering increment.
inline constexpr int kMaxPendingFutureMeasurements = 16;

// The final outcome of a measurement that was ahead of the odometry when it arrived: what its
// exact-time update (the state's) gave once the covering increment arrived.
struct SettledMeasurement {
  std::int64_t stamp_ns = 0;
  Status status = Status::kOk;
  double nis = 0.0;  // NaN if not computed
  Eigen::Vector2d innovation = Eigen::Vector2d::Zero();
};

// What every add_* call returns.
struct StepResult {
  Status status = Status::kOk;  // outcome of this input
  std::int64_t stamp_ns = 0;    // time of the estimate (latest input kept)
  EkfState state;               // pose [x, y, theta] + 3x3 covariance after this input
  double nis = 0.0;             // measurements: eq. 6.10 of this fix (NaN if not computed)
  Eigen::Vector2d innovation = Eigen::Vector2d::Zero();
  int replayed = 0;  // history entries re-processed by this call
  FusionDiagnostics diagnostics;
  // add_measurement: the measurement is ahead of the odometry; status and nis above are those of
  // the zero-motion update applied for now, its final outcome comes with the covering increment.
  bool provisional = false;
  // add_increment: the measurements this increment covered that were provisional, oldest first.
  std::array<SettledMeasurement, kMaxPendingFutureMeasurements> settled{};
  int settled_count = 0;
};

class LaggedEkf {
 public:
  static constexpr int kMaxPendingFuture = kMaxPendingFutureMeasurements;
  static constexpr int kMinHistoryCapacity = 64;

  // A null gate means ChiSquareGate(0.95). Precondition: options.validate().empty().
  explicit LaggedEkf(const LaggedEkfOptions& options = LaggedEkfOptions{},
                     std::shared_ptr<const Gate> gate = nullptr);

  // Sets the time origin: the first increment then covers (stamp_ns, t1].
  // Precondition: no input yet.
  void set_start_time(std::int64_t stamp_ns);
  // Precondition: gate != nullptr. Applies to later inputs and replays.
  void set_gate(std::shared_ptr<const Gate> gate) { ekf_.set_gate(std::move(gate)); }

  StepResult add_increment(std::int64_t stamp_ns, const OdometryIncrement& increment);
  StepResult add_measurement(std::int64_t stamp_ns, const RangeBearingMeasurement& measurement);

  const EkfState& state() const { return ekf_.state(); }
  std::int64_t time_ns() const;         // stamp of the estimate
  std::int64_t oldest_time_ns() const;  // older measurements are rejected
  int history_size() const { return history_.size(); }
  FusionDiagnostics diagnostics() const;
  const LaggedEkfOptions& options() const { return options_; }
  const Ekf& ekf() const { return ekf_; }
  // Per input: increments by the status of their processing; measurements by their latest outcome.
  const StatusCounters& increment_counters() const { return increment_counters_; }
  const StatusCounters& measurement_counters() const { return measurement_counters_; }
  // Measurements still provisional (ahead of the latest increment): their current outcomes,
  // oldest first. At the end of a run these are final (no increment will come).
  std::vector<SettledMeasurement> pending_measurements() const;

 private:
  struct Entry {
    bool is_measurement = false;
    bool processed = false;
    bool pending = false;  // measurement ahead of the odometry, not settled yet
    Status status = Status::kOk;
    std::int64_t start_ns = 0;           // increments: start of this (possibly split) part
    std::int64_t stamp_ns = 0;           // increments: end of this part; measurements: their time
    std::int64_t original_start_ns = 0;  // increments: interval of the whole increment
    std::int64_t original_end_ns = 0;
    OdometryIncrement increment;  // the whole increment
    RangeBearingMeasurement measurement;
    double nis = 0.0;
    Eigen::Vector2d innovation = Eigen::Vector2d::Zero();
    EkfState posterior;
  };
  struct FixRecord {
    bool valid = false;
    std::int64_t stamp_ns = 0;
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
    int gate_rejections_after = 0;  // kRejectedGate fixes after this one
  };

  void start_time(std::int64_t stamp_ns);
  int upper_bound(std::int64_t stamp_ns) const;  // first entry with stamp > stamp_ns
  int pending_future() const;
  void drop_front();
  void drop_expired();
  int replay(int from);
  FixRecord last_fix() const;
  StepResult make_result(Status status, int replayed) const;

  LaggedEkfOptions options_;
  Ekf ekf_;
  detail::Ring<Entry> history_;
  EkfState base_state_;  // state at base_stamp_, before the first entry
  bool has_time_ = false;
  std::int64_t base_stamp_ = 0;
  std::int64_t odom_stamp_ = 0;  // end of the latest increment
  FixRecord base_fix_;           // last accepted fix dropped from the history / the start
  NisMonitor nis_monitor_;
  StatusCounters increment_counters_;
  StatusCounters measurement_counters_;
};

}  // namespace furrow::fusion
