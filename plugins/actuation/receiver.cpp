// SPDX-License-Identifier: Apache-2.0
#include "actuation/receiver.hpp"

#include <algorithm>
#include <cmath>

namespace furrow::actuation {

namespace {
constexpr std::int64_t kMsNs = 1'000'000;
}  // namespace

void Receiver::on_bytes(std::int64_t now_ns, const std::uint8_t* data, std::size_t size,
                        std::vector<std::uint8_t>* acks) {
  for (const Frame& f : decoder_.push(data, size)) {
    const Ack a = on_frame(now_ns, f);
    if (acks) {
      const std::vector<std::uint8_t> b = encode_ack(a);
      acks->insert(acks->end(), b.begin(), b.end());
    }
  }
  stats_.decoder = decoder_.stats();
}

void Receiver::set_safe(ReceiverReason reason) {
  driving_ = false;
  reason_ = reason;
}

void Receiver::new_session(std::int64_t now_ns, const Frame& f) {
  have_session_ = true;
  session_ = f.session;
  ++stats_.sessions;
  have_newest_ = false;
  last_tx_raw_ = f.tx_ms;
  last_tx_ms_ = f.tx_ms;
  const std::int64_t d = now_ns - static_cast<std::int64_t>(f.tx_ms) * kMsNs;
  offset_ = d;
  offset_at_ = now_ns;
  anchor_ = d;
  anchor_tx_ms_ = f.tx_ms;
  settle_count_ = 0;
  settled_ = false;
  set_safe(ReceiverReason::kSettling);
}

Ack Receiver::on_frame(std::int64_t now_ns, const Frame& f) {
  ++stats_.frames;
  std::int64_t tx_ms = 0;
  bool fresh_session = !have_session_ || f.session != session_;
  if (!fresh_session) {
    // Unwrap the 32-bit millisecond clock against the newest frame of the session.
    const auto step = static_cast<std::int32_t>(f.tx_ms - last_tx_raw_);
    tx_ms = last_tx_ms_ + step;
    if (static_cast<std::int64_t>(step) * kMsNs < -o_.restart_step_ns) fresh_session = true;
  }
  if (fresh_session) {
    new_session(now_ns, f);
    tx_ms = f.tx_ms;
  }
  const std::int64_t tx_ns = tx_ms * kMsNs;
  const std::int64_t d = now_ns - tx_ns;  // delivery time + clock offset

  // The fastest delivery of the session, allowed to rise with the clock rate difference.
  const std::int64_t elapsed = std::max<std::int64_t>(0, now_ns - offset_at_);
  offset_ += static_cast<std::int64_t>(std::llround(o_.max_drift * static_cast<double>(elapsed)));
  offset_at_ = now_ns;
  const std::int64_t previous = offset_;
  offset_ = std::min(offset_, d);

  // Settling: a run of frames whose delivery time does not drop. A queue being emptied delivers
  // frames faster than they were sent, so each of its frames arrives "earlier" than the last.
  if (settled_ && d < previous - o_.max_validity_ns) settled_ = false;  // the offset was wrong
  if (!settled_) {
    if (settle_count_ == 0 || d < anchor_ - o_.jitter_ns) {
      anchor_ = d;
      anchor_tx_ms_ = tx_ms;
      settle_count_ = 0;
    }
    ++settle_count_;
    const std::int64_t span_ns = (tx_ms - anchor_tx_ms_) * kMsNs;
    if (settle_count_ >= o_.settle_frames && span_ns >= o_.settle_ns) settled_ = true;
  }

  Ack ack;
  ack.seq = f.seq;
  ack.session = f.session;
  if (have_newest_ && tx_ms <= last_tx_ms_) {
    ++stats_.out_of_order;  // a duplicate or an older frame: never go back to an older command
  } else {
    have_newest_ = true;
    last_tx_ms_ = tx_ms;
    last_tx_raw_ = f.tx_ms;
    last_age_ = d - offset_;
    if (f.flags & flag::kSafe) {
      ++stats_.safe_frames;
      set_safe(ReceiverReason::kSenderSafe);
    } else if (!settled_) {
      ++stats_.unsettled_frames;
      set_safe(ReceiverReason::kSettling);
    } else {
      const std::int64_t validity =
          std::min<std::int64_t>(static_cast<std::int64_t>(f.validity_ms) * kMsNs,
                                 o_.max_validity_ns);
      // tx on this clock (by the fastest delivery), plus the validity.
      const std::int64_t deadline = tx_ns + offset_ + validity;
      if (deadline <= now_ns) {
        ++stats_.stale_frames;
        set_safe(ReceiverReason::kStale);
      } else {
        driving_ = true;
        command_ = f.command;
        deadline_ = deadline;
        seq_ = f.seq;
        reason_ = ReceiverReason::kDriving;
        ++stats_.applied;
      }
    }
  }
  const ReceiverOutput now = output(now_ns);
  ack.safe = now.safe;
  ack.reason = now.reason;
  return ack;
}

ReceiverOutput Receiver::output(std::int64_t now_ns) const {
  ReceiverOutput o;
  if (driving_ && now_ns < deadline_) {
    o.command = command_;
    o.safe = false;
    o.reason = ReceiverReason::kDriving;
    o.deadline_ns = deadline_;
    o.seq = seq_;
  } else {
    o.reason = driving_ ? ReceiverReason::kExpired : reason_;
  }
  return o;
}

ReceiverOutput Receiver::tick(std::int64_t now_ns) {
  if (driving_ && now_ns >= deadline_) {
    set_safe(ReceiverReason::kExpired);
    ++stats_.expiries;
  }
  return output(now_ns);
}

}  // namespace furrow::actuation
