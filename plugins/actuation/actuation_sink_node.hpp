// SPDX-License-Identifier: Apache-2.0
#pragma once
// actuation.sink (thesis 3.1-3.2): sends the power tiller's actuator commands (left, right and
// main clutch, disc brake, throttle, gear) as binary frames (actuation/frame.hpp,
// docs/actuation.md) to the serial port of the XBee link and/or a dry-run file, every
// `period_ms`, whether commands arrive or not. It is the fail-safe of the vehicle: it sends
// ActuatorCommand::safe() (main clutch out, brake on, idle, steering clutches out), flagged SAFE
// with a reason code, and keeps sending it,
//   - at start until commands arrive (no_command),
//   - when no valid command has arrived for `watchdog_ms` (watchdog),
//   - after a pose flagged degraded on the optional `pose` input (degraded_pose),
//   - after a command with NaN / out-of-range values or an unknown gear (invalid_command),
//   - after a failed write, once the port is reopened (every `reopen_ms`) (link_lost),
//   - while the line does not drain: no acknowledgement from the receiver for `ack_timeout_ms`
//     (`ack`: required by default), or the port's output queue holding `max_queued_frames`
//     frames (line_stalled); frames that would only queue are held, not written,
//   - once the graph stops for any reason, and `close_ms` of frames flagged CLOSING in close()
//     before the port is closed (shutdown).
// A latched safe state clears only after `clear_commands` consecutive fresh valid commands
// (actuation/supervisor.hpp). It never leaves the vehicle with the last driving command.
//
// Stale commands: every frame carries its transmit time and `validity_ms`; the receiver applies a
// command only within that validity and never one that reached it late (actuation/receiver.hpp),
// so whatever stops this process (kill -9, a crash, a power loss), the vehicle applies the safe
// state by itself at most validity_ms after the last frame.
//
// Timing (`clock`): in live mode a sender thread ticks on steady_clock and commands count by their
// arrival time; in replay mode there is no wall clock: frames are due at packet stamps t0 + k
// period and are written when a packet with a later stamp arrives, so the frames (and the `sent`
// output) are the same on every run.
//
// Latency (live): with send_on_command (default) a fresh valid command wakes the sender thread
// and goes out at once, no sooner than one frame time after the previous frame, so a command
// waits for the wire at most a frame time instead of up to a period; the period stays the
// longest gap between frames. With stamp_clock: monotonic (the stamps are CLOCK_MONOTONIC, as
// capture.camera and capture.dataset `restamp: monotonic` make them) the node measures, for
// every frame carrying a fresh command, wire time minus the command's stamp: the latency from
// the camera frame entering the graph to the actuator frame leaving it. close() reports it as
// counters latency_p50_us, latency_p99_us, latency_max_us and latency_frames (--stats).
//
// Output `sent`: the command of every frame delivered (replay: stamped with the frame's due time;
// live: emitted at the next input, stamped with the input stamp minus the wall time since the
// frame was sent). Counters: frames_sent, safe_frames, watchdog_trips, write_errors, reopens,
// invalid_commands, degraded_poses, latch_clears, overruns (live ticks more than a period late),
// acks, line_stalls (episodes of a line that does not drain), frames_held (not written because of
// one), receiver_stale (acknowledgements saying a frame arrived too old), foreign_acks.
//
//   - id: actuators
//     type: actuation.sink
//     params: {device: /dev/ttyUSB0, baud: 9600, period_ms: 50, watchdog_ms: 250, validity_ms: 200}
//     inputs: {command: controller.command, pose: ekf.pose}
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "actuation/frame.hpp"
#include "actuation/supervisor.hpp"
#include "common/serial_link.hpp"
#include "furrow/msg/estimate.hpp"
#include "furrow/node.hpp"

namespace furrow::actuation {

class ActuationSinkNode : public Node {
 public:
  struct Params {
    std::string device;
    int baud = 9600;
    std::string dry_run;
    int period_ms = 50;
    int watchdog_ms = 250;
    int clear_commands = 3;
    bool require_neutral = false;
    int close_ms = 500;
    int reopen_ms = 1000;
    std::string clock = "auto";
    int min_gear = -2;
    int max_gear = 6;
    bool send_on_command = true;
    std::string stamp_clock = "none";
    int validity_ms = 200;
    std::string ack = "required";
    int ack_timeout_ms = 200;
    int max_queued_frames = 2;
  };
  static constexpr Input<msg::ActuatorCommand> kCommand{"command", "actuator command to send"};
  static constexpr Input<msg::Pose2D> kPose{
      "pose", "pose of the vehicle; one flagged degraded latches the safe state", true};
  static constexpr Output<msg::ActuatorCommand> kSent{"sent",
                                                      "the command of every frame delivered"};

  static void declare(Contract<Params>& c);
  explicit ActuationSinkNode(const Params& p);
  ~ActuationSinkNode() override;
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;
  Status close(Context& ctx) override;

  // Frames needed in close(): close_ms of frames, at least one.
  int close_frames() const;

 private:
  struct Sent {
    std::int64_t t;
    Command command;
  };
  std::int64_t wall_ns() const;
  // Decides the frame due at `t` (on this node's clock), encodes and delivers it. Live: called by
  // the sender thread (and close()); stamps: by process() and close().
  void send_tick(std::int64_t t, std::uint8_t extra_flags, std::vector<Sent>* sent);
  bool deliver(const std::vector<std::uint8_t>& bytes, std::int64_t t);
  void try_reopen(std::int64_t t);
  // Live, with a device: reads the receiver's acknowledgements; then whether the line drains.
  void read_acks(std::int64_t t);
  bool line_stalled(std::int64_t t);
  std::uint32_t tx_ms(std::int64_t t) const;
  void sender_loop();
  void flush_ticks_before(std::int64_t stamp, OutputSet& out);
  void count(const char* counter, std::int64_t delta = 1);
  void report_latency();
  void warn(const std::string& message);
  void info(const std::string& message);

  Params p_;
  std::int64_t period_ns_;
  bool wall_clock_ = false;
  Context* ctx_ = nullptr;
  std::mutex ctx_mu_;  // Context calls come from two threads; the harness's Context is not locked

  // Owned by the thread that ticks (sender thread in live mode, the caller of process() with
  // stamps; close() after joining the sender).
  std::unique_ptr<serial::SerialLink> port_;
  std::unique_ptr<serial::SerialLink> dry_;
  std::int64_t next_reopen_ = 0;
  std::uint16_t seq_ = 0;
  std::uint16_t session_ = 1;
  std::int64_t write_errors_ = 0;
  std::int64_t watchdog_trips_ = 0;
  bool was_latched_ = true;
  // The line (live, with a device): frames written and not acknowledged yet (seq, time written),
  // the acknowledgements, and the stall episode in progress.
  struct Unacked {
    std::uint16_t seq;
    std::int64_t t;
  };
  std::deque<Unacked> unacked_;
  AckDecoder ack_decoder_;
  bool acks_seen_ = false;
  bool would_block_ = false;  // the last write found the output buffer full
  bool stalled_ = false;
  std::string stall_why_;
  std::int64_t stall_since_ = 0;
  std::int64_t next_probe_ = 0;
  std::int64_t held_ = 0;  // frames held in the current stall
  std::int64_t line_stalls_ = 0;
  std::int64_t monotonic_t0_ms_ = 0;  // CLOCK_MONOTONIC at t0_, ms (transmit times, live)
  bool opened_ = false;
  bool closed_ = false;

  // Shared between process() and the sender thread.
  std::mutex mu_;
  Supervisor supervisor_;
  std::vector<Sent> pending_sent_;  // live: frames sent since the last process()
  std::int64_t invalid_commands_ = 0;
  bool pose_degraded_ = false;
  // Live, send_on_command: a fresh valid command is waiting for the sender thread.
  bool urgent_ = false;
  // stamp_clock monotonic: stamp of the newest valid command not yet on the wire (-1: none), and
  // the stamp-to-wire latency of every frame that carried a fresh command (bounded sample).
  std::int64_t unsent_stamp_ = -1;
  std::vector<std::int64_t> latency_ns_;

  // Sender thread (live).
  std::thread sender_;
  std::mutex wake_mu_;
  std::condition_variable wake_;
  bool stopping_ = false;
  std::chrono::steady_clock::time_point t0_;
  std::int64_t frame_ns_ = 0;       // time one frame takes on the line at `baud`
  std::int64_t last_send_ns_ = -1;  // wall_ns() of the last tick (sender thread)

  // Stamp clock (replay).
  bool started_ = false;
  std::int64_t next_tick_ = 0;
};

}  // namespace furrow::actuation
