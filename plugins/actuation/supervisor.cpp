// SPDX-License-Identifier: Apache-2.0
#include "actuation/supervisor.hpp"

namespace furrow::actuation {

void Supervisor::latch(Reason r) {
  if (shutdown_) return;
  latched_ = true;
  reason_ = r;
  fresh_ = 0;
}

bool Supervisor::on_command(std::int64_t t, const Command& c) {
  if (!is_valid_command(c, p_.min_gear, p_.max_gear)) {
    latch(Reason::kInvalidCommand);
    return false;
  }
  // A gap longer than the watchdog breaks the chain of fresh commands (the tick in between, if
  // any, has latched already; this covers a tick that has not run yet).
  const bool gap = have_command_ && t - last_command_t_ > p_.watchdog_ns;
  if (gap && !latched_) {
    latch(Reason::kWatchdog);
    pending_trip_ = true;
  }
  if (gap) fresh_ = 0;
  have_command_ = true;
  last_command_t_ = t;
  last_command_ = c;
  if (latched_ && !shutdown_) {
    const bool neutral = c.main_clutch == 0.0 && c.throttle == 0.0;
    if (pose_degraded_) {
      fresh_ = 0;
    } else if (fresh_ > 0 || !p_.require_neutral || neutral) {
      if (++fresh_ >= p_.clear_commands) {
        latched_ = false;
        reason_ = Reason::kNone;
        fresh_ = 0;
      }
    }
  }
  return true;
}

void Supervisor::on_pose(std::int64_t, bool degraded) {
  pose_degraded_ = degraded;
  if (degraded) latch(Reason::kDegradedPose);
}

void Supervisor::link_lost() { latch(Reason::kLinkLost); }

void Supervisor::line_stalled() { latch(Reason::kLineStalled); }

void Supervisor::shutdown() {
  latch(Reason::kShutdown);
  shutdown_ = true;
}

Decision Supervisor::tick(std::int64_t t) {
  Decision d;
  d.watchdog_tripped = pending_trip_;
  pending_trip_ = false;
  if (!latched_ && (!have_command_ || t - last_command_t_ > p_.watchdog_ns)) {
    latch(Reason::kWatchdog);
    d.watchdog_tripped = true;
  }
  if (latched_) {
    d.command = Command::safe();
    d.flags = flag::kSafe | flag::kLatched;
    d.reason = reason_;
  } else {
    d.command = last_command_;
  }
  return d;
}

}  // namespace furrow::actuation
