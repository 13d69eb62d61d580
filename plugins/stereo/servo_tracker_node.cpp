// SPDX-License-Identifier: Apache-2.0
#include "stereo/servo_tracker_node.hpp"

#include <algorithm>
#include <cmath>

#include "furrow/plugin.hpp"

namespace furrow::stereo {

void ServoTrackerNode::declare(Contract<Params>& c) {
  c.summary("Keeps the tag centred by commanding the pan servo (Pololu Maestro over serial)")
      .description(
          "Control law with deadband and rate limit, search sweep after lost_frames, Maestro "
          "compact protocol Set Target (0x84, channel, low 7 bits, high 7 bits of the target in "
          "quarter-us) to `device` and/or the `dry_run` file. A missing or failing port is a "
          "warning and the serial_errors counter, never an error; while it is down the applied "
          "angle holds the last delivered one and `status` reports link_ok = 0.")
      .thesis("5.2")
      .example(
          "- id: tracker\n  type: stereo.servo_tracker\n  params: {device: /dev/ttyACM0, baud: 9600}\n"
          "  inputs: {tag: detect.tag}");
  c.input(kTag);
  c.output(kServo);
  c.output(kStatus);
  c.param(&Params::focal_px, "focal_px", "focal length, turns the pixel error into an angle").unit("px").min(1);
  c.param(&Params::cx_px, "cx_px", "image centre column the tag is kept at").unit("px");
  c.param(&Params::gain, "gain", "share of the angular error corrected per frame").range(0, 2);
  c.param(&Params::deadband, "deadband", "no new command while the tag is this close to the centre")
      .unit("rad").range(0, 0.5);
  c.param(&Params::max_rate, "max_rate", "rate limit of the commanded angle").unit("rad/s").range(0.01, 20);
  c.param(&Params::min_pan, "min_pan", "smallest commanded pan (pan 0 looks along world +y)").unit("rad").range(-M_PI, M_PI);
  c.param(&Params::max_pan, "max_pan", "largest commanded pan").unit("rad").range(-M_PI, M_PI);
  c.param(&Params::home_pan, "home_pan", "pan at start (the servo is assumed there)").unit("rad").range(-M_PI, M_PI);
  c.param(&Params::lost_frames, "lost_frames", "frames without the tag before the search sweep").range(0, 10000);
  c.param(&Params::sweep_rate, "sweep_rate", "search sweep speed").unit("rad/s").range(0.01, 20);
  c.param(&Params::frame_period, "frame_period", "time step of the first frame (thesis: 5 Hz)").unit("s").range(1e-3, 10);
  c.param(&Params::min_confidence, "min_confidence", "tags below this confidence count as not seen").range(0, 1);
  c.param(&Params::servo_time_constant, "servo_time_constant", "first-order lag of the servo model").unit("s").range(0, 10);
  c.param(&Params::servo_max_rate, "servo_max_rate", "top speed of the servo model").unit("rad/s").range(0.01, 100);
  c.param(&Params::device, "device", "serial port of the Maestro, e.g. /dev/ttyACM0; empty = none");
  c.param(&Params::baud, "baud", "serial baud rate (1200..230400 standard rates)").unit("Bd").range(1200, 230400);
  c.param(&Params::dry_run, "dry_run", "also write every frame to this file; empty = none");
  c.param(&Params::channel, "channel", "Maestro servo channel").range(0, 23);
  c.param(&Params::center_pulse_us, "center_pulse_us", "pulse width at pan = center_pan").unit("us").range(400, 2600);
  c.param(&Params::center_pan, "center_pan", "pan angle at center_pulse_us (default: the field diagonal)")
      .unit("rad").range(-M_PI, M_PI);
  c.param(&Params::us_per_rad, "us_per_rad", "pulse width change per radian (negative reverses)").unit("us/rad").range(-5000, 5000);
  c.param(&Params::min_pulse_us, "min_pulse_us", "pulse width limit").unit("us").range(0, 4095);
  c.param(&Params::max_pulse_us, "max_pulse_us", "pulse width limit").unit("us").range(0, 4095);
  c.param(&Params::reopen_frames, "reopen_frames", "retry opening a failed port every N frames (0 = never)").range(0, 100000);
}

TrackerParams ServoTrackerNode::tracker_params(const Params& p) {
  TrackerParams t;
  t.focal_px = p.focal_px;
  t.cx_px = p.cx_px;
  t.gain = p.gain;
  t.deadband_rad = p.deadband;
  t.max_rate_rad_s = p.max_rate;
  t.min_pan_rad = p.min_pan;
  t.max_pan_rad = p.max_pan;
  t.home_pan_rad = p.home_pan;
  t.lost_frames = p.lost_frames;
  t.sweep_rate_rad_s = p.sweep_rate;
  return t;
}

PulseMapping ServoTrackerNode::pulse_mapping(const Params& p) {
  PulseMapping m;
  m.center_us = p.center_pulse_us;
  m.center_rad = p.center_pan;
  m.us_per_rad = p.us_per_rad;
  m.min_us = p.min_pulse_us;
  m.max_us = p.max_pulse_us;
  return m;
}

ServoTrackerNode::ServoTrackerNode(const Params& p)
    : p_(p),
      tracker_(tracker_params(p)),
      servo_(ServoModelParams{p.servo_time_constant, p.servo_max_rate}, p.home_pan),
      mapping_(pulse_mapping(p)),
      delivered_(p.home_pan) {}

void ServoTrackerNode::try_open() {
  since_open_attempt_ = 0;
  std::string error;
  port_ = serial::open_serial_port(p_.device, p_.baud, &error);
  if (!port_) {
    ++errors_;
    ctx_->count("serial_errors");
    if (errors_ == 1 || errors_ % 100 == 0) {
      ctx_->warning(error + "; servo commands are not delivered, measurements flagged (status.link_ok = 0)");
    }
  }
}

Status ServoTrackerNode::open(Context& ctx) {
  ctx_ = &ctx;
  if (p_.min_pan >= p_.max_pan) return Status::error("parameter min_pan must be below max_pan");
  if (p_.min_pulse_us >= p_.max_pulse_us) return Status::error("parameter min_pulse_us must be below max_pulse_us");
  {
    // Pan limits the pulse range cannot reach would make the applied-angle model lie.
    const double a = mapping_.angle_rad(p_.min_pulse_us), b = mapping_.angle_rad(p_.max_pulse_us);
    const double lo = std::min(a, b), hi = std::max(a, b);
    if (p_.min_pan < lo - 1e-9 || p_.max_pan > hi + 1e-9) {
      ctx.warning("pan limits [" + format_param_value(p_.min_pan) + ", " +
                  format_param_value(p_.max_pan) + "] rad exceed what the pulse range reaches [" +
                  format_param_value(lo) + ", " + format_param_value(hi) +
                  "] rad; commands are clamped to the pulse range");
    }
  }
  if (!serial::is_supported_baud(p_.baud)) {
    return Status::error("parameter baud: " + std::to_string(p_.baud) + " is not a standard rate (" +
                         serial::supported_bauds() + ")");
  }
  if (!p_.dry_run.empty()) {
    std::string error;
    dry_ = serial::open_dry_run_file(ctx.resolve_path(p_.dry_run).string(), &error);
    if (!dry_) {
      ++errors_;
      ctx.count("serial_errors");
      ctx.warning(error);
    }
  }
  if (!p_.device.empty()) try_open();
  link_ok_ = (p_.device.empty() || port_) && (p_.dry_run.empty() || dry_);
  if (p_.device.empty() && p_.dry_run.empty()) {
    ctx.info("no device and no dry_run file: commands are only modelled");
  }
  return Status::ok();
}

bool ServoTrackerNode::send(double angle) {
  const auto frame = maestro_set_target(static_cast<std::uint8_t>(p_.channel), mapping_.pulse_us(angle));
  bool ok = true;
  if (!p_.device.empty()) {
    if (!port_ && p_.reopen_frames > 0 && ++since_open_attempt_ >= p_.reopen_frames) try_open();
    if (!port_) {
      ok = false;
    } else if (!port_->write(frame)) {
      ++errors_;
      ctx_->count("serial_errors");
      if (errors_ == 1 || errors_ % 100 == 0) {
        ctx_->warning(port_->last_error() + "; measurements flagged (status.link_ok = 0)");
      }
      port_.reset();  // reopened after reopen_frames
      ok = false;
    }
  }
  if (!p_.dry_run.empty()) {
    if (!dry_ || !dry_->write(frame)) {
      if (dry_) {
        ++errors_;
        ctx_->count("serial_errors");
        if (errors_ == 1 || errors_ % 100 == 0) ctx_->warning(dry_->last_error());
      }
      ok = false;
    }
  }
  return ok;
}

Status ServoTrackerNode::process(const InputSet& in, OutputSet& out) {
  const msg::TagObservation* tag = in.get(kTag);
  double dt = p_.frame_period;
  if (have_stamp_) dt = std::max(0.0, to_seconds(in.stamp() - last_stamp_));
  have_stamp_ = true;
  last_stamp_ = in.stamp();
  // The servo moved towards the last delivered target until this frame was taken.
  const double applied = servo_.step(delivered_, dt);
  std::optional<double> u;
  if (tag && tag->found && tag->confidence >= p_.min_confidence) {
    const bool matched = tag->disparity > 0.0 && std::isfinite(tag->left_px.x);
    const double col = matched ? 0.5 * (tag->left_px.x + tag->right_px.x) : tag->right_px.x;
    if (std::isfinite(col)) u = col;
  }
  const double command = tracker_.step(u, dt, applied);
  const bool delivered = send(command);
  if (delivered) delivered_ = mapping_.angle_rad(mapping_.pulse_us(command));
  link_ok_ = delivered;
  if (tracker_.sweeping()) ctx_->count("sweep_frames");
  out.emit(kServo, in.stamp(), msg::ServoCommand{command, applied});
  if (!link_ok_ || link_ok_ != reported_ok_) {
    msg::Diagnostics d;
    d.level = link_ok_ ? msg::Diagnostics::Level::kOk : msg::Diagnostics::Level::kWarn;
    d.source = "stereo.servo_tracker";
    d.message = link_ok_ ? "servo link ok" : "servo commands not delivered; pan angle is the last delivered";
    d.values["link_ok"] = link_ok_ ? 1.0 : 0.0;
    d.values["serial_errors"] = static_cast<double>(errors_);
    out.emit(kStatus, in.stamp(), std::move(d));
    reported_ok_ = link_ok_;
  }
  return Status::ok();
}

Status ServoTrackerNode::close(Context&) {
  port_.reset();
  dry_.reset();
  return Status::ok();
}

}  // namespace furrow::stereo

FURROW_REGISTER_NODE(furrow::stereo::ServoTrackerNode, "stereo.servo_tracker")
