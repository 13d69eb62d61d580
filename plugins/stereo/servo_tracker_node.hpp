// SPDX-License-Identifier: Apache-2.0
#pragma once
// stereo.servo_tracker (thesis 5.2): keeps the tag near the image centre by commanding the pan
// servo of the stereo station over a serial link (Pololu Maestro compact protocol).
//
// Per tag observation: the servo model (first-order lag + rate limit) advances to the packet's
// stamp; the tag's angle off the optical axis, atan((u - cx) / f), outside the deadband moves the
// command towards it by `gain` (rate-limited); after `lost_frames` frames without the tag a search
// sweep runs between min_pan and max_pan. The command is sent as Maestro "Set Target"
// (0x84, channel, target & 0x7F, target >> 7 & 0x7F; target = pulse in quarter-microseconds,
// pulse_us = center_pulse_us + us_per_rad * (angle - center_pan) clamped to [min_pulse_us,
// max_pulse_us]) to
// `device` (termios raw 8N1 at `baud`) and/or appended to the `dry_run` file.
//
// A missing or failing port never stops the graph: a warning (first failure, then every 100th),
// the counter serial_errors, a retry every reopen_frames, and the measurements are flagged: the
// applied-angle model then holds the last angle actually delivered (the servo did not get the new
// target) and `status` carries a kWarn Diagnostics with values link_ok = 0 and serial_errors.
//
// Input `tag` TagObservation (right_px, or the mean column when matched). Outputs `servo`
// ServoCommand (pan_angle = new command, applied_pan_angle = estimated angle at this stamp, rad)
// and `status` Diagnostics (on every frame while the link is down, and when it changes).
//
//   - id: tracker
//     type: stereo.servo_tracker
//     params: {device: /dev/ttyACM0, baud: 9600, channel: 0}
//     inputs: {tag: detect.tag}
#include <cmath>
#include <memory>
#include <string>

#include "common/serial_link.hpp"
#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "stereo/servo.hpp"

namespace furrow::stereo {

class ServoTrackerNode : public Node {
 public:
  struct Params {
    double focal_px = 700.0;
    double cx_px = 319.5;
    double gain = 0.6;
    double deadband = 0.02;
    double max_rate = 0.8;
    double min_pan = -M_PI / 2 - 0.1;
    double max_pan = 0.1;
    double home_pan = -M_PI / 4;
    int lost_frames = 5;
    double sweep_rate = 0.5;
    double frame_period = 0.2;
    double min_confidence = 0.05;
    double servo_time_constant = 0.15;
    double servo_max_rate = 5.0;
    std::string device;
    int baud = 9600;
    std::string dry_run;
    int channel = 0;
    double center_pulse_us = 1500.0;
    double center_pan = -M_PI / 4;
    double us_per_rad = 500.0;
    double min_pulse_us = 992.0;
    double max_pulse_us = 2000.0;
    int reopen_frames = 25;
  };
  static constexpr Input<msg::TagObservation> kTag{"tag", "tag observation (found, right_px)"};
  static constexpr Output<msg::ServoCommand> kServo{
      "servo", "commanded pan angle and estimated applied angle at this stamp (rad)"};
  static constexpr Output<msg::Diagnostics> kStatus{
      "status", "serial link state: kWarn with link_ok = 0 while commands are not delivered"};

  static void declare(Contract<Params>& c);
  explicit ServoTrackerNode(const Params& p);
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;
  Status close(Context& ctx) override;

  static TrackerParams tracker_params(const Params& p);
  static PulseMapping pulse_mapping(const Params& p);
  bool link_ok() const { return link_ok_; }

 private:
  bool send(double angle);
  void try_open();

  Params p_;
  PanTracker tracker_;
  ServoModel servo_;
  PulseMapping mapping_;
  std::unique_ptr<serial::SerialLink> port_;
  std::unique_ptr<serial::SerialLink> dry_;
  Context* ctx_ = nullptr;
  bool link_ok_ = true;
  bool reported_ok_ = true;
  double delivered_ = 0.0;
  std::int64_t errors_ = 0;
  int since_open_attempt_ = 0;
  bool have_stamp_ = false;
  Timestamp last_stamp_ = 0;
};

}  // namespace furrow::stereo
