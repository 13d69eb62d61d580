// SPDX-License-Identifier: Apache-2.0
// actuation.sink through the harness: parameter errors, the replay (stamp clock) frames exactly,
// bit-identical across runs, and the live sender thread (clock: wall) against a pseudo-terminal:
// frames decode as sent, the watchdog fires within watchdog + one period + slack and the safe
// state keeps coming, a degraded pose latches until a good pose and fresh commands, the port
// disappearing (master closed: EIO) counts write_errors and, once a port is back, the first
// frames are the safe state. Upper time bounds are generous (loaded 2-core machine); what is
// asserted exactly is the order and the content of the frames.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <thread>

#include "actuation/actuation_sink_node.hpp"
#include "furrow/clock.hpp"
#include "furrow/testing.hpp"
#include "pty_peer.hpp"

namespace furrow::actuation {
namespace {

using testing::Clock;
using testing::PtyPeer;
using testing::Received;
using Harness = furrow::testing::NodeHarness<ActuationSinkNode>;
constexpr std::int64_t kMs = 1'000'000;

// left, right, main clutch, brake, throttle, gear
msg::ActuatorCommand drive_msg() { return msg::ActuatorCommand{1.0, 0.25, 1.0, 0.0, 0.5, 2}; }
Command drive() { return drive_msg(); }

std::filesystem::path tmp(const std::string& name) {
  const auto d =
      std::filesystem::temp_directory_path() / ("furrow_act_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d / name;
}

std::vector<std::uint8_t> read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string open_error(const std::string& params) {
  Harness h(params);
  const Status s = h.open();
  EXPECT_TRUE(s.is_error()) << params;
  return s.message();
}

TEST(ActuationSink, ParameterErrorsNameTheParameter) {
  const std::string dry = "dry_run: " + tmp("unused.bin").string() + "\n";
  EXPECT_NE(open_error(dry + "baud: 12345").find("parameter baud"), std::string::npos);
  EXPECT_NE(open_error("").find("device and dry_run"), std::string::npos);
  const std::string wd = open_error(dry + "period_ms: 50\nwatchdog_ms: 50");
  EXPECT_NE(wd.find("watchdog_ms"), std::string::npos);
  EXPECT_NE(wd.find("period_ms"), std::string::npos);
  const std::string va = open_error(dry + "period_ms: 50\nvalidity_ms: 60");
  EXPECT_NE(va.find("parameter validity_ms"), std::string::npos) << va;
  const std::string at = open_error(dry + "period_ms: 50\nack_timeout_ms: 50");
  EXPECT_NE(at.find("parameter ack_timeout_ms"), std::string::npos) << at;
  PtyPeer pty;
  const std::string slow =
      open_error("device: " + pty.slave_name() + "\nbaud: 1200\nperiod_ms: 50");
  EXPECT_NE(slow.find("parameter period_ms"), std::string::npos);
  EXPECT_NE(slow.find("1200"), std::string::npos);
  EXPECT_NE(open_error("device: /dev/furrow_no_such_port").find("/dev/furrow_no_such_port"),
            std::string::npos);
  EXPECT_NE(open_error("device: /dev/null").find("parameter device"), std::string::npos);
  try {
    Harness bad(dry + "clock: never");
    ADD_FAILURE() << "clock: never accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("clock"), std::string::npos) << e.what();
  }
}

// Replay: frames are due at stamps 0, 50, 100, ... ms and written once a later packet arrives.
// Commands every 20 ms up to 1000 ms, then one at 2000 ms and 2020..2100 ms.
std::vector<std::uint8_t> run_replay(const std::filesystem::path& file,
                                     std::vector<msg::ActuatorCommand>* sent) {
  Harness h("dry_run: " + file.string() +
            "\nperiod_ms: 50\nwatchdog_ms: 200\nclear_commands: 3\nclose_ms: 200");
  EXPECT_TRUE(h.open());
  std::vector<std::int64_t> stamps;
  for (int i = 0; i <= 50; ++i) stamps.push_back(i * 20 * kMs);
  for (int i = 0; i <= 5; ++i) stamps.push_back((2000 + 20 * i) * kMs);
  for (std::int64_t t : stamps) h.push(ActuationSinkNode::kCommand, t, drive_msg());
  EXPECT_TRUE(h.run());
  EXPECT_TRUE(h.close());
  *sent = h.values(ActuationSinkNode::kSent);
  EXPECT_EQ(h.counters().at("watchdog_trips"), 1);
  EXPECT_EQ(h.counters().at("frames_sent"), 46);
  EXPECT_EQ(h.counters().at("latch_clears"), 2);
  EXPECT_TRUE(h.warnings().size() == 1u) << "one warning: the watchdog trip";
  return read_file(file);
}

TEST(ActuationSink, ReplayFramesFollowStampsExactlyAndAreDeterministic) {
  std::vector<msg::ActuatorCommand> sent;
  const auto bytes = run_replay(tmp("replay.bin"), &sent);
  FrameDecoder dec;
  const auto frames = dec.push(bytes);
  EXPECT_EQ(dec.stats().crc_errors + dec.stats().bad_frames + dec.stats().skipped_bytes, 0);
  // Ticks 0..2050 ms (42, the last packet is at 2100) + close_ms / period = 4 closing frames.
  ASSERT_EQ(frames.size(), 46u);
  ASSERT_EQ(sent.size(), 42u);  // close() has no output
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].seq, i);
    const bool closing = i >= 42;
    const bool startup = i == 0;               // 1 of 3 fresh commands at tick 0
    const bool watchdog = i >= 25 && i <= 40;  // 1250 .. 2000 ms: > 200 ms after 1000 ms
    Reason want = Reason::kNone;
    if (startup) want = Reason::kNoCommand;
    if (watchdog) want = Reason::kWatchdog;
    if (closing) want = Reason::kShutdown;
    EXPECT_EQ(frames[i].reason, want) << "frame " << i;
    EXPECT_EQ(frames[i].command, want == Reason::kNone ? drive() : Command::safe()) << i;
    EXPECT_EQ(bool(frames[i].flags & flag::kClosing), closing) << i;
    if (i < sent.size()) {
      EXPECT_EQ(sent[i], frames[i].command) << i;
    }
  }
  // The same input gives the same bytes.
  std::vector<msg::ActuatorCommand> again;
  EXPECT_EQ(run_replay(tmp("replay2.bin"), &again), bytes);
}

TEST(ActuationSink, ReplayDegradedPoseAndInvalidCommandLatch) {
  Harness h("dry_run: " + tmp("degraded.bin").string() +
            "\nperiod_ms: 50\nwatchdog_ms: 200\nclear_commands: 2\nclose_ms: 50");
  ASSERT_TRUE(h.open());
  for (int i = 0; i <= 100; ++i) {
    const std::int64_t t = i * 10 * kMs;
    msg::ActuatorCommand c = drive_msg();
    if (i == 80) c.brake = std::nan("");
    h.push(ActuationSinkNode::kCommand, t, c);
    msg::Pose2D pose;
    pose.degraded = i >= 30 && i < 50;
    h.push(ActuationSinkNode::kPose, t + 5 * kMs, pose);
  }
  ASSERT_TRUE(h.run());
  ASSERT_TRUE(h.close());
  const auto frames = FrameDecoder().push(read_file(tmp("degraded.bin")));
  ASSERT_EQ(frames.size(), 22u);  // ticks 0..1000 ms (the last packet is at 1005) + 1 closing
  // Tick k at 50k ms: degraded from 305 ms (tick 7) until 2 commands after the good pose at
  // 505 ms (510, 520 -> tick 11 drives); the NaN at 800 ms latches tick 16 (810, 820 clear).
  for (std::size_t k = 0; k < frames.size(); ++k) {
    Reason want = Reason::kNone;
    if (k == 0) want = Reason::kNoCommand;
    if (k >= 7 && k <= 10) want = Reason::kDegradedPose;
    if (k == 16) want = Reason::kInvalidCommand;
    if (k == 21) want = Reason::kShutdown;
    EXPECT_EQ(frames[k].reason, want) << "tick " << k;
  }
  EXPECT_EQ(h.counters().at("invalid_commands"), 1);
  EXPECT_EQ(h.counters().at("degraded_poses"), 20);
}

TEST(ActuationSink, ReplayLongGapIsBounded) {
  Harness h("dry_run: " + tmp("gap.bin").string() +
            "\nperiod_ms: 50\nwatchdog_ms: 200\nclose_ms: 50");
  ASSERT_TRUE(h.open());
  for (int i = 0; i < 10; ++i) h.push(ActuationSinkNode::kCommand, i * 20 * kMs, drive_msg());
  h.push(ActuationSinkNode::kCommand, 3600'000 * kMs, drive_msg());  // an hour later
  ASSERT_TRUE(h.run());
  ASSERT_TRUE(h.close());
  const auto frames = FrameDecoder().push(read_file(tmp("gap.bin")));
  // Ticks k at 50k ms: 0..3 before the gap, then 10000 (k = 4..10003), the skip, the last one due
  // before the packet (k = 71999), and one closing frame.
  ASSERT_EQ(frames.size(), 4u + 10000u + 1u + 1u);
  EXPECT_EQ(h.counters().at("replay_frames_skipped"), 71999 - 10004);
  EXPECT_EQ(frames[7].reason, Reason::kNone);  // 350 ms: 170 ms after the last command
  for (std::size_t i = 8; i + 1 < frames.size(); ++i)
    EXPECT_EQ(frames[i].reason, Reason::kWatchdog) << i;
  EXPECT_EQ(frames.back().reason, Reason::kShutdown);
}

double since(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Pushes a command (and optionally a pose) now, through the harness, as a live graph would.
void push_now(Harness& h, std::int64_t& stamp, const msg::ActuatorCommand& c,
              const msg::Pose2D* pose = nullptr) {
  stamp += 10 * kMs;
  h.push(ActuationSinkNode::kCommand, stamp, c);
  if (pose) h.push(ActuationSinkNode::kPose, stamp, *pose);
  ASSERT_TRUE(h.run());
}

// Commands every 10 ms for `seconds`; returns when the last one had been taken.
Clock::time_point drive_for(Harness& h, std::int64_t& stamp, double seconds,
                            const msg::Pose2D* pose = nullptr) {
  const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(seconds));
  Clock::time_point last = Clock::now();
  for (;;) {
    push_now(h, stamp, drive_msg(), pose);
    last = Clock::now();
    if (last >= until) return last;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

constexpr double kSlack = 0.4;  // s; scheduling on a loaded machine

TEST(ActuationSinkLive, FramesDecodeAsSentAndTheWatchdogFiresAndHolds) {
  PtyPeer pty;
  const int period_ms = 20, watchdog_ms = 300;
  Harness h("device: " + pty.slave_name() +
            "\nbaud: 115200\nclock: wall\nperiod_ms: 20\nwatchdog_ms: 300\n"
            "clear_commands: 2\nclose_ms: 100");
  ASSERT_TRUE(h.open());
  std::int64_t stamp = 0;
  const auto last_command = drive_for(h, stamp, 0.5);
  // Wait until the watchdog must have fired, plus some frames.
  std::this_thread::sleep_for(std::chrono::milliseconds(watchdog_ms + 20 * period_ms));
  ASSERT_TRUE(h.close());
  const auto closed = Clock::now();
  ASSERT_TRUE(pty.wait_for(1, 5.0));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const auto got = pty.frames();
  ASSERT_GT(got.size(), 20u);
  EXPECT_EQ(pty.stats().crc_errors + pty.stats().bad_frames + pty.stats().skipped_bytes, 0);
  for (std::size_t i = 1; i < got.size(); ++i) {
    EXPECT_EQ(got[i].frame.seq, static_cast<std::uint16_t>(got[i - 1].frame.seq + 1))
        << "no frame lost";
  }
  EXPECT_EQ(got.front().frame.reason, Reason::kNoCommand);
  // Driving frames carry the command exactly as sent.
  std::size_t driving = 0;
  for (const auto& r : got) {
    if (r.frame.reason == Reason::kNone) {
      ++driving;
      EXPECT_EQ(r.frame.command, drive());
      EXPECT_EQ(r.frame.flags, 0);
    }
  }
  EXPECT_GT(driving, 5u);
  // The first watchdog frame after the last command: within watchdog + one period + slack, not
  // before the watchdog.
  std::size_t first = got.size();
  for (std::size_t i = 0; i < got.size(); ++i) {
    if (got[i].at > last_command && got[i].frame.reason == Reason::kWatchdog) {
      first = i;
      break;
    }
  }
  ASSERT_LT(first, got.size()) << "no watchdog frame";
  const double t = since(last_command, got[first].at);
  EXPECT_LE(t, (watchdog_ms + period_ms) / 1000.0 + kSlack);
  EXPECT_GE(t, watchdog_ms / 1000.0 - 0.05);  // never early (the bound allows for preemption)
  // From then on only the safe state, the last close_frames of them closing.
  for (std::size_t i = first; i < got.size(); ++i) {
    EXPECT_EQ(got[i].frame.command, Command::safe()) << i;
    EXPECT_TRUE(got[i].frame.flags & flag::kSafe);
  }
  ASSERT_GE(got.size() - first, 5u + 5u) << "kept sending the safe state";
  for (std::size_t i = got.size() - 5; i < got.size(); ++i) {
    EXPECT_EQ(got[i].frame.reason, Reason::kShutdown);
    EXPECT_TRUE(got[i].frame.flags & flag::kClosing);
    EXPECT_LE(got[i].at, closed + std::chrono::milliseconds(200));
  }
  EXPECT_FALSE(got[got.size() - 6].frame.flags & flag::kClosing);
  const auto& c = h.counters();
  EXPECT_GE(c.at("watchdog_trips"), 1);
  EXPECT_EQ(c.at("frames_sent"), static_cast<std::int64_t>(got.size()));
  std::int64_t safe = 0;
  for (const auto& r : got) safe += (r.frame.flags & flag::kSafe) ? 1 : 0;
  EXPECT_EQ(c.at("safe_frames"), safe);
  EXPECT_EQ(c.count("write_errors"), 0u);
  // `sent` carried the frames sent before the last input (the rest went out with no input after).
  EXPECT_GT(h.values(ActuationSinkNode::kSent).size(), 5u);
}

TEST(ActuationSinkLive, DegradedPoseEndsInTheSafeStateUntilGoodPoseAndFreshCommands) {
  PtyPeer pty;
  Harness h("device: " + pty.slave_name() +
            "\nbaud: 115200\nclock: wall\nperiod_ms: 20\nwatchdog_ms: 400\n"
            "clear_commands: 3\nclose_ms: 60");
  ASSERT_TRUE(h.open());
  std::int64_t stamp = 0;
  msg::Pose2D good, bad;
  bad.degraded = true;
  drive_for(h, stamp, 0.3, &good);
  const auto degraded_at = Clock::now();
  drive_for(h, stamp, 0.4, &bad);  // commands keep coming: still safe
  const auto recovered_at = Clock::now();
  drive_for(h, stamp, 0.3, &good);
  const auto end = Clock::now();
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  ASSERT_TRUE(h.close());
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const auto got = pty.frames();
  // Order: driving, then degraded_pose safe frames (from at most a period + slack after the
  // degraded pose, and for as long as it lasted), then driving again, then shutdown.
  std::size_t i = 0;
  // Start-up: no_command, then line_stalled until the receiver's first acknowledgement is read.
  while (i < got.size() && (got[i].frame.reason == Reason::kNoCommand ||
                            got[i].frame.reason == Reason::kLineStalled)) {
    ++i;
  }
  std::size_t drove = 0;
  while (i < got.size() && got[i].frame.reason == Reason::kNone) ++i, ++drove;
  EXPECT_GT(drove, 3u);
  ASSERT_LT(i, got.size());
  EXPECT_EQ(got[i].frame.reason, Reason::kDegradedPose);
  EXPECT_LE(since(degraded_at, got[i].at), 0.02 + kSlack);
  std::size_t safe = 0;
  while (i < got.size() && got[i].frame.reason == Reason::kDegradedPose) {
    EXPECT_EQ(got[i].frame.command, Command::safe());
    ++i, ++safe;
  }
  ASSERT_LT(i, got.size());
  EXPECT_GE(got[i - 1].at, recovered_at - std::chrono::milliseconds(40))
      << "safe for as long as the pose was degraded (within a period)";
  EXPECT_GT(safe, 5u);
  std::size_t again = 0;
  while (i < got.size() && got[i].frame.reason == Reason::kNone) {
    EXPECT_EQ(got[i].frame.command, drive());
    ++i, ++again;
  }
  EXPECT_GT(again, 3u) << "a good pose and fresh commands clear the latch";
  ASSERT_LT(i, got.size());
  EXPECT_LE(got[i].at, end + std::chrono::milliseconds(600));
  for (; i < got.size(); ++i) EXPECT_EQ(got[i].frame.command, Command::safe()) << i;
  EXPECT_EQ(got.back().frame.reason, Reason::kShutdown);
  EXPECT_GE(h.counters().at("degraded_poses"), 1);
}

TEST(ActuationSinkLive, PortDisappearsThenComesBackWithTheSafeState) {
  // The node opens a link that the test points at one pty, then at another (a USB-serial
  // adapter that drops off the bus and comes back).
  const auto link = tmp("ttyLINK");
  std::filesystem::remove(link);
  auto a = std::make_unique<PtyPeer>();
  std::filesystem::create_symlink(a->slave_name(), link);
  Harness h("device: " + link.string() +
            "\nbaud: 115200\nclock: wall\nperiod_ms: 20\nwatchdog_ms: 400\n"
            "clear_commands: 3\nreopen_ms: 100\nclose_ms: 100");
  ASSERT_TRUE(h.open());
  std::int64_t stamp = 0;
  drive_for(h, stamp, 0.3);
  a->close_master();  // writes now fail with EIO
  drive_for(h, stamp, 0.3);
  PtyPeer b;
  const auto tmp_link = link.string() + ".new";
  std::filesystem::remove(tmp_link);
  std::filesystem::create_symlink(b.slave_name(), tmp_link);
  std::filesystem::rename(tmp_link, link);  // atomically: the port is back
  ASSERT_TRUE(b.wait_for(1, 5.0)) << "reopened within reopen_ms (+ slack)";
  drive_for(h, stamp, 0.4);
  ASSERT_TRUE(h.close());
  std::this_thread::sleep_for(std::chrono::milliseconds(100));

  const auto before = a->frames();
  EXPECT_GT(before.size(), 3u);
  const auto got = b.frames();
  ASSERT_GT(got.size(), 10u);
  // Back: the safe state first, flagged link_lost, until fresh commands; driving; then shutdown.
  EXPECT_EQ(got.front().frame.reason, Reason::kLinkLost);
  EXPECT_EQ(got.front().frame.command, Command::safe());
  EXPECT_TRUE(got.front().frame.flags & flag::kLatched);
  bool drove = false;
  for (const auto& r : got) drove |= r.frame.reason == Reason::kNone;
  EXPECT_TRUE(drove);
  EXPECT_EQ(got.back().frame.reason, Reason::kShutdown);
  EXPECT_EQ(got.back().frame.command, Command::safe());
  const auto& c = h.counters();
  EXPECT_GE(c.at("write_errors"), 1);
  EXPECT_GE(c.at("reopens"), 1);
  EXPECT_FALSE(h.warnings().empty());
  EXPECT_NE(h.warnings()[0].find(link.string()), std::string::npos);
  std::filesystem::remove(link);
}

}  // namespace
}  // namespace furrow::actuation

namespace furrow::actuation {
namespace {

// send_on_command: a fresh command goes out at once, not at the next tick of a long period; with
// stamp_clock monotonic the stamp-to-wire latency of those frames is measured and reported.
TEST(ActuationSinkLive, FreshCommandsGoOutAtOnceAndTheirLatencyIsMeasured) {
  PtyPeer pty;
  Harness h("device: " + pty.slave_name() +
            "\nbaud: 115200\nclock: wall\nperiod_ms: 500\nwatchdog_ms: 2000\n"
            "clear_commands: 1\nclose_ms: 0\nstamp_clock: monotonic\nvalidity_ms: 1200\n"
            "ack_timeout_ms: 1000");
  ASSERT_TRUE(h.open());
  ASSERT_TRUE(pty.wait_for(1, 5.0));  // the no_command frame of open()
  std::vector<Clock::time_point> pushed;
  for (int i = 0; i < 5; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(120));
    pushed.push_back(Clock::now());
    h.push(ActuationSinkNode::kCommand, monotonic_ns(), drive_msg());
    ASSERT_TRUE(h.run());
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(h.close());
  ASSERT_TRUE(pty.wait_for(6, 5.0));
  const auto got = pty.frames();
  // Every command went out before the next one was pushed (120 ms apart; the period is 500 ms).
  for (std::size_t k = 0; k < pushed.size(); ++k) {
    bool out = false;
    for (const auto& r : got) {
      if (r.at >= pushed[k] && r.frame.reason == Reason::kNone &&
          (k + 1 == pushed.size() || r.at < pushed[k + 1])) {
        out = true;
        EXPECT_LT(since(pushed[k], r.at), 0.1 + kSlack);
      }
    }
    EXPECT_TRUE(out) << "command " << k << " waited for the period tick";
  }
  const auto& c = h.counters();
  ASSERT_EQ(c.count("latency_frames"), 1u);
  EXPECT_EQ(c.at("latency_frames"), 5);
  EXPECT_GE(c.at("latency_p50_us"), 0);
  EXPECT_LT(c.at("latency_p50_us"), 100000 + kSlack * 1e6);
  EXPECT_LE(c.at("latency_p50_us"), c.at("latency_p99_us"));
  EXPECT_LE(c.at("latency_p99_us"), c.at("latency_max_us"));
}

}  // namespace
}  // namespace furrow::actuation

namespace furrow::actuation {
namespace {

// Issue 17: the receiver stops reading for 2 s (a stalled serial line) while the controller keeps
// commanding. The sink notices (line_stalls, a warning naming the device), holds its frames
// instead of queueing them, and the receiver never applies a command that reached it late. The
// transmit time in every frame is this machine's CLOCK_MONOTONIC (ms), the clock the test reads
// arrival times on, so each frame's true age is known here.
TEST(ActuationSinkLive, StalledLineIsNoticedAndNoStaleCommandReachesTheVehicle) {
  PtyPeer pty;
  const int period_ms = 20, validity_ms = 200, ack_timeout_ms = 200;
  Harness h("device: " + pty.slave_name() +
            "\nbaud: 115200\nclock: wall\nperiod_ms: 20\nwatchdog_ms: 300\n"
            "clear_commands: 2\nclose_ms: 0\nvalidity_ms: 200\nack_timeout_ms: 200\n");
  ASSERT_TRUE(h.open());
  std::int64_t stamp = 0;
  // Drive until the receiver applies the commands (it settles for 0.5 s first; bounded).
  for (int i = 0; i < 2000 && pty.output_now().safe; ++i) drive_for(h, stamp, 0.01);
  ASSERT_FALSE(pty.output_now().safe) << "the receiver never drove";
  pty.pause();
  const auto paused_at = Clock::now();
  drive_for(h, stamp, 2.0);  // the controller keeps commanding while nothing is read
  pty.resume();
  const auto resumed_at = Clock::now();
  // Driving again once the line drains: bounded, not timed.
  bool drove_again = false;
  for (int i = 0; i < 2000 && !drove_again; ++i) {
    drive_for(h, stamp, 0.01);
    for (const auto& a : pty.applied()) {
      drove_again |= !a.output.safe && a.at_ns > testing::clock_ns(resumed_at);
    }
  }
  ASSERT_TRUE(h.close());
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_TRUE(drove_again) << "no driving after the line drained again";

  const auto got = pty.frames();
  auto age_ms = [](const Received& r) {
    return testing::clock_ns(r.at) / 1'000'000 - static_cast<std::int64_t>(r.frame.tx_ms);
  };
  // What waited in the line: at most the frames written before the stall was noticed (one
  // ack_timeout of them) and one safe probe per ack_timeout of the stall; not 2 s of frames.
  std::size_t late = 0, late_driving = 0;
  for (const auto& r : got) {
    if (age_ms(r) > validity_ms) {
      ++late;
      if (r.frame.reason == Reason::kNone) ++late_driving;
    }
  }
  // Frames go out at every fresh command (send_on_command; drive_for pushes one every 10 ms).
  const std::size_t before_noticed = ack_timeout_ms / std::min(period_ms, 10) + 2;
  EXPECT_LE(late_driving, before_noticed) << "driving frames of the stall were queued";
  EXPECT_LE(late, before_noticed + 2000 / ack_timeout_ms + 2);
  // The vehicle never applied a frame older than its validity.
  std::map<std::uint16_t, std::int64_t> age_of;
  for (const auto& r : got) age_of[r.frame.seq] = age_ms(r);
  std::size_t driving = 0;
  for (const auto& a : pty.applied()) {
    if (a.output.safe) continue;
    ++driving;
    ASSERT_TRUE(age_of.count(a.output.seq));
    EXPECT_LE(age_of[a.output.seq], validity_ms + 2) << "seq " << a.output.seq;
  }
  EXPECT_GE(driving, 2u);
  EXPECT_GE(pty.receiver_stats().stale_frames, 1) << "the stale frames reached the receiver";
  const auto& c = h.counters();
  EXPECT_GE(c.count("line_stalls") ? c.at("line_stalls") : 0, 1) << "the stall went unnoticed";
  EXPECT_GE(c.count("frames_held") ? c.at("frames_held") : 0, 20);
  EXPECT_GE(c.count("acks") ? c.at("acks") : 0, 20);
  bool warned = false;
  for (const auto& w : h.warnings()) {
    warned |= w.find(pty.slave_name()) != std::string::npos && w.find("stalled") != std::string::npos;
  }
  EXPECT_TRUE(warned);
  (void)paused_at;
}

// A receiver that never acknowledges (receive-only wiring) gets only the safe state from a sink
// with the default `ack: required`, and the sink says why; with `ack: off` it drives.
TEST(ActuationSinkLive, ReceiverWithoutAcksGetsOnlyTheSafeStateUnlessAckIsOff) {
  {
    PtyPeer pty(/*ack=*/false);
    Harness h("device: " + pty.slave_name() +
              "\nbaud: 115200\nclock: wall\nperiod_ms: 20\nwatchdog_ms: 300\n"
              "clear_commands: 2\nclose_ms: 0\nack_timeout_ms: 100\n");
    ASSERT_TRUE(h.open());
    std::int64_t stamp = 0;
    drive_for(h, stamp, 1.0);
    ASSERT_TRUE(h.close());
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const auto got = pty.frames();
    ASSERT_GE(got.size(), 2u);
    for (const auto& r : got) {
      EXPECT_EQ(r.frame.command, Command::safe()) << "seq " << r.frame.seq;
      EXPECT_TRUE(r.frame.flags & flag::kSafe);
    }
    EXPECT_EQ(h.counters().at("line_stalls"), 1);
    EXPECT_GT(h.counters().at("frames_held"), 10);
    bool said = false;
    for (const auto& w : h.warnings()) said |= w.find("ack: off") != std::string::npos;
    EXPECT_TRUE(said) << "the warning does not say how to run a receive-only receiver";
  }
  {
    PtyPeer pty(/*ack=*/false);
    Harness h("device: " + pty.slave_name() +
              "\nbaud: 115200\nclock: wall\nperiod_ms: 20\nwatchdog_ms: 300\n"
              "clear_commands: 2\nclose_ms: 0\nack: off\n");
    ASSERT_TRUE(h.open());
    std::int64_t stamp = 0;
    drive_for(h, stamp, 0.5);
    ASSERT_TRUE(h.close());
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::size_t driving = 0;
    for (const auto& r : pty.frames()) driving += r.frame.reason == Reason::kNone ? 1 : 0;
    EXPECT_GT(driving, 5u);
    EXPECT_EQ(h.counters().count("line_stalls"), 0u);
  }
}

}  // namespace
}  // namespace furrow::actuation
