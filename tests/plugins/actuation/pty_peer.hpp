// SPDX-License-Identifier: Apache-2.0
#pragma once
// The tractor's end of the serial link in the tests: a pseudo-terminal whose master side a thread
// reads, decodes and hands to the reference receiver rules (actuation/receiver.hpp) on
// steady_clock, acknowledging every frame as the vehicle does (unless built without acks),
// recording each frame with the time it arrived and each change of what the vehicle applies.
// pause() stops the reading (a stalled line: bytes pile up in the terminal) while the receiver
// keeps ticking, as a vehicle's control loop would.
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "actuation/frame.hpp"
#include "actuation/receiver.hpp"

namespace furrow::actuation::testing {

using Clock = std::chrono::steady_clock;

inline std::int64_t clock_ns(Clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

struct Received {
  Clock::time_point at;
  Frame frame;
};

// A change of what the receiver applies.
struct Applied {
  std::int64_t at_ns;  // steady_clock ns
  ReceiverOutput output;
};

class PtyPeer {
 public:
  explicit PtyPeer(bool ack = true, ReceiverOptions options = {})
      : ack_(ack), receiver_(options) {
    char name[256] = {};
    if (::openpty(&master_, &slave_, name, nullptr, nullptr) != 0)
      throw std::runtime_error("openpty failed");
    // Acknowledgements must never block the reader (a sink that does not read them).
    ::fcntl(master_, F_SETFL, ::fcntl(master_, F_GETFL) | O_NONBLOCK);
    slave_name_ = name;
    reader_ = std::thread([this] { read_loop(); });
  }
  ~PtyPeer() {
    close_master();
    if (slave_ >= 0) ::close(slave_);
  }
  PtyPeer(const PtyPeer&) = delete;
  PtyPeer& operator=(const PtyPeer&) = delete;

  // The device the node opens. The test keeps its own slave fd open, so the node closing its fd
  // never hangs the terminal up (no frame lost at the very end).
  const std::string& slave_name() const { return slave_name_; }

  // The port "disappears": writes on the slave side fail with EIO from now on.
  void close_master() {
    if (master_ < 0) return;
    stop_ = true;
    if (reader_.joinable()) reader_.join();
    ::close(master_);
    master_ = -1;
  }

  // The reading side stops (a stalled serial line) / starts again.
  void pause() { paused_ = true; }
  void resume() { paused_ = false; }

  std::vector<Received> frames() const {
    std::lock_guard<std::mutex> lock(mu_);
    return frames_;
  }
  DecoderStats stats() const {
    std::lock_guard<std::mutex> lock(mu_);
    return decoder_.stats();
  }
  // Every change of what the vehicle applies, the first state included.
  std::vector<Applied> applied() const {
    std::lock_guard<std::mutex> lock(mu_);
    return applied_;
  }
  ReceiverStats receiver_stats() const {
    std::lock_guard<std::mutex> lock(mu_);
    return receiver_.stats();
  }
  // What the receiver would apply at `at_ns` given what it has received (its own clock injected).
  ReceiverOutput output_at(std::int64_t at_ns) const {
    std::lock_guard<std::mutex> lock(mu_);
    return receiver_.output(at_ns);
  }
  ReceiverOutput output_now() const { return output_at(clock_ns(Clock::now())); }
  // Waits (bounded) until at least `n` frames have arrived.
  bool wait_for(std::size_t n, double timeout_s) const {
    return wait_until([&] { return frames().size() >= n; }, timeout_s);
  }
  template <class Pred>
  bool wait_until(Pred pred, double timeout_s) const {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(timeout_s));
    while (Clock::now() < until) {
      if (pred()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return pred();
  }

 private:
  void read_loop() {
    std::uint8_t buf[512];
    std::vector<std::uint8_t> acks;
    while (!stop_) {
      ssize_t n = 0;
      if (paused_) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      } else {
        pollfd p{master_, POLLIN, 0};
        if (::poll(&p, 1, 5) > 0) n = ::read(master_, buf, sizeof buf);
        if (n < 0) {
          n = 0;
          std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
      }
      const auto now = Clock::now();
      const std::int64_t now_ns = clock_ns(now);
      std::lock_guard<std::mutex> lock(mu_);
      if (n > 0) {
        for (const Frame& f : decoder_.push(buf, static_cast<std::size_t>(n)))
          frames_.push_back({now, f});
        acks.clear();
        receiver_.on_bytes(now_ns, buf, static_cast<std::size_t>(n), ack_ ? &acks : nullptr);
        if (!acks.empty()) (void)!::write(master_, acks.data(), acks.size());
      }
      const ReceiverOutput out = receiver_.tick(now_ns);
      if (applied_.empty() || out.safe != applied_.back().output.safe ||
          out.reason != applied_.back().output.reason ||
          out.command != applied_.back().output.command) {
        applied_.push_back({now_ns, out});
      }
    }
  }

  bool ack_;
  int master_ = -1;
  int slave_ = -1;
  std::string slave_name_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> paused_{false};
  std::thread reader_;
  mutable std::mutex mu_;
  FrameDecoder decoder_;
  Receiver receiver_;
  std::vector<Received> frames_;
  std::vector<Applied> applied_;
};

}  // namespace furrow::actuation::testing
