// SPDX-License-Identifier: Apache-2.0
#include "fusion/lagged_ekf.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace furrow::fusion {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double det2(const Eigen::Matrix2d& m) { return m(0, 0) * m(1, 1) - m(0, 1) * m(1, 0); }

bool is_accepted_fix(Status status) {
  return status == Status::kOk || status == Status::kInitialized ||
         status == Status::kReinitialized;
}

}  // namespace

std::string LaggedEkfOptions::validate() const {
  std::string errors = ekf.validate();
  if (history_capacity < LaggedEkf::kMinHistoryCapacity) {
    errors +=
        "history_capacity must be >= " + std::to_string(LaggedEkf::kMinHistoryCapacity) + "\n";
  }
  if (history_window_ns <= 0) errors += "history_window_ns must be > 0\n";
  if (max_future_ns < 0) errors += "max_future_ns must be >= 0\n";
  const DiagnosticsOptions& d = diagnostics;
  if (!(d.max_position_sigma > 0.0)) errors += "max_position_sigma must be > 0\n";
  if (d.max_time_without_fix_ns <= 0) errors += "max_time_without_fix_ns must be > 0\n";
  if (d.nis_window < 1) errors += "nis_window must be >= 1\n";
  if (d.max_gate_rejections_since_fix < 0) {
    errors += "max_gate_rejections_since_fix must be >= 0\n";
  }
  if (!(d.nis_band_probability > 0.0 && d.nis_band_probability < 1.0)) {
    errors += "nis_band_probability must be in (0, 1)\n";
  }
  return errors;
}

LaggedEkf::LaggedEkf(const LaggedEkfOptions& options, std::shared_ptr<const Gate> gate)
    : options_(options),
      ekf_(options.ekf, std::move(gate)),
      history_(std::max(options.history_capacity, kMinHistoryCapacity)),
      nis_monitor_(std::max(options.diagnostics.nis_window, 1), 2,
                   options.diagnostics.nis_band_probability) {
  assert(options_.validate().empty());
  base_state_ = ekf_.state();
}

void LaggedEkf::set_start_time(std::int64_t stamp_ns) {
  assert(!has_time_ && history_.empty());
  start_time(stamp_ns);
}

void LaggedEkf::start_time(std::int64_t stamp_ns) {
  has_time_ = true;
  base_stamp_ = stamp_ns;
  odom_stamp_ = stamp_ns;
  base_fix_.valid = false;
  base_fix_.stamp_ns = stamp_ns;
  base_fix_.covariance = ekf_.state().covariance;
}

std::int64_t LaggedEkf::time_ns() const {
  if (history_.empty()) return odom_stamp_;
  return std::max(odom_stamp_, history_.back().stamp_ns);
}

std::int64_t LaggedEkf::oldest_time_ns() const { return base_stamp_; }

int LaggedEkf::upper_bound(std::int64_t stamp_ns) const {
  int lo = 0;
  int hi = history_.size();
  while (lo < hi) {
    const int mid = lo + (hi - lo) / 2;
    if (history_[mid].stamp_ns > stamp_ns) {
      hi = mid;
    } else {
      lo = mid + 1;
    }
  }
  return lo;
}

int LaggedEkf::pending_future() const {
  int count = 0;
  for (int i = history_.size() - 1; i >= 0 && history_[i].stamp_ns > odom_stamp_; --i) ++count;
  return count;
}

void LaggedEkf::drop_front() {
  const Entry& front = history_[0];
  base_state_ = front.posterior;
  base_stamp_ = front.stamp_ns;
  if (front.is_measurement && is_accepted_fix(front.status)) {
    base_fix_.valid = true;
    base_fix_.stamp_ns = front.stamp_ns;
    base_fix_.covariance = front.posterior.covariance;
    base_fix_.gate_rejections_after = 0;
  } else if (front.is_measurement && front.status == Status::kRejectedGate) {
    ++base_fix_.gate_rejections_after;
  }
  history_.pop_front();
}

void LaggedEkf::drop_expired() {
  const std::int64_t horizon = odom_stamp_ - options_.history_window_ns;
  while (!history_.empty() && history_[0].stamp_ns <= horizon) drop_front();
}

int LaggedEkf::replay(int from) {
  ekf_.set_state(from == 0 ? base_state_ : history_[from - 1].posterior);
  const int size = history_.size();
  for (int k = from; k < size; ++k) {
    Entry& e = history_[k];
    if (e.is_measurement) {
      const UpdateResult r = ekf_.update(e.measurement);
      if (e.processed && r.status != e.status) measurement_counters_.move(e.status, r.status);
      e.status = r.status;
      e.nis = r.nis;
      e.innovation = r.innovation;
    } else {
      const std::int64_t whole = e.original_end_ns - e.original_start_ns;
      const std::int64_t part = e.stamp_ns - e.start_ns;
      e.status = ekf_.predict(part == whole
                                  ? e.increment
                                  : scale_increment(e.increment, static_cast<double>(part) /
                                                                     static_cast<double>(whole)));
      e.nis = kNaN;
    }
    e.posterior = ekf_.state();
  }
  return size - from;
}

StepResult LaggedEkf::add_increment(std::int64_t stamp_ns, const OdometryIncrement& increment) {
  Status status = validate_increment(increment);
  bool first = false;
  if (status == Status::kOk) {
    if (!has_time_) {
      start_time(stamp_ns);
      first = true;
    } else if (stamp_ns <= odom_stamp_) {
      status = Status::kRejectedOutOfOrder;
    }
  }
  if (status != Status::kOk) {
    increment_counters_.add(status);
    return make_result(status, 0);
  }

  const std::int64_t start = first ? stamp_ns : odom_stamp_;
  // Entries after `start` are measurements ahead of the odometry; those before stamp_ns split
  // the increment.
  int j = upper_bound(start);
  int splits = 0;
  std::int64_t previous = start;
  for (int k = j; k < history_.size() && history_[k].stamp_ns < stamp_ns; ++k) {
    if (history_[k].stamp_ns > previous) ++splits;
    previous = history_[k].stamp_ns;
  }
  const int needed = splits + 1;
  while (history_.size() + needed > history_.capacity()) {
    assert(j > 0);  // guaranteed by kMinHistoryCapacity and kMaxPendingFuture
    drop_front();
    --j;
  }

  Entry part;
  part.is_measurement = false;
  part.original_start_ns = start;
  part.original_end_ns = stamp_ns;
  part.increment = increment;
  previous = start;
  int k = j;
  while (k < history_.size() && history_[k].stamp_ns < stamp_ns) {
    const std::int64_t split = history_[k].stamp_ns;
    if (split > previous) {
      part.start_ns = previous;
      part.stamp_ns = split;
      history_.insert(k, part);
      ++k;
      previous = split;
    }
    ++k;  // the measurement
  }
  part.start_ns = previous;
  part.stamp_ns = stamp_ns;
  history_.insert(k, part);
  const int last_part = k;

  odom_stamp_ = stamp_ns;
  const int replayed = replay(j);
  status = history_[last_part].status;
  history_[last_part].processed = true;
  increment_counters_.add(status);
  // Measurements this increment covers were applied provisionally: their exact-time outcome (the
  // one the state now uses) is final and reported here, and only it reaches the NIS monitor.
  std::array<SettledMeasurement, kMaxPendingFutureMeasurements> settled{};
  int settled_count = 0;
  for (int k = j; k < history_.size(); ++k) {  // at or before stamp_ns: covered (ties included)
    Entry& e = history_[k];
    if (e.stamp_ns > stamp_ns) break;
    if (!e.is_measurement || !e.pending) continue;
    e.pending = false;
    if (e.status == Status::kOk) nis_monitor_.add(e.nis);
    if (settled_count < kMaxPendingFutureMeasurements) {
      settled[settled_count++] = SettledMeasurement{e.stamp_ns, e.status, e.nis, e.innovation};
    }
  }
  drop_expired();
  StepResult result = make_result(status, replayed);
  result.settled = settled;
  result.settled_count = settled_count;
  return result;
}

std::vector<SettledMeasurement> LaggedEkf::pending_measurements() const {
  std::vector<SettledMeasurement> out;
  for (int k = 0; k < history_.size(); ++k) {
    const Entry& e = history_[k];
    if (e.is_measurement && e.pending) {
      out.push_back(SettledMeasurement{e.stamp_ns, e.status, e.nis, e.innovation});
    }
  }
  return out;
}

StepResult LaggedEkf::add_measurement(std::int64_t stamp_ns,
                                      const RangeBearingMeasurement& measurement) {
  Status status = validate_measurement(measurement);
  if (status == Status::kOk) {
    if (!has_time_) start_time(stamp_ns);
    if (stamp_ns < base_stamp_) {
      status = Status::kRejectedTooOld;
    } else if (stamp_ns > odom_stamp_ && (stamp_ns - odom_stamp_ > options_.max_future_ns ||
                                          pending_future() >= kMaxPendingFuture)) {
      status = Status::kRejectedFuture;
    }
  }
  int index = status == Status::kOk ? upper_bound(stamp_ns) : 0;
  bool split = false;
  if (status == Status::kOk) {
    split = index < history_.size() && !history_[index].is_measurement &&
            history_[index].start_ns < stamp_ns;
    const int drop = history_.size() + (split ? 2 : 1) - history_.capacity();
    if (drop > index) {
      status = Status::kRejectedTooOld;  // its place would fall out of the full ring
    } else {
      for (int d = 0; d < drop; ++d) drop_front();
      if (drop > 0) index -= drop;
    }
  }
  if (status != Status::kOk) {
    measurement_counters_.add(status);
    StepResult result = make_result(status, 0);
    result.nis = kNaN;
    return result;
  }

  Entry entry;
  entry.is_measurement = true;
  entry.pending = stamp_ns > odom_stamp_;
  entry.start_ns = stamp_ns;
  entry.stamp_ns = stamp_ns;
  entry.measurement = measurement;
  int position = index;
  if (split) {
    Entry second = history_[index];
    second.start_ns = stamp_ns;
    history_[index].stamp_ns = stamp_ns;
    history_.insert(index + 1, second);
    position = index + 1;
  }
  history_.insert(position, entry);

  const int replayed = replay(index);
  Entry& inserted = history_[position];
  inserted.processed = true;
  measurement_counters_.add(inserted.status);
  if (inserted.status == Status::kOk && !inserted.pending) nis_monitor_.add(inserted.nis);

  StepResult result = make_result(inserted.status, replayed);
  result.nis = inserted.nis;
  result.innovation = inserted.innovation;
  result.provisional = inserted.pending;
  return result;
}

LaggedEkf::FixRecord LaggedEkf::last_fix() const {
  int gated = 0;
  for (int i = history_.size() - 1; i >= 0; --i) {
    const Entry& e = history_[i];
    if (!e.is_measurement) continue;
    if (is_accepted_fix(e.status)) {
      FixRecord fix;
      fix.valid = true;
      fix.stamp_ns = e.stamp_ns;
      fix.covariance = e.posterior.covariance;
      fix.gate_rejections_after = gated;
      return fix;
    }
    if (e.status == Status::kRejectedGate) ++gated;
  }
  FixRecord fix = base_fix_;
  fix.gate_rejections_after += gated;
  return fix;
}

FusionDiagnostics LaggedEkf::diagnostics() const {
  FusionDiagnostics d;
  const EkfState& s = ekf_.state();
  const DiagnosticsOptions& o = options_.diagnostics;
  d.nis = nis_monitor_.consistency();
  d.initialized = s.initialized;
  d.degraded_reasons = kDegradedNone;
  const FixRecord fix = last_fix();
  d.has_fix = fix.valid;
  d.gate_rejections_since_fix = fix.gate_rejections_after;
  d.seconds_since_fix = has_time_ ? 1e-9 * static_cast<double>(time_ns() - fix.stamp_ns) : 0.0;
  if (!s.initialized) {
    d.position_sigma = std::numeric_limits<double>::infinity();
    d.heading_sigma = std::numeric_limits<double>::infinity();
    d.sqrt_det_position = std::numeric_limits<double>::infinity();
    d.sqrt_det_growth = kNaN;
    d.trace_growth = kNaN;
    d.degraded_reasons |= kDegradedNotInitialized;
  } else {
    const Eigen::Matrix2d p = s.covariance.topLeftCorner<2, 2>();
    const double half_trace = 0.5 * p.trace();
    const double max_eig = half_trace + std::hypot(0.5 * (p(0, 0) - p(1, 1)), p(0, 1));
    d.position_sigma = std::sqrt(std::max(max_eig, 0.0));
    d.heading_sigma = std::sqrt(std::max(s.covariance(2, 2), 0.0));
    d.sqrt_det_position = std::sqrt(std::max(det2(p), 0.0));
    const double det_fix = det2(fix.covariance.topLeftCorner<2, 2>());
    d.sqrt_det_growth = det_fix > 0.0 ? d.sqrt_det_position / std::sqrt(det_fix) : kNaN;
    d.trace_growth = s.covariance.trace() - fix.covariance.trace();
    if (d.position_sigma > o.max_position_sigma) d.degraded_reasons |= kDegradedPositionSigma;
  }
  if (has_time_ && time_ns() - fix.stamp_ns > o.max_time_without_fix_ns) {
    d.degraded_reasons |= kDegradedNoFix;
  }
  if (o.degrade_on_nis_too_high && d.nis.verdict == NisVerdict::kTooHigh) {
    d.degraded_reasons |= kDegradedNisTooHigh;
  }
  if (o.max_gate_rejections_since_fix > 0 &&
      d.gate_rejections_since_fix >= o.max_gate_rejections_since_fix) {
    d.degraded_reasons |= kDegradedGateStarved;
  }
  d.degraded = d.degraded_reasons != kDegradedNone;
  return d;
}

StepResult LaggedEkf::make_result(Status status, int replayed) const {
  StepResult result;
  result.status = status;
  result.stamp_ns = time_ns();
  result.state = ekf_.state();
  result.nis = kNaN;
  result.replayed = replayed;
  result.diagnostics = diagnostics();
  return result;
}

}  // namespace furrow::fusion
