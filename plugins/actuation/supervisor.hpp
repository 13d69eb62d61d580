// SPDX-License-Identifier: Apache-2.0
#pragma once
// The fail-safe rule of actuation.sink (docs/actuation.md, "Fail-safe"), as a plain state machine
// on one clock: nanoseconds of steady_clock in live mode, packet stamps in replay. The node feeds
// it events and asks it, once per frame period, what to send.
//
// - Start: latched safe, reason no_command.
// - A frame tick at t with no valid command within watchdog (t - last command > watchdog_ns)
//   latches safe, reason watchdog.
// - A degraded pose, an invalid command, a lost link (the node calls link_lost() when a write
//   fails and again when the port is back), a stalled line (line_stalled(), at every frame while
//   the line does not drain) latch safe with that reason; a later cause replaces the reason and
//   restarts the count below.
// - Latched safe clears once `clear_commands` consecutive valid commands have arrived after the
//   latch, each within watchdog of the previous one, none while the newest pose is degraded; with
//   `require_neutral` the first of them must have main clutch and throttle at 0. The frame of the
//   tick after the last of them carries the newest command.
// - shutdown() is final: safe, reason shutdown, whatever arrives later.
//
// No framework types. Not thread-safe: the node serialises calls.
#include <cstdint>

#include "actuation/frame.hpp"

namespace furrow::actuation {

struct SupervisorParams {
  std::int64_t watchdog_ns = 250'000'000;
  int clear_commands = 3;
  bool require_neutral = false;
  int min_gear = -2;
  int max_gear = 6;
};

// What one frame carries, and what changed on this tick (for the node's counters).
struct Decision {
  Command command;
  std::uint8_t flags = 0;
  Reason reason = Reason::kNone;
  bool watchdog_tripped = false;  // the watchdog latched since the previous tick
};

class Supervisor {
 public:
  explicit Supervisor(SupervisorParams p = {}) : p_(p) {}

  // Returns false (and latches invalid_command) for an invalid command.
  bool on_command(std::int64_t t, const Command& c);
  void on_pose(std::int64_t t, bool degraded);
  void link_lost();
  void line_stalled();
  void shutdown();
  Decision tick(std::int64_t t);

  bool latched() const { return latched_; }
  Reason reason() const { return reason_; }
  bool has_command() const { return have_command_; }
  int fresh_commands() const { return fresh_; }
  const SupervisorParams& params() const { return p_; }

 private:
  void latch(Reason r);

  SupervisorParams p_;
  bool latched_ = true;
  Reason reason_ = Reason::kNoCommand;
  bool shutdown_ = false;
  bool have_command_ = false;
  std::int64_t last_command_t_ = 0;
  Command last_command_;
  bool pose_degraded_ = false;
  int fresh_ = 0;
  bool pending_trip_ = false;  // on_command() saw the watchdog expire before a tick did
};

}  // namespace furrow::actuation
