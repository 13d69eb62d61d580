#pragma once
// The tractor's end of the serial link in the tests: a pseudo-terminal whose master side a thread
// reads and decodes, recording each frame with the steady_clock time it arrived.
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

namespace furrow::actuation::testing {

using Clock = std::chrono::steady_clock;

struct Received {
  Clock::time_point at;
  Frame frame;
};

class PtyPeer {
 public:
  PtyPeer() {
    char name[256] = {};
    if (::openpty(&master_, &slave_, name, nullptr, nullptr) != 0)
      throw std::runtime_error("openpty failed");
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

  std::vector<Received> frames() const {
    std::lock_guard<std::mutex> lock(mu_);
    return frames_;
  }
  DecoderStats stats() const {
    std::lock_guard<std::mutex> lock(mu_);
    return decoder_.stats();
  }
  // Waits (bounded) until at least `n` frames have arrived.
  bool wait_for(std::size_t n, double timeout_s) const {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(timeout_s));
    while (Clock::now() < until) {
      if (frames().size() >= n) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return frames().size() >= n;
  }

 private:
  void read_loop() {
    std::uint8_t buf[512];
    while (!stop_) {
      pollfd p{master_, POLLIN, 0};
      if (::poll(&p, 1, 10) <= 0) continue;
      const ssize_t n = ::read(master_, buf, sizeof buf);
      if (n <= 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        continue;
      }
      const auto now = Clock::now();
      std::lock_guard<std::mutex> lock(mu_);
      for (const Frame& f : decoder_.push(buf, static_cast<std::size_t>(n)))
        frames_.push_back({now, f});
    }
  }

  int master_ = -1;
  int slave_ = -1;
  std::string slave_name_;
  std::atomic<bool> stop_{false};
  std::thread reader_;
  mutable std::mutex mu_;
  FrameDecoder decoder_;
  std::vector<Received> frames_;
};

}  // namespace furrow::actuation::testing
