// SPDX-License-Identifier: Apache-2.0
#include "stereo/servo.hpp"

#include <algorithm>
#include <cmath>

namespace furrow::stereo {

double PulseMapping::pulse_us(double angle) const {
  if (!std::isfinite(angle)) angle = 0.0;
  return std::clamp(center_us + us_per_rad * (angle - center_rad), min_us, max_us);
}
double PulseMapping::angle_rad(double pulse) const {
  return us_per_rad != 0.0 ? center_rad + (pulse - center_us) / us_per_rad : center_rad;
}

std::vector<std::uint8_t> maestro_set_target(std::uint8_t channel, double pulse_us) {
  const double q = std::isfinite(pulse_us) ? std::clamp(pulse_us * 4.0, 0.0, 16383.0) : 0.0;
  const auto target = static_cast<std::uint16_t>(std::lround(q));
  return {0x84, static_cast<std::uint8_t>(channel & 0x7F), static_cast<std::uint8_t>(target & 0x7F),
          static_cast<std::uint8_t>((target >> 7) & 0x7F)};
}

PanTracker::PanTracker(TrackerParams p) : params_(p), command_(p.home_pan_rad) {}

double PanTracker::step(std::optional<double> tag_u, double dt, double applied) {
  if (!std::isfinite(dt) || dt < 0.0) dt = 0.0;
  if (!std::isfinite(applied)) applied = command_;
  const double max_step = params_.max_rate_rad_s * dt;
  double target = command_;
  if (tag_u && std::isfinite(*tag_u)) {
    lost_ = 0;
    sweeping_ = false;
    // Angle of the tag off the optical axis; positive = right of centre = clockwise.
    const double err = std::atan2(*tag_u - params_.cx_px, params_.focal_px);
    // The image was taken at the applied angle, so the tag's direction is applied - err.
    if (std::abs(err) > params_.deadband_rad) target = applied - params_.gain * err;
  } else {
    ++lost_;
    if (lost_ > params_.lost_frames) {
      if (!sweeping_) {
        sweeping_ = true;
        // Sweep first towards the side with more room (the tag most likely left that way).
        sweep_dir_ = (params_.max_pan_rad - command_) > (command_ - params_.min_pan_rad) ? 1.0 : -1.0;
      }
      target = command_ + sweep_dir_ * params_.sweep_rate_rad_s * dt;
      if (target >= params_.max_pan_rad) {
        target = params_.max_pan_rad;
        sweep_dir_ = -1.0;
      } else if (target <= params_.min_pan_rad) {
        target = params_.min_pan_rad;
        sweep_dir_ = 1.0;
      }
      command_ = target;
      return command_;
    }
  }
  const double delta = std::clamp(target - command_, -max_step, max_step);
  command_ = std::clamp(command_ + delta, params_.min_pan_rad, params_.max_pan_rad);
  return command_;
}

double ServoModel::step(double target, double dt) {
  if (!std::isfinite(target) || !std::isfinite(dt) || dt <= 0.0) return angle_;
  const double tau = std::max(params_.time_constant_s, 1e-6);
  const double lag = (target - angle_) * (1.0 - std::exp(-dt / tau));
  const double max_step = params_.max_rate_rad_s * dt;
  angle_ += std::clamp(lag, -max_step, max_step);
  return angle_;
}

}  // namespace furrow::stereo
