// SPDX-License-Identifier: Apache-2.0
#include "actuation/actuation_sink_node.hpp"

#include <algorithm>
#include <filesystem>
#include <random>

#include "furrow/clock.hpp"
#include "furrow/plugin.hpp"

namespace furrow::actuation {

namespace {
constexpr std::int64_t kMs = 1'000'000;
// Replay: at most this many frames for one gap between packets; beyond, the (identical, latched)
// frames in the middle of the gap are skipped and counted.
constexpr std::int64_t kMaxGapFrames = 10000;
// Frames written and not acknowledged kept for the stall rule (in auto mode before any ack the
// list only grows; the oldest go).
constexpr std::size_t kMaxUnacked = 4096;
}  // namespace

void ActuationSinkNode::declare(Contract<Params>& c) {
  c.summary(
       "Sends actuator commands as CRC-checked frames every period; fail-safe on timeout, "
       "degraded pose, link loss and stop")
      .description(
          "Frames (docs/actuation.md, version 2, 28 bytes): 0xA5, version/type, length, seq, "
          "session, transmit time (ms), validity (ms), five engagements x 10000, gear, flags "
          "(SAFE, LATCHED, CLOSING), reason, CRC-16/CCITT-FALSE. Written to `device` (termios raw "
          "8N1) and/or the `dry_run` file every `period_ms`, independently of the input rate. The "
          "receiver applies a command only within its validity and never one that arrived late, "
          "so it stops the vehicle by itself when frames stop (kill -9, crash). The receiver "
          "acknowledges every frame; a line that does not drain (no acknowledgement for "
          "ack_timeout_ms, or a full output queue) is counted (line_stalls) and its frames held, "
          "not queued. The safe state (main clutch out, brake on, idle, steering clutches out) is "
          "sent and latched on watchdog timeout, degraded pose, invalid command, write failure "
          "(reopened every reopen_ms), a stalled line and graph stop; close() sends it for "
          "close_ms. A latch clears after clear_commands consecutive fresh valid commands. Live "
          "mode ticks on steady_clock in its own thread; replay ticks on packet stamps "
          "(deterministic).")
      .thesis("3.1, 3.2")
      .example(
          "- id: actuators\n  type: actuation.sink\n  params: {device: /dev/ttyUSB0, baud: 9600, "
          "period_ms: 50, watchdog_ms: 250, validity_ms: 200}\n  inputs: {command: "
          "controller.command, pose: ekf.pose}");
  c.input(kCommand);
  c.input(kPose);
  c.output(kSent);
  c.param(&Params::device, "device",
          "serial port of the XBee link, e.g. /dev/ttyUSB0; empty = none (then dry_run is needed)");
  c.param(&Params::baud, "baud",
          "serial baud rate (standard rates 1200..230400; XBee default 9600)")
      .unit("Bd")
      .range(1200, 230400);
  c.param(&Params::dry_run, "dry_run", "also write every frame to this file; empty = none");
  c.param(&Params::period_ms, "period_ms", "one frame every period, whatever the input rate")
      .unit("ms")
      .range(5, 1000);
  c.param(&Params::watchdog_ms, "watchdog_ms",
          "safe state when no valid command arrived for this long; must exceed period_ms")
      .unit("ms")
      .range(10, 60000);
  c.param(&Params::clear_commands, "clear_commands",
          "consecutive fresh valid commands that clear a latched safe state")
      .range(1, 1000);
  c.param(&Params::require_neutral, "require_neutral",
          "the first command clearing a latch must have main_clutch = 0 and throttle = 0");
  c.param(&Params::close_ms, "close_ms",
          "close() sends the safe state for this long (at least one frame)")
      .unit("ms")
      .range(0, 10000);
  c.param(&Params::reopen_ms, "reopen_ms", "retry a failed port this often")
      .unit("ms")
      .range(10, 600000);
  c.param(&Params::clock, "clock",
          "frame timing: auto = wall in live mode, stamps in replay; wall = sender thread on "
          "steady_clock; stamps = packet stamps (deterministic)")
      .choices({"auto", "wall", "stamps"});
  c.param(&Params::min_gear, "min_gear", "lowest valid gear (reverse gears are negative)")
      .range(-127, 0);
  c.param(&Params::max_gear, "max_gear", "highest valid gear").range(0, 127);
  c.param(&Params::send_on_command, "send_on_command",
          "live: send a fresh valid command at once (at most one frame time after the previous "
          "frame) instead of at the next period tick");
  c.param(&Params::stamp_clock, "stamp_clock",
          "clock of the packet stamps: none, or monotonic (CLOCK_MONOTONIC ns: capture.camera, "
          "capture.dataset restamp: monotonic); monotonic measures stamp-to-wire latency "
          "(counters latency_p50_us, latency_p99_us, latency_max_us)")
      .choices({"none", "monotonic"});
  c.param(&Params::validity_ms, "validity_ms",
          "every frame tells the receiver to apply its command at most this long after it was "
          "sent; frames that arrive older are not applied, and the vehicle stops by itself this "
          "long after the last frame; must exceed period_ms plus one frame time")
      .unit("ms")
      .range(10, 60000);
  c.param(&Params::ack, "ack",
          "acknowledgements from the receiver (live, with a device): required = driving frames "
          "only while every frame is acknowledged within ack_timeout_ms; auto = the same once the "
          "first acknowledgement came; off = not read (receive-only receiver)")
      .choices({"required", "auto", "off"});
  c.param(&Params::ack_timeout_ms, "ack_timeout_ms",
          "a frame not acknowledged this long after it was written means the line does not "
          "drain: frames are held and the safe state latched (line_stalled); must exceed period_ms")
      .unit("ms")
      .range(10, 60000);
  c.param(&Params::max_queued_frames, "max_queued_frames",
          "the port's output queue (TIOCOUTQ) holding this many frames means the line does not "
          "drain: they are discarded and later frames held")
      .range(1, 1000);
}

ActuationSinkNode::ActuationSinkNode(const Params& p)
    : p_(p),
      period_ns_(static_cast<std::int64_t>(p.period_ms) * kMs),
      supervisor_(SupervisorParams{static_cast<std::int64_t>(p.watchdog_ms) * kMs, p.clear_commands,
                                   p.require_neutral, p.min_gear, p.max_gear}) {}

ActuationSinkNode::~ActuationSinkNode() {
  if (sender_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(wake_mu_);
      stopping_ = true;
    }
    wake_.notify_all();
    sender_.join();
  }
}

int ActuationSinkNode::close_frames() const {
  return std::max(1, (p_.close_ms + p_.period_ms - 1) / p_.period_ms);
}

std::int64_t ActuationSinkNode::wall_ns() const {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() -
                                                              t0_)
      .count();
}

void ActuationSinkNode::count(const char* counter, std::int64_t delta) {
  std::lock_guard<std::mutex> lock(ctx_mu_);
  ctx_->count(counter, delta);
}
void ActuationSinkNode::warn(const std::string& message) {
  std::lock_guard<std::mutex> lock(ctx_mu_);
  ctx_->warning(message);
}
void ActuationSinkNode::info(const std::string& message) {
  std::lock_guard<std::mutex> lock(ctx_mu_);
  ctx_->info(message);
}

Status ActuationSinkNode::open(Context& ctx) {
  ctx_ = &ctx;
  if (!serial::is_supported_baud(p_.baud)) {
    return Status::error("parameter baud: " + std::to_string(p_.baud) +
                         " is not a standard rate (" + serial::supported_bauds() + ")");
  }
  if (p_.device.empty() && p_.dry_run.empty()) {
    return Status::error(
        "parameters device and dry_run are both empty: set device (the XBee serial port, e.g. "
        "/dev/ttyUSB0) or dry_run (a file the frames are written to)");
  }
  if (p_.watchdog_ms <= p_.period_ms) {
    return Status::error("parameter watchdog_ms (" + std::to_string(p_.watchdog_ms) +
                         " ms) must be longer than period_ms (" + std::to_string(p_.period_ms) +
                         " ms): the watchdog is checked once per frame");
  }
  // 8N1: 10 bits per byte on the line. A period shorter than a frame would queue frames without
  // bound in the port's buffer, and the newest command would arrive later and later.
  const double frame_ms = 1000.0 * 10.0 * static_cast<double>(kFrameSize) / p_.baud;
  if (!p_.device.empty() && p_.period_ms < frame_ms) {
    return Status::error("parameter period_ms: " + std::to_string(p_.period_ms) +
                         " ms is shorter than one frame takes at baud " + std::to_string(p_.baud) +
                         " (" + std::to_string(frame_ms) + " ms); raise period_ms or baud");
  }
  const double frame_ms_at_baud = frame_ms;
  if (p_.validity_ms <= p_.period_ms + frame_ms_at_baud) {
    return Status::error("parameter validity_ms (" + std::to_string(p_.validity_ms) +
                         " ms) must be longer than period_ms (" + std::to_string(p_.period_ms) +
                         " ms) plus one frame time (" + std::to_string(frame_ms_at_baud) +
                         " ms at baud " + std::to_string(p_.baud) +
                         "): the receiver must get the next frame while the last one is valid");
  }
  if (p_.ack_timeout_ms <= p_.period_ms) {
    return Status::error("parameter ack_timeout_ms (" + std::to_string(p_.ack_timeout_ms) +
                         " ms) must be longer than period_ms (" + std::to_string(p_.period_ms) +
                         " ms): acknowledgements are read once per frame");
  }
  wall_clock_ = p_.clock == "wall" || (p_.clock == "auto" && ctx.mode() == RunMode::kLive);
  if (!p_.dry_run.empty()) {
    const std::filesystem::path path = ctx.resolve_path(p_.dry_run);
    std::error_code ec;
    if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
    std::string error;
    dry_ = serial::open_dry_run_file(path.string(), &error);
    if (!dry_) return Status::error("parameter dry_run: " + error);
  }
  if (!p_.device.empty()) {
    std::string error;
    port_ = serial::open_serial_port(p_.device, p_.baud, &error);
    if (!port_) return Status::error("parameter device: " + error);
    if (!wall_clock_) {
      ctx.warning(
          "frames go to " + p_.device +
          " on packet stamps (clock: stamps / replay), as fast as the replay runs, not every "
          "period_ms; run the graph with --mode live to drive the vehicle");
    }
  }
  frame_ns_ = static_cast<std::int64_t>(1e9 * 10.0 * static_cast<double>(kFrameSize) / p_.baud);
  if (p_.stamp_clock == "monotonic" && !wall_clock_) {
    ctx.warning("stamp_clock: monotonic measures latency only with the wall clock (live mode)");
  }
  t0_ = std::chrono::steady_clock::now();
  monotonic_t0_ms_ = std::chrono::duration_cast<std::chrono::milliseconds>(t0_.time_since_epoch())
                         .count();
  if (wall_clock_) {
    // A new session number at every start: the receiver then judges frame ages afresh.
    std::random_device rd;
    session_ = static_cast<std::uint16_t>(1 + rd() % 65535);
  } else {
    session_ = 1;  // replay: the same bytes on every run
  }
  unacked_.clear();
  acks_seen_ = stalled_ = would_block_ = false;
  if (wall_clock_) {
    // The first frame, the safe state (no_command), goes out before open() returns, so the
    // receiver hears from the node at once however late its thread gets a core.
    send_tick(wall_ns(), 0, nullptr);
    sender_ = std::thread([this] { sender_loop(); });
  }
  opened_ = true;
  return Status::ok();
}

void ActuationSinkNode::try_reopen(std::int64_t t) {
  if (port_ || p_.device.empty() || t < next_reopen_) return;
  next_reopen_ = t + static_cast<std::int64_t>(p_.reopen_ms) * kMs;
  std::string error;
  port_ = serial::open_serial_port(p_.device, p_.baud, &error);
  if (port_) {
    // Possibly another receiver behind it: it must acknowledge before anything drives.
    acks_seen_ = stalled_ = would_block_ = false;
    unacked_.clear();
    ack_decoder_ = AckDecoder();
    count("reopens");
    info("serial port " + p_.device + " is back; sending the safe state until fresh commands");
    // Commands taken while the port was down do not count towards clearing the latch.
    std::lock_guard<std::mutex> lock(mu_);
    supervisor_.link_lost();
  }
}

bool ActuationSinkNode::deliver(const std::vector<std::uint8_t>& bytes, std::int64_t t) {
  bool port_ok = false;
  if (!p_.device.empty()) {
    if (port_) {
      const serial::WriteStatus st = port_->try_write(bytes);
      port_ok = st == serial::WriteStatus::kOk;
      would_block_ = st == serial::WriteStatus::kWouldBlock;
      if (st == serial::WriteStatus::kFailed) {
        ++write_errors_;
        count("write_errors");
        if (write_errors_ == 1 || write_errors_ % 100 == 0) {
          warn(port_->last_error() + "; retrying every " + std::to_string(p_.reopen_ms) +
               " ms, the safe state is latched");
        }
        port_.reset();
        unacked_.clear();
        next_reopen_ = t + static_cast<std::int64_t>(p_.reopen_ms) * kMs;
        std::lock_guard<std::mutex> lock(mu_);
        supervisor_.link_lost();
      }
    }
  }
  bool file_ok = false;
  if (dry_) {
    file_ok = dry_->write(bytes);
    if (!file_ok) {
      ++write_errors_;
      count("write_errors");
      if (write_errors_ == 1 || write_errors_ % 100 == 0) warn(dry_->last_error());
    }
  }
  return p_.device.empty() ? file_ok : port_ok;
}

std::uint32_t ActuationSinkNode::tx_ms(std::int64_t t) const {
  // Live: CLOCK_MONOTONIC in ms (what the receiver relates to its own clock); replay: the stamp.
  const std::int64_t ms = wall_clock_ ? monotonic_t0_ms_ + t / kMs : t / kMs;
  return static_cast<std::uint32_t>(static_cast<std::uint64_t>(ms));
}

void ActuationSinkNode::read_acks(std::int64_t t) {
  if (!wall_clock_ || !port_ || p_.ack == "off") return;
  std::uint8_t buf[512];
  for (int i = 0; i < 64; ++i) {  // bounded: a peer flooding the return line cannot hold us here
    const long n = port_->read(buf, sizeof buf);
    if (n <= 0) break;
    for (const Ack& a : ack_decoder_.push(buf, static_cast<std::size_t>(n))) {
      if (a.session != session_) {
        count("foreign_acks");  // an earlier sender's frame, or another sender on the line
        continue;
      }
      count("acks");
      if (!acks_seen_) info("receiver on " + p_.device + " acknowledges frames");
      acks_seen_ = true;
      while (!unacked_.empty() &&
             static_cast<std::int16_t>(static_cast<std::uint16_t>(a.seq - unacked_.front().seq)) >=
                 0) {
        unacked_.pop_front();
      }
      if (a.reason == ReceiverReason::kStale) count("receiver_stale");
    }
  }
  (void)t;
}

bool ActuationSinkNode::line_stalled(std::int64_t t) {
  if (!wall_clock_ || !port_) return false;
  std::string why;
  const std::int64_t ack_timeout = static_cast<std::int64_t>(p_.ack_timeout_ms) * kMs;
  const bool use_acks = p_.ack == "required" || (p_.ack == "auto" && acks_seen_);
  if (would_block_) {
    why = "writes would block (the port's output buffer is full)";
  } else if (use_acks && !unacked_.empty() && t - unacked_.front().t > ack_timeout) {
    why = acks_seen_ ? "no acknowledgement from the receiver for " +
                           std::to_string((t - unacked_.front().t) / kMs) + " ms"
                     : "no acknowledgement from the receiver yet (ack: required; a receive-only "
                       "receiver needs ack: off)";
  } else {
    const long queued = port_->queued_bytes();
    if (queued >= static_cast<long>(p_.max_queued_frames * kFrameSize)) {
      why = std::to_string(queued) + " bytes wait in the port's output queue";
      port_->discard_output();  // they would reach the vehicle late: drop them here
    }
  }
  if (!why.empty()) {
    if (!stalled_) {
      stalled_ = true;
      stall_since_ = t;
      stall_why_ = why;
      held_ = 0;
      next_probe_ = t + ack_timeout;
      ++line_stalls_;
      count("line_stalls");
      if (line_stalls_ == 1 || line_stalls_ % 100 == 0) {
        warn("line to " + p_.device + " stalled: " + why +
             "; frames are held, not queued, and the safe state is latched");
      }
    }
    std::lock_guard<std::mutex> lock(mu_);
    supervisor_.line_stalled();  // commands taken while the line is stalled do not clear it
    return true;
  }
  if (stalled_) {
    stalled_ = false;
    info("line to " + p_.device + " drains again after " +
         std::to_string((t - stall_since_) / kMs) + " ms (" + stall_why_ + "); " +
         std::to_string(held_) + " frames held; the safe state until fresh commands");
  }
  if (p_.ack == "required" && !acks_seen_) {
    // Not known to drain yet: nothing but the safe state until the receiver acknowledges (a
    // latch already in force, e.g. no_command at start, keeps its reason).
    std::lock_guard<std::mutex> lock(mu_);
    if (!supervisor_.latched()) supervisor_.line_stalled();
  }
  return false;
}

void ActuationSinkNode::send_tick(std::int64_t t, std::uint8_t extra_flags,
                                  std::vector<Sent>* sent) {
  try_reopen(t);  // before deciding: a port that is back gets the safe state first
  read_acks(t);
  const bool stalled = line_stalled(t);
  Decision d;
  {
    std::lock_guard<std::mutex> lock(mu_);
    d = supervisor_.tick(t);
  }
  if (d.watchdog_tripped) {
    ++watchdog_trips_;
    count("watchdog_trips");
    if (watchdog_trips_ == 1 || watchdog_trips_ % 100 == 0) {
      warn("no valid command for " + std::to_string(p_.watchdog_ms) + " ms: safe state latched");
    }
  }
  const bool latched = (d.flags & flag::kLatched) != 0;
  if (was_latched_ && !latched) count("latch_clears");
  was_latched_ = latched;
  if (stalled && !(extra_flags & flag::kClosing)) {
    // A frame written now would only wait in the line and reach the vehicle late. One probe
    // (the safe state: the stall latched it) per ack_timeout_ms lets a receiver that is back
    // acknowledge, and tells whether the port takes bytes again.
    if (t < next_probe_) {
      ++held_;
      count("frames_held");
      return;
    }
    next_probe_ = t + static_cast<std::int64_t>(p_.ack_timeout_ms) * kMs;
  }
  Frame f;
  f.seq = seq_;
  f.session = session_;
  f.tx_ms = tx_ms(t);
  f.validity_ms = static_cast<std::uint16_t>(p_.validity_ms);
  f.command = d.command;
  f.flags = static_cast<std::uint8_t>(d.flags | extra_flags);
  f.reason = d.reason;
  if (!deliver(encode_frame(f), t)) {
    if (would_block_) {  // not written at all: held, like a frame of a stalled line
      ++held_;
      count("frames_held");
      return;
    }
    ++seq_;  // lost with the port: the receiver sees the gap
    return;
  }
  ++seq_;
  if (port_ && wall_clock_ && p_.ack != "off") {
    if (unacked_.size() >= kMaxUnacked) unacked_.pop_front();
    unacked_.push_back(Unacked{f.seq, t});
  }
  count("frames_sent");
  if (f.flags & flag::kSafe) count("safe_frames");
  if (sent) sent->push_back(Sent{t, f.command});
  if (wall_clock_ && p_.stamp_clock == "monotonic" && !(f.flags & flag::kSafe)) {
    const std::int64_t wire = monotonic_ns();
    std::lock_guard<std::mutex> lock(mu_);
    if (unsent_stamp_ >= 0) {
      constexpr std::size_t kMaxSamples = 1u << 20;
      if (latency_ns_.size() < kMaxSamples) latency_ns_.push_back(wire - unsent_stamp_);
      unsent_stamp_ = -1;
    }
  }
}

void ActuationSinkNode::report_latency() {
  std::vector<std::int64_t> v;
  {
    std::lock_guard<std::mutex> lock(mu_);
    v.swap(latency_ns_);
  }
  if (v.empty()) return;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
    return v[i] / 1000;
  };
  count("latency_frames", static_cast<std::int64_t>(v.size()));
  count("latency_p50_us", at(0.50));
  count("latency_p99_us", at(0.99));
  count("latency_max_us", v.back() / 1000);
  info("stamp-to-wire latency over " + std::to_string(v.size()) + " frames: p50 " +
       std::to_string(at(0.50)) + " us, p99 " + std::to_string(at(0.99)) + " us, max " +
       std::to_string(v.back() / 1000) + " us");
}

void ActuationSinkNode::sender_loop() {
  constexpr std::size_t kMaxPending = 1000;
  std::int64_t next = period_ns_;  // open() sent the frame at 0
  last_send_ns_ = 0;
  for (;;) {
    bool early = false;
    {
      std::unique_lock<std::mutex> lock(wake_mu_);
      wake_.wait_until(lock, t0_ + std::chrono::nanoseconds(next),
                       [this] { return stopping_ || urgent_; });
      if (stopping_) return;
      if (urgent_) {
        // A fresh command: out now, but not closer than one frame to the previous one (the
        // port's buffer must never fill, or every later command would queue behind it).
        const std::int64_t earliest = last_send_ns_ + frame_ns_;
        if (wall_ns() < earliest) {
          wake_.wait_until(lock, t0_ + std::chrono::nanoseconds(earliest),
                           [this] { return stopping_; });
          if (stopping_) return;
        }
        urgent_ = false;
        early = true;
      }
    }
    std::int64_t now = wall_ns();
    if (!early && now - next > period_ns_) {
      count("overruns");
      next = now;  // skip what was missed, keep the period from here
    }
    if (ctx_->stop_requested()) {
      std::lock_guard<std::mutex> lock(mu_);
      supervisor_.shutdown();
    }
    std::vector<Sent> sent;
    send_tick(now, 0, &sent);
    last_send_ns_ = now;
    if (!sent.empty()) {
      std::lock_guard<std::mutex> lock(mu_);
      if (pending_sent_.size() >= kMaxPending) pending_sent_.erase(pending_sent_.begin());
      pending_sent_.push_back(sent.front());
    }
    // The period counts from the last frame: an early frame also resets it.
    next = early ? now + period_ns_ : next + period_ns_;
  }
}

void ActuationSinkNode::flush_ticks_before(std::int64_t stamp, OutputSet& out) {
  if (!started_) {
    started_ = true;
    next_tick_ = stamp;
  }
  std::int64_t frames = 0;
  std::vector<Sent> sent;
  while (next_tick_ < stamp) {
    if (frames == kMaxGapFrames) {
      const std::int64_t skip = (stamp - 1 - next_tick_) / period_ns_;
      next_tick_ += skip * period_ns_;
      count("replay_frames_skipped", skip);
      if (next_tick_ >= stamp) break;
    }
    send_tick(next_tick_, 0, &sent);
    next_tick_ += period_ns_;
    ++frames;
  }
  for (const Sent& s : sent) out.emit(kSent, s.t, s.command);
}

Status ActuationSinkNode::process(const InputSet& in, OutputSet& out) {
  const Timestamp stamp = in.stamp();
  std::int64_t t = stamp;
  std::vector<Sent> sent;
  if (wall_clock_) {
    t = wall_ns();
    std::lock_guard<std::mutex> lock(mu_);
    sent.swap(pending_sent_);
  } else {
    flush_ticks_before(stamp, out);
  }
  if (const msg::ActuatorCommand* m = in.get(kCommand)) {
    const Command& c = *m;
    std::string why;
    const bool valid = is_valid_command(c, p_.min_gear, p_.max_gear, &why);
    if (!valid) {
      const std::int64_t n = ++invalid_commands_;
      count("invalid_commands");
      if (n == 1 || n % 100 == 0)
        warn("invalid command at stamp " + std::to_string(stamp) + ": " + why +
             "; safe state latched");
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      supervisor_.on_command(t, c);
      if (valid) unsent_stamp_ = stamp;  // the newest command is the one the next frame carries
    }
    if (wall_clock_ && valid && p_.send_on_command) {
      {
        std::lock_guard<std::mutex> lock(wake_mu_);
        urgent_ = true;
      }
      wake_.notify_all();
    }
  }
  if (const msg::Pose2D* pose = in.get(kPose)) {
    if (pose->degraded) {
      count("degraded_poses");
      if (!pose_degraded_)
        info("degraded pose at stamp " + std::to_string(stamp) + ": safe state latched");
    }
    pose_degraded_ = pose->degraded;
    std::lock_guard<std::mutex> lock(mu_);
    supervisor_.on_pose(t, pose->degraded);
  }
  if (wall_clock_) {
    const std::int64_t now = wall_ns();
    for (const Sent& s : sent) {
      const std::int64_t at = stamp - std::max<std::int64_t>(0, now - s.t);
      out.emit(kSent, std::max<std::int64_t>(0, at), s.command);
    }
  }
  return Status::ok();
}

Status ActuationSinkNode::close(Context&) {
  if (!opened_ || closed_) return Status::ok();  // open() failed or never ran, or closed already
  closed_ = true;
  if (sender_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(wake_mu_);
      stopping_ = true;
    }
    wake_.notify_all();
    sender_.join();
  }
  report_latency();
  {
    std::lock_guard<std::mutex> lock(mu_);
    supervisor_.shutdown();
  }
  next_reopen_ = 0;  // one more try at a failed port: the safe state matters most now
  std::int64_t t = wall_clock_ ? wall_ns() : (started_ ? next_tick_ : 0);
  const int n = close_frames();
  for (int i = 0; i < n; ++i) {
    if (wall_clock_ && i > 0) {
      std::this_thread::sleep_for(std::chrono::nanoseconds(period_ns_));
      t = wall_ns();
    }
    send_tick(t, flag::kClosing, nullptr);
    if (!wall_clock_) t += period_ns_;
  }
  port_.reset();
  dry_.reset();
  return Status::ok();
}

}  // namespace furrow::actuation

FURROW_REGISTER_NODE(furrow::actuation::ActuationSinkNode, "actuation.sink")
