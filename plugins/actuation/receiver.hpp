// SPDX-License-Identifier: Apache-2.0
#pragma once
// The vehicle's end of the command link: the rules the tractor's control board applies to the
// frames of actuation.sink (docs/actuation.md, "What the receiver must do"), as plain code on an
// injected clock. The reference receiver (tools/receiver.cpp, `furrow-actuation-receiver`) and the
// tests run exactly this; firmware ports it.
//
// The receiver never needs the sender to be alive to reach the safe state:
//  - every command frame carries the sender's transmit time and a validity; the receiver applies
//    a driving command only until that frame's transmit time (on its own clock) + validity
//    (capped by max_validity_ns), then applies the safe state by itself (reason expired). After
//    the last frame that arrived, whatever killed the sender, the safe state follows at most
//    min(validity, max_validity) later (plus the caller's tick interval);
//  - a frame's age is judged against the fastest delivery seen in its session: the receiver keeps
//    offset = min over frames of (arrival - tx), rising by at most max_drift per second (clock
//    rate difference). A frame that waited in a queue (a stalled line, a full radio buffer) arrives
//    with arrival - tx larger by its waiting time: older than its validity, it is never applied
//    (reason stale);
//  - a new session (the sender restarted, or the receiver did) drives only after settle_frames
//    frames in a row whose delivery time did not drop by more than jitter_ns: a queue being
//    emptied delivers frames faster than they were sent, so its frames never count;
//  - a frame carrying the safe state is applied at once, however old (a stop is never stale);
//  - duplicates and frames older than the newest one of the session are ignored.
//
// Not thread-safe; call on_bytes() with every byte received and tick() at least every few
// milliseconds (the bound above adds one tick interval).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "actuation/frame.hpp"

namespace furrow::actuation {

struct ReceiverOptions {
  std::int64_t max_validity_ns = 500'000'000;  // no frame's command holds longer than this
  std::int64_t jitter_ns = 20'000'000;         // delivery-time variation tolerated while settling
  // A new session drives after settle_frames frames in a row spanning settle_ns of the sender's
  // clock, none delivered more than jitter_ns faster than the first of them.
  int settle_frames = 5;
  std::int64_t settle_ns = 500'000'000;
  double max_drift = 1e-3;                     // clock rate difference tolerated (1000 ppm)
  // The transmit time going back by more than this within one session: the sender restarted
  // with the same session number (e.g. after a reboot): treated as a new session.
  std::int64_t restart_step_ns = 1'000'000'000;
};

struct ReceiverStats {
  std::int64_t frames = 0;            // intact command frames
  std::int64_t applied = 0;           // driving frames applied
  std::int64_t safe_frames = 0;       // frames carrying the safe state (applied at once)
  std::int64_t stale_frames = 0;      // driving frames older than their validity on arrival
  std::int64_t unsettled_frames = 0;  // driving frames of a session not settled yet
  std::int64_t out_of_order = 0;      // duplicates / frames older than the newest of the session
  std::int64_t sessions = 0;          // sessions seen (the first one included)
  std::int64_t expiries = 0;          // a driving command ran out of validity (sender silent)
  DecoderStats decoder;
};

// What the vehicle applies.
struct ReceiverOutput {
  Command command = Command::safe();
  bool safe = true;
  ReceiverReason reason = ReceiverReason::kNoFrame;
  std::int64_t deadline_ns = 0;  // driving: local time at which the command expires
  std::uint16_t seq = 0;         // the frame the command came from (driving)
};

class Receiver {
 public:
  explicit Receiver(ReceiverOptions options = {}) : o_(options) {}

  // Bytes from the line, received at local time now_ns (ns of any monotonic clock). One
  // acknowledgement per intact command frame is appended to *acks (may be null).
  void on_bytes(std::int64_t now_ns, const std::uint8_t* data, std::size_t size,
                std::vector<std::uint8_t>* acks);
  // One decoded frame received at now_ns; returns its acknowledgement.
  Ack on_frame(std::int64_t now_ns, const Frame& frame);
  // What to apply at now_ns (no state change; now_ns not before the last on_* call).
  ReceiverOutput output(std::int64_t now_ns) const;
  // output(now_ns), and counts an expiry when the driving command has just run out.
  ReceiverOutput tick(std::int64_t now_ns);

  const ReceiverStats& stats() const { return stats_; }
  const ReceiverOptions& options() const { return o_; }
  // Age of the newest frame on arrival (arrival - tx - offset), for logs and tests.
  std::int64_t last_age_ns() const { return last_age_; }
  bool settled() const { return settled_; }

 private:
  void new_session(std::int64_t now_ns, const Frame& f);
  void set_safe(ReceiverReason reason);

  ReceiverOptions o_;
  ReceiverStats stats_;
  FrameDecoder decoder_;
  bool have_session_ = false;
  std::uint16_t session_ = 0;
  std::uint32_t last_tx_raw_ = 0;  // tx_ms of the newest frame of the session, as sent
  std::int64_t last_tx_ms_ = 0;    // ... unwrapped (int64 ms of the sender's clock)
  bool have_newest_ = false;
  std::int64_t offset_ = 0;       // min over the session of (arrival - tx), ns, risen by drift
  std::int64_t offset_at_ = 0;    // local time of the last offset update
  std::int64_t anchor_ = 0;       // delivery time at the start of the settling run
  std::int64_t anchor_tx_ms_ = 0;  // ... and its transmit time
  int settle_count_ = 0;
  bool settled_ = false;
  std::int64_t last_age_ = 0;
  // The state applied.
  bool driving_ = false;
  Command command_;
  std::int64_t deadline_ = 0;
  std::uint16_t seq_ = 0;
  ReceiverReason reason_ = ReceiverReason::kNoFrame;
};

}  // namespace furrow::actuation
