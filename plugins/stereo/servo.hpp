// SPDX-License-Identifier: Apache-2.0
#pragma once
// Pan servo of the stereo station (thesis 5.2): the tracking control law, a model of the servo's
// motion and the Pololu Maestro "compact protocol" frame. The serial port / dry-run file the
// frames go to is furrow::serial::SerialLink (plugins/common/serial_link.hpp).
//
// Sign convention: pan is counter-clockwise about the world vertical (eq. 5.13). A tag right of
// the image centre lies clockwise of the optical axis, so the tracker decreases the pan angle.
//
// No framework types. Thread safety: one instance per station; all methods mutate state.
#include <cstdint>
#include <cmath>
#include <optional>
#include <vector>

namespace furrow::stereo {

// Pulse width <-> pan angle: pulse_us = center_us + us_per_rad * (angle - center_rad), clamped
// to [min_us, max_us]. Defaults: 1500 us looks along the field diagonal (pan -pi/4), 500 us/rad,
// so the Maestro's default limits 992..2000 us span pan -1.80 .. +0.22 rad, which covers the
// field (pan -pi/2 .. 0) with margin. Calibrate center_us / us_per_rad on the real platform.
struct PulseMapping {
  double center_us = 1500.0;
  double center_rad = -M_PI / 4;
  double us_per_rad = 500.0;
  double min_us = 992.0;   // Maestro default limits
  double max_us = 2000.0;
  double pulse_us(double angle_rad) const;
  double angle_rad(double pulse_us) const;
};

// Maestro compact protocol "Set Target": 0x84, channel, target & 0x7F, (target >> 7) & 0x7F,
// target in quarter-microseconds. Precondition: channel < 24 (checked: larger values are masked
// to 7 bits by the protocol, so callers validate first).
std::vector<std::uint8_t> maestro_set_target(std::uint8_t channel, double pulse_us);

struct TrackerParams {
  double focal_px = 700.0;  // to turn the pixel error into an angle
  double cx_px = 319.5;
  double gain = 0.6;             // share of the angular error corrected per frame
  double deadband_rad = 0.02;    // no command change while |error| is below this
  double max_rate_rad_s = 0.8;   // rate limit of the commanded angle
  double min_pan_rad = -M_PI / 2 - 0.1;
  double max_pan_rad = 0.1;
  double home_pan_rad = -M_PI / 4;  // at start and the sweep's centre
  int lost_frames = 5;           // frames without the tag before the search sweep starts
  double sweep_rate_rad_s = 0.5;  // speed of the search sweep
};

// One step of the tracking law. `tag_u` is the tag column (nullopt when not seen), dt the time
// since the previous step. Returns the new commanded angle.
class PanTracker {
 public:
  explicit PanTracker(TrackerParams params = {});
  double step(std::optional<double> tag_u, double dt_s, double applied_pan_rad);
  double command() const { return command_; }
  bool sweeping() const { return sweeping_; }
  int frames_lost() const { return lost_; }
  const TrackerParams& params() const { return params_; }

 private:
  TrackerParams params_;
  double command_;
  int lost_ = 0;
  bool sweeping_ = false;
  double sweep_dir_ = 1.0;
};

// First-order lag with a rate limit: the servo turns towards the target with time constant tau
// but never faster than max_rate.
struct ServoModelParams {
  double time_constant_s = 0.15;
  double max_rate_rad_s = 5.0;  // ~0.2 s / 60 deg, a standard hobby servo
};
class ServoModel {
 public:
  explicit ServoModel(ServoModelParams params = {}, double initial_rad = 0.0)
      : params_(params), angle_(initial_rad) {}
  double step(double target_rad, double dt_s);
  double angle() const { return angle_; }
  void reset(double angle_rad) { angle_ = angle_rad; }

 private:
  ServoModelParams params_;
  double angle_;
};

}  // namespace furrow::stereo
