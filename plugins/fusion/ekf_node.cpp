// SPDX-License-Identifier: Apache-2.0
#include "fusion/ekf_node.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "furrow/plugin.hpp"

namespace furrow::fusion {
namespace {

std::int64_t seconds_to_ns(double s) { return from_seconds(s); }

// Durations the options keep in ns are given in seconds.
constexpr ParamConverter<std::int64_t, double> kSeconds{
    [](const std::int64_t& ns) { return static_cast<double>(ns) / 1e9; },
    [](const double& s) { return seconds_to_ns(s); }};
constexpr ParamConverter<Eigen::Vector3d, std::vector<double>> kVector3{
    [](const Eigen::Vector3d& v) {
      return std::vector<double>{v(0), v(1), v(2)};
    },
    [](const std::vector<double>& v) { return Eigen::Vector3d(v[0], v[1], v[2]); }};
// A diagonal covariance given as its standard deviations.
constexpr ParamConverter<Eigen::Matrix3d, std::vector<double>> kSigmas{
    [](const Eigen::Matrix3d& c) {
      return std::vector<double>{std::sqrt(c(0, 0)), std::sqrt(c(1, 1)), std::sqrt(c(2, 2))};
    },
    [](const std::vector<double>& s) -> Eigen::Matrix3d {
      const Eigen::Vector3d sigma(s[0], s[1], s[2]);
      return sigma.cwiseProduct(sigma).asDiagonal();
    }};

const char* verdict_name(NisVerdict v) {
  switch (v) {
    case NisVerdict::kInsufficientData:
      return "insufficient_data";
    case NisVerdict::kConsistent:
      return "consistent";
    case NisVerdict::kTooLow:
      return "too_low";
    case NisVerdict::kTooHigh:
      return "too_high";
  }
  return "unknown";
}

std::string degraded_text(std::uint32_t reasons) {
  std::string s;
  auto add = [&](std::uint32_t flag, const char* name) {
    if (reasons & flag) s += (s.empty() ? "" : ", ") + std::string(name);
  };
  add(kDegradedNotInitialized, "not initialized");
  add(kDegradedPositionSigma, "position sigma too large");
  add(kDegradedNoFix, "no fix for too long");
  add(kDegradedNisTooHigh, "NIS above its band (overconfident)");
  add(kDegradedGateStarved, "fixes gated in a row");
  return s;
}

// Diagnostics carry only finite numbers.
void put(msg::Diagnostics& d, const char* key, double value) {
  if (std::isfinite(value)) d.values[key] = value;
}

}  // namespace

std::shared_ptr<const Gate> make_gate_from_params(const GateParams& p, std::string* error) {
  GateOptions o;
  if (!parse_gate_kind(p.gate, &o.kind)) {
    *error = "gate '" + p.gate + "' is not one of: none, chi_square, mahalanobis, range_residual";
    return nullptr;
  }
  o.probability = p.gate_probability;
  o.max_mahalanobis_distance = p.gate_max_mahalanobis;
  o.max_range_residual = p.gate_max_range_residual;
  const std::string problems = o.validate();
  if (!problems.empty()) {
    *error = problems;
    return nullptr;
  }
  return make_gate(o);
}

RangeBearingMeasurement to_measurement(const msg::RangeBearing& fix, const StationPose& station,
                                       bool station_from_message) {
  RangeBearingMeasurement m;
  m.range = fix.range;
  m.bearing = fix.bearing;
  m.covariance = fix.covariance;
  m.station = station_from_message ? StationPose{fix.station_x, fix.station_y, 0.0}
                                   // bearing is world-frame
                                   : station;
  return m;
}

OdometryIncrement to_increment(const msg::MotionIncrement& increment) {
  OdometryIncrement u;
  u.d_distance = increment.d_distance;
  u.d_theta = increment.d_theta;
  u.covariance = increment.covariance;
  return u;
}

const char* fix_counter_name(Status status) {
  switch (status) {
    case Status::kOk:
      return "accepted_fixes";
    case Status::kInitialized:
      return "initialized_from_fix";
    case Status::kReinitialized:
      return "reinitialized";
    case Status::kRejectedGate:
      return "gate_rejected";
    case Status::kRejectedNonFinite:
    case Status::kRejectedBadCovariance:
    case Status::kRejectedNegativeRange:
      return "bad_measurement";
    case Status::kSkippedSmallRange:
      return "small_range";
    case Status::kRejectedNumerical:
      return "numerical_rejected";
    case Status::kRejectedTooOld:
      return "too_old";
    case Status::kRejectedFuture:
      return "too_far_ahead";
    default:
      return "other_rejected";
  }
}

const char* increment_counter_name(Status status) {
  switch (status) {
    case Status::kOk:
      return "increments";
    case Status::kNotInitialized:
      return "not_initialized";
    case Status::kRejectedNonFinite:
    case Status::kRejectedBadCovariance:
      return "bad_increment";
    case Status::kRejectedOutOfOrder:
      return "out_of_order";
    default:
      return "other_rejected";
  }
}

void EkfNode::declare(Contract<Params>& c) {
  c.summary("EKF fusing odometry increments with stereo range-bearing fixes, gated, lag-aware");
  c.description(
      "Time propagation eq. 6.1-6.3, 6.7-6.8, 6.11 on every increment; measurement update "
      "eq. 6.4-6.6, 6.9, 6.12-6.14 on every fix that passes the validation gate (eq. 6.10). "
      "Fixes older than the filter time are applied at their stamp and later increments "
      "replayed; older than history_window they are rejected (counter too_old). The gate lives "
      "here, not in a separate node, so it always sees the prediction at the fix's own time, "
      "also in replay (a feedback edge would deliver it one epoch late). Counters: "
      "accepted_fixes, initialized_from_fix, reinitialized, gate_rejected, bad_measurement, no_fix, "
      "small_range, numerical_rejected, too_old, too_far_ahead, delayed_fixes, increments, "
      "not_initialized, bad_increment, out_of_order, blind_increments, degraded_poses, "
      "started_from_input, bad_start. See docs/fusion.md.");
  c.example(
      "- id: ekf\n"
      "  type: fusion.ekf\n"
      "  params: {gate: chi_square, gate_probability: 0.95, init: first_fix}\n"
      "  inputs: {increment: odometry.increment, fix: range_bearing.range}\n");
  c.thesis("6.0.1-6.0.6, eq. 6.1-6.14");
  c.input_policy(InputPolicy::kMerge);
  // `start` first: on equal stamps merge delivers lower input indexes first, and the dataset's
  // first groundtruth pose shares its stamp with the first increment.
  c.input(kStart);
  c.input(kIncrement);
  c.input(kFix);
  c.output(kPose);
  c.output(kNis);
  c.output(kDiagnostics);

  auto e = c.with(&Params::ekf);
  auto noise = e.with(&EkfOptions::process_noise);
  auto d = c.with(&Params::diagnostics);
  noise
      .param(&ProcessNoise::k_ss, "k_ss",
             "Kss of eq. 6.8: position variance added per metre driven")
      .unit("m^2/m")
      .range(0.0, 10.0);
  noise
      .param(&ProcessNoise::k_stheta, "k_stheta",
             "Kstheta of eq. 6.8: heading variance added per metre driven")
      .unit("rad^2/m")
      .range(0.0, 10.0);
  noise
      .param(&ProcessNoise::k_thetatheta, "k_thetatheta",
             "Kthetatheta of eq. 6.8: heading variance added per radian turned")
      .unit("rad^2/rad")
      .range(0.0, 10.0);

  c.param(&Params::station_x, "station_x", "stereo station x in the world (thesis: origin)")
      .unit("m")
      .range(-1e4, 1e4);
  c.param(&Params::station_y, "station_y", "stereo station y in the world")
      .unit("m")
      .range(-1e4, 1e4);
  c.param(&Params::station_theta, "station_theta",
          "world direction of bearing zero; keep 0 for stereo.range_bearing, whose bearing is "
          "already in the world frame")
      .unit("rad")
      .range(-M_PI, M_PI);
  c.param(&Params::station_source, "station_source",
          "params: station_x/y/theta above; message: station_x/y carried by each RangeBearing "
          "(bearing taken as world-frame)")
      .choices({"params", "message"});

  e.param(&EkfOptions::init_mode, "init",
          "params: start at initial_pose; first_fix: position from the first valid fix, heading "
          "initial_pose[2] (no pose is output before it)",
          {{"params", InitMode::kFromParameters}, {"first_fix", InitMode::kFromFirstFix}});
  e.param(&EkfOptions::initial_pose, "initial_pose",
          "initial [x, y, theta] (theta also for first_fix)", kVector3)
      .unit("m, m, rad")
      .size(3)
      .range(-1e4, 1e4);
  e.param(&EkfOptions::initial_covariance, "initial_sigma",
          "initial standard deviations [x, y, theta] (init: params); diagonal covariance", kSigmas)
      .unit("m, m, rad")
      .size(3)
      .range(1e-6, 1e3);
  e.param(&EkfOptions::initial_heading_sigma, "initial_heading_sigma",
          "heading standard deviation after a first_fix initialization")
      .unit("rad")
      .range(1e-6, 10.0);
  e.param(&EkfOptions::min_range, "min_range",
          "fixes whose measured or predicted range is below this are skipped (at the station "
          "the bearing is undefined, 1/r of eq. 6.6); counter small_range")
      .unit("m")
      .range(1e-6, 100.0);

  c.param(&Params::history_window_ns, "history_window",
          "how late a fix may arrive and still be applied at its stamp (older: too_old)", kSeconds)
      .unit("s")
      .range(0.01, 60.0);
  c.param(&Params::history_capacity, "history_capacity",
          "history entries kept (increments + fixes + splits); must hold history_window of inputs")
      .range(64, 100000);
  c.param(&Params::max_future_ns, "max_future",
          "how far a fix may lead the latest increment (more: too_far_ahead)", kSeconds)
      .unit("s")
      .range(0.0, 10.0);

  d.param(&DiagnosticsOptions::max_position_sigma, "max_position_sigma",
          "degraded when the largest position standard deviation exceeds this")
      .unit("m")
      .range(1e-6, 1e4);
  d.param(&DiagnosticsOptions::max_time_without_fix_ns, "max_time_without_fix",
          "degraded when no fix was accepted for this long", kSeconds)
      .unit("s")
      .range(0.001, 1e5);
  d.param(&DiagnosticsOptions::nis_window, "nis_window",
          "accepted fixes in the NIS consistency mean")
      .range(1, 100000);
  d.param(&DiagnosticsOptions::nis_band_probability, "nis_band_probability",
          "two-sided probability of the NIS consistency band")
      .range(0.5, 0.999999);
  d.param(&DiagnosticsOptions::degrade_on_nis_too_high, "degrade_on_nis_too_high",
          "degraded while a full NIS window's mean lies above its band (overconfident filter)");
  d.param(&DiagnosticsOptions::max_gate_rejections_since_fix, "max_gate_rejections",
          "degraded after this many fixes in a row rejected by the gate (0: never)")
      .range(0, 1000000);
  e.param(&EkfOptions::reinit_after_gated, "reinit_after_gated",
          "gate lock-out recovery: after this many fixes in a row rejected by the gate, restart "
          "the position from the fix (heading kept, sigma >= initial_heading_sigma); a gate that "
          "rejects everything never recovers alone (0: never; counter reinitialized)")
      .range(0, 1000000);

  declare_gate_params(c);
  c.param(&Params::blind_speed, "blind_speed",
          "increments without information (confidence 0, zero motion: odometry lost) are applied "
          "as zero motion with speed standard deviation this")
      .unit("m/s")
      .range(0.0, 100.0);
  c.param(&Params::blind_yaw_rate, "blind_yaw_rate",
          "the same for the heading of increments without information")
      .unit("rad/s")
      .range(0.0, 100.0);
  c.param(&Params::diagnostics_period, "diagnostics_period",
          "diagnostics also every this much odometry time (besides every fix and degraded change)")
      .unit("s")
      .range(0.001, 3600.0);
}

furrow::Status EkfNode::open(Context& ctx) {
  ctx_ = &ctx;
  std::string error;
  std::shared_ptr<const Gate> gate = make_gate_from_params(p_, &error);
  if (!gate) return furrow::Status::error(error);

  LaggedEkfOptions o = p_;  // slices off the gate and the node's own fields
  o.ekf.initial_heading = o.ekf.initial_pose(2);
  const std::string problems = o.validate();
  if (!problems.empty()) return furrow::Status::error("invalid parameters:\n" + problems);

  gate_ = gate;
  filter_ = std::make_unique<LaggedEkf>(o, gate_);
  moved_ = started_ = has_increment_ = false;
  station_ = StationPose{p_.station_x, p_.station_y, p_.station_theta};
  station_from_message_ = p_.station_source == "message";
  has_diagnostics_stamp_ = false;
  was_degraded_ = false;
  fixes_ = accepted_ = gate_rejected_ = other_rejected_ = replayed_ = 0;
  return furrow::Status::ok();
}

furrow::Status EkfNode::process(const InputSet& in, OutputSet& out) {
  if (const msg::MotionIncrement* inc = in.get(kIncrement)) {
    return on_increment(in.stamp(), *inc, out);
  }
  if (const msg::RangeBearing* fix = in.get(kFix)) return on_fix(in.stamp(), *fix, out);
  if (const msg::Pose2D* start = in.get(kStart)) on_start(*start);
  return furrow::Status::ok();
}

void EkfNode::on_start(const msg::Pose2D& start) {
  if (started_ || moved_) return;
  if (!std::isfinite(start.x) || !std::isfinite(start.y) || !std::isfinite(start.theta)) {
    ctx_->count("bad_start");
    return;
  }
  // Only zero-motion increments so far: restart the filter at the start pose, same time origin.
  LaggedEkfOptions o = p_;
  o.ekf.initial_pose = Eigen::Vector3d(start.x, start.y, wrap_angle(start.theta));
  o.ekf.initial_heading = o.ekf.initial_pose(2);
  if (o.ekf.init_mode == InitMode::kFromFirstFix) o.ekf.init_mode = InitMode::kFromParameters;
  filter_ = std::make_unique<LaggedEkf>(o, gate_);
  if (has_increment_) filter_->set_start_time(last_increment_);
  started_ = true;
  ctx_->count("started_from_input");
}

furrow::Status EkfNode::on_increment(Timestamp stamp, const msg::MotionIncrement& inc,
                                     OutputSet& out) {
  OdometryIncrement u = to_increment(inc);
  const bool blind = !(inc.confidence > 0.0) && inc.d_distance == 0.0 && inc.d_theta == 0.0 &&
                     inc.covariance.isZero(0.0);
  if (blind && has_increment_ && stamp > last_increment_) {
    // The odometry lost track: the vehicle may have moved, so the prediction must widen.
    const double dt = to_seconds(stamp - last_increment_);
    u.covariance =
        Eigen::Vector2d(std::pow(p_.blind_speed * dt, 2), std::pow(p_.blind_yaw_rate * dt, 2))
            .asDiagonal();
    ctx_->count("blind_increments");
  }
  const StepResult r = filter_->add_increment(stamp, u);
  // Fixes that were ahead of the odometry are final now: report what the state used, at their
  // stamps (older than this increment's, so before its pose).
  for (int i = 0; i < r.settled_count; ++i) {
    const SettledMeasurement& m = r.settled[i];
    report_fix(m.stamp_ns, m.status, m.nis, r.diagnostics, out);
  }
  if (r.status != Status::kRejectedOutOfOrder) {
    has_increment_ = true;
    last_increment_ = std::max(last_increment_, stamp);
  }
  if (inc.d_distance != 0.0 || inc.d_theta != 0.0) moved_ = true;
  ctx_->count(increment_counter_name(r.status));
  if (r.replayed > 1) replayed_ += r.replayed - 1;
  const FusionDiagnostics& d = r.diagnostics;
  if (r.status == Status::kRejectedOutOfOrder || !r.state.initialized) return furrow::Status::ok();

  msg::Pose2D pose;
  pose.x = r.state.mean(0);
  pose.y = r.state.mean(1);
  pose.theta = r.state.mean(2);
  pose.covariance = r.state.covariance;
  pose.degraded = d.degraded;
  if (pose.degraded) ctx_->count("degraded_poses");
  out.emit(kPose, stamp, pose);

  const bool period_due =
      !has_diagnostics_stamp_ || stamp - last_diagnostics_ >= seconds_to_ns(p_.diagnostics_period);
  if (period_due || d.degraded != was_degraded_) emit_diagnostics(stamp, d, out);
  return furrow::Status::ok();
}

furrow::Status EkfNode::on_fix(Timestamp stamp, const msg::RangeBearing& fix, OutputSet& out) {
  if (!fix.valid) {  // the station did not see the tag: not a measurement
    ctx_->count("no_fix");
    return furrow::Status::ok();
  }
  ++fixes_;
  moved_ = true;
  const bool delayed = stamp < filter_->time_ns();
  const StepResult r =
      filter_->add_measurement(stamp, to_measurement(fix, station_, station_from_message_));
  if (delayed && r.status != Status::kRejectedTooOld) ctx_->count("delayed_fixes");
  if (r.replayed > 1) replayed_ += r.replayed - 1;
  // Ahead of the odometry the filter applied it to the latest state for now; its outcome is
  // reported when the covering increment settles it (on_increment), so that the NIS, the
  // counters and the monitor are those of the update the state uses.
  if (!r.provisional) report_fix(stamp, r.status, r.nis, r.diagnostics, out);
  return furrow::Status::ok();
}

void EkfNode::count_fix(Status status) {
  ctx_->count(fix_counter_name(status));
  if (status == Status::kOk || status == Status::kInitialized || status == Status::kReinitialized) {
    ++accepted_;
  } else if (status == Status::kRejectedGate) {
    ++gate_rejected_;
  } else {
    ++other_rejected_;
  }
}

void EkfNode::report_fix(Timestamp stamp, Status status, double nis, const FusionDiagnostics& d,
                         OutputSet& out) {
  count_fix(status);
  if (std::isfinite(nis)) out.emit(kNis, stamp, msg::Scalar{nis});
  emit_diagnostics(stamp, d, out);
}

void EkfNode::emit_diagnostics(Timestamp stamp, const FusionDiagnostics& d, OutputSet& out) {
  has_diagnostics_stamp_ = true;
  last_diagnostics_ = stamp;
  was_degraded_ = d.degraded;

  msg::Diagnostics m;
  m.source = ctx_ ? ctx_->node_id() : "fusion.ekf";
  m.level = d.degraded ? msg::Diagnostics::Level::kWarn : msg::Diagnostics::Level::kOk;
  std::ostringstream text;
  text << (d.degraded ? "degraded: " + degraded_text(d.degraded_reasons) : std::string("ok"))
       << "; NIS " << verdict_name(d.nis.verdict);
  m.message = text.str();
  put(m, "degraded", d.degraded ? 1.0 : 0.0);
  put(m, "degraded_reasons", static_cast<double>(d.degraded_reasons));
  put(m, "position_sigma_m", d.position_sigma);
  put(m, "heading_sigma_rad", d.heading_sigma);
  put(m, "sqrt_det_position_m2", d.sqrt_det_position);
  put(m, "sqrt_det_growth", d.sqrt_det_growth);
  put(m, "trace_growth", d.trace_growth);
  put(m, "seconds_since_fix", d.seconds_since_fix);
  put(m, "gate_rejections_since_fix", d.gate_rejections_since_fix);
  put(m, "nis_mean", d.nis.mean);
  put(m, "nis_lower", d.nis.lower);
  put(m, "nis_upper", d.nis.upper);
  put(m, "nis_count", d.nis.count);
  put(m, "nis_verdict", static_cast<double>(d.nis.verdict));
  put(m, "fixes", static_cast<double>(fixes_));
  put(m, "accepted_fixes", static_cast<double>(accepted_));
  put(m, "gate_rejected", static_cast<double>(gate_rejected_));
  put(m, "other_rejected", static_cast<double>(other_rejected_));
  put(m, "replayed_entries", static_cast<double>(replayed_));
  out.emit(kDiagnostics, stamp, std::move(m));
}

furrow::Status EkfNode::close(Context& ctx) {
  // Fixes after the last increment: their provisional outcome is what the state kept. Counted
  // (no output can go out of close()).
  if (filter_) {
    for (const SettledMeasurement& m : filter_->pending_measurements()) count_fix(m.status);
  }
  if (filter_ && fixes_ > 0) {
    std::ostringstream s;
    s << fixes_ << " fixes: " << accepted_ << " accepted, " << gate_rejected_ << " gated ("
      << filter_->ekf().gate().name() << "), " << other_rejected_ << " rejected otherwise";
    ctx.info(s.str());
  }
  return furrow::Status::ok();
}

}  // namespace furrow::fusion

FURROW_REGISTER_NODE(furrow::fusion::EkfNode, "fusion.ekf")
