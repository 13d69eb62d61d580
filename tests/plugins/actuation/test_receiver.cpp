// SPDX-License-Identifier: Apache-2.0
// The vehicle's rules (plugins/actuation/receiver.hpp) on an injected clock: fresh frames drive
// until exactly their validity runs out; frames that waited in a stalled line (issue 17: 20 s, 558
// frames) are never applied; a receiver starting into a backlog waits for fresh frames; safe
// frames apply at once; duplicates are ignored; a new session (or a sender rebooting with the
// same session number) settles first; clock drift within the bound is not taken for staleness;
// the receiver caps any frame's validity; the 32-bit millisecond clock wraps; every intact frame
// is acknowledged. No wall clock: every time below is given.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "actuation/receiver.hpp"

namespace furrow::actuation {
namespace {

constexpr std::int64_t kMs = 1'000'000;

Command drive() { return Command{1.0, 1.0, 1.0, 0.0, 0.7, 3}; }

// A sender: frames every `period_ms` of its clock, which reads `clock_offset_ms` more than the
// receiver's (plus drift), with `validity_ms`.
struct Sender {
  std::uint16_t session = 0x4321;
  std::uint16_t seq = 0;
  std::int64_t clock_offset_ms = 123456789;
  std::uint16_t validity_ms = 200;
  double drift = 0.0;  // sender clock rate - 1
  Frame at(std::int64_t receiver_ns, const Command& c = drive(), std::uint8_t flags = 0) {
    Frame f;
    f.seq = seq++;
    f.session = session;
    const double sender_ms = (receiver_ns / 1e6) * (1.0 + drift) + clock_offset_ms;
    f.tx_ms = static_cast<std::uint32_t>(static_cast<std::int64_t>(sender_ms));
    f.validity_ms = validity_ms;
    f.command = c;
    f.flags = flags;
    f.reason = (flags & flag::kSafe) ? Reason::kWatchdog : Reason::kNone;
    if (flags & flag::kSafe) f.command = Command::safe();
    return f;
  }
};

// Fresh frames every 50 ms with 5 ms of delivery from t = 0 until `until_ns`; returns the time of
// the last arrival.
std::int64_t drive_fresh(Receiver& r, Sender& s, std::int64_t from_ns, std::int64_t until_ns) {
  std::int64_t last = from_ns;
  for (std::int64_t t = from_ns; t < until_ns; t += 50 * kMs) {
    const Frame f = s.at(t);
    last = t + 5 * kMs;
    r.on_frame(last, f);
    r.tick(last);
  }
  return last;
}

TEST(Receiver, DrivesFreshFramesAndExpiresExactlyAtTheValidity) {
  Receiver r;
  Sender s;
  EXPECT_TRUE(r.output(0).safe);
  EXPECT_EQ(r.output(0).reason, ReceiverReason::kNoFrame);
  const std::int64_t last = drive_fresh(r, s, 0, 2000 * kMs);
  const ReceiverOutput now = r.output(last);
  ASSERT_FALSE(now.safe) << to_string(now.reason);
  EXPECT_EQ(now.command, drive());
  // Nothing more arrives (the sender was killed): driving until the last frame's transmit time
  // (on this clock, by the fastest delivery) + validity, i.e. its arrival + 200 ms, then safe.
  EXPECT_FALSE(r.output(last + 200 * kMs - 1).safe);
  EXPECT_TRUE(r.output(last + 200 * kMs).safe);
  EXPECT_EQ(r.output(last + 200 * kMs).reason, ReceiverReason::kExpired);
  EXPECT_EQ(r.tick(last + 200 * kMs).reason, ReceiverReason::kExpired);
  EXPECT_EQ(r.stats().expiries, 1);
  EXPECT_EQ(r.stats().stale_frames, 0);
  // It settled within settle_ns (500 ms) + a frame and drove from then on.
  EXPECT_GE(r.stats().applied, 2000 / 50 - 12);
  EXPECT_EQ(r.stats().sessions, 1);
}

// Issue 17's field fault: the receiver stops reading for 20 s; 558 frames, all driving, queue in
// the line and then arrive one after the other. None of them may reach the vehicle.
TEST(Receiver, QueuedFramesOfAStalledLineAreNeverApplied) {
  for (const std::int64_t line_frame_ns : {std::int64_t{29'167'000}, std::int64_t{2'431'000}}) {
    Receiver r;
    Sender s;
    std::int64_t t = drive_fresh(r, s, 0, 2000 * kMs);
    ASSERT_FALSE(r.output(t).safe);
    // The stall: the sender goes on every 35.8 ms (558 frames in 20 s); nothing is read.
    const std::int64_t stall_from = t;
    std::vector<Frame> queued;
    for (int i = 0; i < 558; ++i) queued.push_back(s.at(stall_from + std::int64_t{i} * 35'842'000));
    const std::int64_t resume = stall_from + 20'000 * kMs;
    std::int64_t applied_from_queue = 0;
    for (std::size_t i = 0; i < queued.size(); ++i) {
      const std::int64_t at = resume + static_cast<std::int64_t>(i) * line_frame_ns;
      r.on_frame(at, queued[i]);
      const ReceiverOutput o = r.tick(at);
      if (!o.safe) ++applied_from_queue;
    }
    EXPECT_EQ(applied_from_queue, 0) << "a stale command reached the vehicle";
    EXPECT_EQ(r.stats().stale_frames, 558);
    EXPECT_TRUE(r.output(resume).safe);
    // Fresh frames drive again at once (the same session: its timing is known).
    t = resume + 558 * line_frame_ns;
    const Frame fresh = s.at(t);
    r.on_frame(t + 5 * kMs, fresh);
    EXPECT_FALSE(r.output(t + 5 * kMs).safe);
  }
}

// A receiver that starts (reboots) while a backlog drains has no timing to judge ages by: it
// must not take the first frames it sees as fresh. Frames sent every 50 ms and waiting in the
// line arrive faster than that; fresh ones arrive at the sending rate.
TEST(Receiver, StartingIntoABacklogWaitsForFreshFrames) {
  for (const std::int64_t spacing_ns : {29'167'000LL, 2'431'000LL, 45'000'000LL}) {
    Receiver r;
    Sender s;
    std::vector<Frame> backlog;
    for (int i = 0; i < 200; ++i) backlog.push_back(s.at(i * 50 * kMs));  // 10 s of frames
    const std::int64_t start = 10'000 * kMs;                            // the receiver boots
    std::int64_t at = start;
    for (const Frame& f : backlog) {
      r.on_frame(at, f);
      EXPECT_TRUE(r.tick(at).safe) << "spacing " << spacing_ns << ": applied a queued frame, seq "
                                   << f.seq;
      at += spacing_ns;
    }
    // Then fresh frames (sent now, 5 ms delivery): driving after settling.
    bool drove = false;
    for (std::int64_t t = at; t < at + 2000 * kMs; t += 50 * kMs) {
      const Frame f = s.at(t);
      r.on_frame(t + 5 * kMs, f);
      drove |= !r.tick(t + 5 * kMs).safe;
    }
    EXPECT_TRUE(drove) << "spacing " << spacing_ns;
  }
}

TEST(Receiver, SafeFramesApplyAtOnceHoweverOld) {
  Receiver r;
  Sender s;
  const std::int64_t t = drive_fresh(r, s, 0, 2000 * kMs);
  ASSERT_FALSE(r.output(t).safe);
  const Frame old_safe = s.at(t - 10'000 * kMs, Command::safe(), flag::kSafe | flag::kLatched);
  Frame newer = old_safe;
  newer.tx_ms = s.at(t).tx_ms;  // in order, but it says stop
  r.on_frame(t + 10 * kMs, newer);
  EXPECT_TRUE(r.output(t + 10 * kMs).safe);
  EXPECT_EQ(r.output(t + 10 * kMs).reason, ReceiverReason::kSenderSafe);
  EXPECT_EQ(r.stats().safe_frames, 1);
}

TEST(Receiver, DuplicatesAndOlderFramesAreIgnored) {
  Receiver r;
  Sender s;
  std::int64_t t = drive_fresh(r, s, 0, 2000 * kMs);
  const Frame f = s.at(t);
  r.on_frame(t + 5 * kMs, f);
  const std::int64_t deadline = r.output(t + 5 * kMs).deadline_ns;
  // The same frame again (a radio retry), and an older one: no effect on the deadline.
  r.on_frame(t + 30 * kMs, f);
  Frame older = f;
  older.tx_ms -= 100;
  older.command.throttle = 0.1;
  r.on_frame(t + 31 * kMs, older);
  EXPECT_EQ(r.stats().out_of_order, 2);
  EXPECT_EQ(r.output(t + 31 * kMs).deadline_ns, deadline);
  EXPECT_EQ(r.output(t + 31 * kMs).command, drive());
}

TEST(Receiver, NewSessionSettlesBeforeDriving) {
  Receiver r;
  Sender a;
  const std::int64_t t = drive_fresh(r, a, 0, 2000 * kMs);
  ASSERT_FALSE(r.output(t).safe);
  Sender b;  // the sender restarted: a new session number, another clock origin
  b.session = 0x0777;
  b.clock_offset_ms = 5;
  int safe_frames = 0;
  std::int64_t first_drive = -1;
  for (std::int64_t k = 0; k < 40; ++k) {
    const std::int64_t at = t + 100 * kMs + k * 50 * kMs;
    r.on_frame(at, b.at(at - 5 * kMs));
    if (r.tick(at).safe) {
      ++safe_frames;
    } else if (first_drive < 0) {
      first_drive = k;
    }
  }
  EXPECT_EQ(r.stats().sessions, 2);
  EXPECT_GE(safe_frames, 10) << "settles over >= settle_ns (500 ms) of frames";
  EXPECT_GE(first_drive, 10);
  EXPECT_LT(first_drive, 15);
}

TEST(Receiver, SenderRebootWithTheSameSessionNumberIsANewSession) {
  Receiver r;
  Sender s;
  const std::int64_t t = drive_fresh(r, s, 0, 2000 * kMs);
  s.clock_offset_ms -= 100000;  // its clock restarted: transmit times 100 s earlier
  const Frame f = s.at(t + 50 * kMs);
  r.on_frame(t + 55 * kMs, f);
  EXPECT_EQ(r.stats().sessions, 2);
  EXPECT_TRUE(r.output(t + 55 * kMs).safe);
  EXPECT_EQ(r.output(t + 55 * kMs).reason, ReceiverReason::kSettling);
}

TEST(Receiver, ClockDriftAndJitterWithinTheBoundAreNotStale) {
  for (const double drift : {-5e-4, 0.0, 5e-4}) {
    Receiver r;
    Sender s;
    s.drift = drift;
    std::mt19937 rng(11);
    std::uniform_int_distribution<std::int64_t> jitter(0, 15 * kMs);
    std::int64_t driving = 0, frames = 0;
    for (std::int64_t t = 0; t < 600'000 * kMs; t += 50 * kMs) {  // 10 minutes
      const std::int64_t at = t + 2 * kMs + jitter(rng);
      r.on_frame(at, s.at(t));
      ++frames;
      driving += r.tick(at).safe ? 0 : 1;
    }
    EXPECT_EQ(r.stats().stale_frames, 0) << "drift " << drift;
    EXPECT_GE(driving, frames - 15) << "drift " << drift;
    EXPECT_EQ(r.stats().expiries, 0);
  }
}

TEST(Receiver, ValidityIsCappedByTheReceiver) {
  ReceiverOptions o;
  o.max_validity_ns = 300 * kMs;
  Receiver r(o);
  Sender s;
  s.validity_ms = 60000;  // a sender asking for a minute
  const std::int64_t last = drive_fresh(r, s, 0, 2000 * kMs);
  EXPECT_FALSE(r.output(last + 300 * kMs - 1).safe);
  EXPECT_TRUE(r.output(last + 300 * kMs).safe);
}

TEST(Receiver, TheMillisecondClockWraps) {
  Receiver r;
  Sender s;
  s.clock_offset_ms = (std::int64_t{1} << 32) - 1000;  // wraps one second in
  const std::int64_t last = drive_fresh(r, s, 0, 3000 * kMs);
  EXPECT_FALSE(r.output(last).safe);
  EXPECT_EQ(r.stats().sessions, 1);
  EXPECT_EQ(r.stats().out_of_order, 0);
  EXPECT_EQ(r.stats().stale_frames, 0);
}

TEST(Receiver, EveryIntactFrameIsAcknowledged) {
  Receiver r;
  Sender s;
  std::vector<std::uint8_t> line;
  for (int i = 0; i < 30; ++i) {
    const auto b = encode_frame(s.at(i * 50 * kMs));
    line.insert(line.end(), b.begin(), b.end());
  }
  line[40] ^= 0x01;  // the second frame corrupted
  std::vector<std::uint8_t> acks;
  // Delivered in chunks, 5 ms after they were sent.
  for (std::size_t i = 0; i < line.size(); i += 28) {
    const std::int64_t at = static_cast<std::int64_t>(i / 28) * 50 * kMs + 5 * kMs;
    r.on_bytes(at, line.data() + i, 28, &acks);
  }
  AckDecoder d;
  const auto got = d.push(acks);
  ASSERT_EQ(got.size(), 29u);
  EXPECT_EQ(got[0].seq, 0);
  EXPECT_EQ(got[1].seq, 2);
  EXPECT_EQ(got.back().seq, 29);
  EXPECT_EQ(got.back().session, s.session);
  EXPECT_FALSE(got.back().safe);
  EXPECT_EQ(got.back().reason, ReceiverReason::kDriving);
  EXPECT_TRUE(got[0].safe);
  EXPECT_EQ(got[0].reason, ReceiverReason::kSettling);
  EXPECT_EQ(r.stats().decoder.crc_errors, 1);
}

// Issue 17 probes (hostile or broken line), each against the bound "no command holds past its
// arrival + min(validity, max_validity)":
// a driving frame whose CRC is wrong, at any byte, after the sender said stop: never applied.
TEST(Receiver, DrivingFrameWithABadCrcAfterAStopIsNeverApplied) {
  Sender s;
  for (std::size_t byte = 0; byte < 28; ++byte) {
    Receiver r;
    const std::int64_t t = drive_fresh(r, s, 0, 2000 * kMs);
    r.on_frame(t + 50 * kMs, s.at(t + 45 * kMs, Command::safe(), flag::kSafe | flag::kLatched));
    ASSERT_TRUE(r.output(t + 50 * kMs).safe);
    const std::int64_t applied = r.stats().applied;
    auto bytes = encode_frame(s.at(t + 95 * kMs));
    bytes[byte] ^= 0x40;
    r.on_bytes(t + 100 * kMs, bytes.data(), bytes.size(), nullptr);
    EXPECT_TRUE(r.tick(t + 100 * kMs).safe) << "corrupted byte " << byte;
    EXPECT_EQ(r.stats().applied, applied) << "corrupted byte " << byte;
  }
}

// A capture of the line (same session, old transmit times) released later all at once, as a
// radio buffer or a stalled line would: nothing of it is applied, after silence or a stop.
TEST(Receiver, ReplayedOldFramesDeliveredAtOnceNeverDrive) {
  for (const bool sender_said_stop : {false, true}) {
    Receiver r;
    Sender s;
    std::vector<std::uint8_t> capture;
    std::int64_t t = 0;
    for (; t < 2000 * kMs; t += 50 * kMs) {
      const Frame f = s.at(t);
      const auto b = encode_frame(f);
      capture.insert(capture.end(), b.begin(), b.end());
      r.on_frame(t + 5 * kMs, f);
      r.tick(t + 5 * kMs);
    }
    ASSERT_FALSE(r.output(t).safe);
    if (sender_said_stop) r.on_frame(t + 5 * kMs, s.at(t, Command::safe(), flag::kSafe));
    const std::int64_t later = t + 3000 * kMs;
    ASSERT_TRUE(r.tick(later).safe);
    const std::int64_t applied = r.stats().applied;
    r.on_bytes(later, capture.data(), capture.size(), nullptr);
    EXPECT_TRUE(r.tick(later).safe);
    EXPECT_EQ(r.stats().applied, applied);
  }
}

// OPEN (issue 17 probe, found 2026-12-22): the same capture replayed frame by frame at the rate
// it was sent, 3 s later (a second radio on the channel replaying a recording), drives the
// vehicle from the 11th replayed frame on: its transmit times go back by more than
// restart_step_ns, so the receiver takes it for the sender restarting with the same session
// number (rule 6), and a stream delivered at the sending rate settles. The receiver alone cannot
// tell a replay from a restarted sender; it needs authenticated frames (a per-boot key and a MAC,
// or a challenge carried in the acknowledgements), a protocol change. Kept here, disabled, so
// the gap is visible: `--gtest_also_run_disabled_tests` shows it fail.
TEST(Receiver, DISABLED_ReplayedCaptureAtTheSendingRateNeverDrives) {
  Receiver r;
  Sender s;
  std::vector<std::uint8_t> capture;
  std::int64_t t = 0;
  for (; t < 2000 * kMs; t += 50 * kMs) {
    const Frame f = s.at(t);
    const auto b = encode_frame(f);
    capture.insert(capture.end(), b.begin(), b.end());
    r.on_frame(t + 5 * kMs, f);
    r.tick(t + 5 * kMs);
  }
  const std::int64_t later = t + 3000 * kMs;
  ASSERT_TRUE(r.tick(later).safe);
  for (std::size_t i = 0; i < capture.size(); i += 28) {
    const std::int64_t at = later + static_cast<std::int64_t>(i / 28) * 50 * kMs;
    r.on_bytes(at, capture.data() + i, 28, nullptr);
    EXPECT_TRUE(r.tick(at).safe) << "replayed frame " << i / 28 << " drove";
  }
}

// A frame whose transmit time lies far in the future of its session (a bogus or corrupted peer
// with a valid CRC, +1 hour): its command holds at most its validity after its arrival, and the
// real sender's frames that follow (now "older") must settle as a new session before driving.
TEST(Receiver, AFrameFromTheFutureHoldsNoLongerThanItsValidity) {
  Receiver r;
  Sender s;
  const std::int64_t t = drive_fresh(r, s, 0, 2000 * kMs);
  Frame future = s.at(t + 3'600'000 * kMs);
  future.command.throttle = 0.2;
  const std::int64_t arrival = t + 10 * kMs;
  r.on_frame(arrival, future);
  const ReceiverOutput o = r.tick(arrival);
  if (!o.safe) {
    EXPECT_LE(o.deadline_ns, arrival + 200 * kMs) << "a future stamp bought a longer validity";
  }
  EXPECT_TRUE(r.output(arrival + 200 * kMs).safe);
  // The real sender goes on; whatever the receiver makes of the jump, no command outlives the
  // arrival of its frame + validity, and the sender is driving again within a settling period.
  bool drove = false;
  for (std::int64_t k = 1; k <= 40; ++k) {
    const std::int64_t at = t + k * 50 * kMs + 5 * kMs;
    r.on_frame(at, s.at(at - 5 * kMs));
    const ReceiverOutput now = r.tick(at);
    if (!now.safe) {
      drove = true;
      EXPECT_LE(now.deadline_ns, at + 200 * kMs) << "frame " << k;
      EXPECT_EQ(now.command, drive()) << "the future frame's command still applied at " << k;
    }
  }
  EXPECT_TRUE(drove) << "the real sender never drove again";
}

}  // namespace
}  // namespace furrow::actuation
