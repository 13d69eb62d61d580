// SPDX-License-Identifier: Apache-2.0
// The fail-safe rule (plugins/actuation/supervisor.hpp) on a synthetic clock: start-up latch,
// watchdog at exactly watchdog_ns, clearing after clear_commands fresh commands, neutral re-arm,
// degraded pose, invalid commands, link loss, a gap breaking the chain, shutdown is final.
#include <gtest/gtest.h>

#include <cmath>

#include "actuation/supervisor.hpp"

namespace furrow::actuation {
namespace {

constexpr std::int64_t kMs = 1'000'000;

// left, right, main clutch, brake, throttle, gear
Command drive() { return Command{1.0, 1.0, 1.0, 0.0, 0.6, 2}; }
Command neutral() { return Command{1.0, 1.0, 0.0, 0.0, 0.0, 2}; }

SupervisorParams params(int clear = 3, bool neutral_first = false) {
  SupervisorParams p;
  p.watchdog_ns = 200 * kMs;
  p.clear_commands = clear;
  p.require_neutral = neutral_first;
  return p;
}

TEST(Supervisor, StartsLatchedAndClearsAfterFreshCommands) {
  Supervisor s(params());
  Decision d = s.tick(0);
  EXPECT_EQ(d.command, Command::safe());
  EXPECT_EQ(d.reason, Reason::kNoCommand);
  EXPECT_EQ(d.flags, flag::kSafe | flag::kLatched);
  s.on_command(10 * kMs, drive());
  s.on_command(20 * kMs, drive());
  EXPECT_TRUE(s.tick(25 * kMs).flags & flag::kSafe);  // 2 of 3
  s.on_command(30 * kMs, drive());
  d = s.tick(35 * kMs);
  EXPECT_EQ(d.command, drive());
  EXPECT_EQ(d.flags, 0);
  EXPECT_EQ(d.reason, Reason::kNone);
}

TEST(Supervisor, WatchdogTripsJustAfterTimeoutAndStaysLatched) {
  Supervisor s(params(1));
  s.on_command(0, drive());
  EXPECT_EQ(s.tick(200 * kMs).command, drive());  // exactly the timeout: still fine
  Decision d = s.tick(200 * kMs + 1);
  EXPECT_TRUE(d.watchdog_tripped);
  EXPECT_EQ(d.reason, Reason::kWatchdog);
  EXPECT_EQ(d.command, Command::safe());
  d = s.tick(900 * kMs);
  EXPECT_FALSE(d.watchdog_tripped);  // counted once
  EXPECT_EQ(d.reason, Reason::kWatchdog);
  s.on_command(901 * kMs, drive());  // one fresh command clears with clear_commands = 1
  EXPECT_EQ(s.tick(902 * kMs).command, drive());
}

TEST(Supervisor, AGapLongerThanTheWatchdogRestartsTheCount) {
  Supervisor s(params(3));
  s.on_command(0, drive());
  s.on_command(10 * kMs, drive());
  s.on_command(300 * kMs, drive());  // gap: counts as the first of a new chain
  s.on_command(310 * kMs, drive());
  EXPECT_TRUE(s.tick(315 * kMs).flags & flag::kSafe);
  s.on_command(320 * kMs, drive());
  EXPECT_EQ(s.tick(325 * kMs).command, drive());
  // A gap found by on_command before any tick is still reported as a watchdog trip.
  s.on_command(900 * kMs, drive());
  const Decision d = s.tick(901 * kMs);
  EXPECT_TRUE(d.watchdog_tripped);
  EXPECT_EQ(d.reason, Reason::kWatchdog);
}

TEST(Supervisor, NeutralRearm) {
  Supervisor s(params(2, true));
  for (int i = 0; i < 10; ++i) s.on_command(i * 10 * kMs, drive());
  EXPECT_EQ(s.tick(100 * kMs).reason, Reason::kNoCommand);  // driving commands never re-arm
  s.on_command(110 * kMs, neutral());
  s.on_command(120 * kMs, drive());
  EXPECT_EQ(s.tick(125 * kMs).command, drive());
}

TEST(Supervisor, DegradedPoseLatchesUntilAGoodPoseAndFreshCommands) {
  Supervisor s(params(2));
  s.on_command(0, drive());
  s.on_command(10 * kMs, drive());
  EXPECT_EQ(s.tick(15 * kMs).command, drive());
  s.on_pose(20 * kMs, true);
  for (int i = 3; i < 20; ++i) s.on_command(i * 10 * kMs, drive());  // not counted while degraded
  Decision d = s.tick(195 * kMs);
  EXPECT_EQ(d.reason, Reason::kDegradedPose);
  EXPECT_EQ(d.command, Command::safe());
  s.on_pose(200 * kMs, false);
  s.on_command(210 * kMs, drive());
  EXPECT_EQ(s.tick(215 * kMs).reason, Reason::kDegradedPose);
  s.on_command(220 * kMs, drive());
  EXPECT_EQ(s.tick(225 * kMs).command, drive());
}

TEST(Supervisor, InvalidCommandAndLinkLossLatch) {
  Supervisor s(params(1));
  s.on_command(0, drive());
  Command bad = drive();
  bad.throttle = std::nan("");
  EXPECT_FALSE(s.on_command(10 * kMs, bad));
  EXPECT_EQ(s.tick(15 * kMs).reason, Reason::kInvalidCommand);
  s.on_command(20 * kMs, drive());
  EXPECT_EQ(s.tick(25 * kMs).command, drive());
  s.link_lost();
  EXPECT_EQ(s.tick(30 * kMs).reason, Reason::kLinkLost);
  s.on_command(40 * kMs, drive());
  EXPECT_EQ(s.tick(45 * kMs).command, drive());
}

TEST(Supervisor, ShutdownIsFinal) {
  Supervisor s(params(1));
  s.on_command(0, drive());
  s.shutdown();
  for (int i = 1; i < 10; ++i) s.on_command(i * 10 * kMs, drive());
  s.on_pose(100 * kMs, true);
  const Decision d = s.tick(101 * kMs);
  EXPECT_EQ(d.reason, Reason::kShutdown);
  EXPECT_EQ(d.command, Command::safe());
}

}  // namespace
}  // namespace furrow::actuation
