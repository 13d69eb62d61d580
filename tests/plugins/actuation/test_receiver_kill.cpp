// SPDX-License-Identifier: Apache-2.0
// Issue 17: whatever kills `furrow` while it drives (SIGKILL, a segfault), the receiver falls back
// to the safe state by itself within the frames' validity. A real `furrow run` of
// graphs/actuation_dry_run.yaml in live mode (the simulated tiller commanding main clutch 1,
// brake 0) drives actuation.sink into a pseudo-terminal whose other side runs the reference
// receiver rules (actuation/receiver.hpp, acknowledging every frame); once the receiver applies
// the driving commands the process is killed. Asserted on the receiver's own logic, not on tight
// wall-clock windows: its state for the time the last frame arrived + validity_ms is the safe
// state, and it did switch to it by itself (reason expired) when the last frame drove. Skips
// when the binary or a needed plugin is missing.
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "pty_peer.hpp"
#include "test_data.hpp"

extern char** environ;

namespace furrow::actuation {
namespace {

namespace fs = std::filesystem;
using testing::Clock;
using testing::PtyPeer;

constexpr std::int64_t kMs = 1'000'000;
constexpr int kValidityMs = 500;

struct Attempt {
  bool drove = false;              // the receiver applied driving commands before the kill
  bool last_frame_driving = false;  // the process died without sending the safe state
  bool safe_in_time = false;       // the receiver's state at last arrival + validity is safe
  bool went_safe = false;          // and the receiver thread did switch to it
  ReceiverReason final_reason = ReceiverReason::kNoFrame;
  std::string log;
};

Attempt run_and_kill(int sig) {
  Attempt a;
  const fs::path bin = ::furrow::test::binary_dir();
  const fs::path out = fs::temp_directory_path() / ("furrow-kill-" + std::to_string(::getpid()));
  fs::remove_all(out);
  fs::create_directories(out);
  a.log = (out / "run.log").string();
  PtyPeer pty;
  // `ulimit -c 0`: a SIGSEGV must not leave a core file behind; exec keeps the pid.
  const std::string cmd =
      "ulimit -c 0; exec '" + (bin / "bin" / "furrow").string() + "' run '" +
      (fs::path(::furrow::test::source_dir()) / "graphs" / "actuation_dry_run.yaml").string() +
      "' --mode live --realtime 1 --var out='" + out.string() + "' --set actuators.device=" +
      pty.slave_name() + " --set actuators.validity_ms=" + std::to_string(kValidityMs) +
      " --set actuators.ack_timeout_ms=500 > '" + a.log + "' 2>&1";
  std::vector<std::string> args = {"/bin/sh", "-c", cmd};
  std::vector<char*> argv;
  for (auto& s : args) argv.push_back(s.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, "/bin/sh", nullptr, nullptr, argv.data(), environ) != 0) return a;
  // Driving (bounded: start-up, the receiver's settling, the sink's clearing rule).
  a.drove = pty.wait_until([&] { return !pty.output_now().safe; }, 60.0);
  // Kill right after a driving frame arrived, so the process dies mid-drive.
  if (a.drove) {
    const std::size_t n = pty.frames().size();
    pty.wait_until([&] {
      const auto f = pty.frames();
      return f.size() > n && f.back().frame.reason == Reason::kNone;
    }, 5.0);
  }
  ::kill(pid, sig);
  int status = 0;
  waitpid(pid, &status, 0);
  // Frames have stopped: nothing new for a second (bounded).
  std::size_t seen = pty.frames().size();
  auto quiet_since = Clock::now();
  while (Clock::now() - quiet_since < std::chrono::seconds(1)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const std::size_t now = pty.frames().size();
    if (now != seen) {
      seen = now;
      quiet_since = Clock::now();
    }
  }
  const auto frames = pty.frames();
  if (frames.empty()) return a;
  const auto& last = frames.back();
  a.last_frame_driving = last.frame.reason == Reason::kNone && !(last.frame.flags & flag::kSafe);
  const std::int64_t last_rx = testing::clock_ns(last.at);
  a.safe_in_time = pty.output_at(last_rx + kValidityMs * kMs).safe;
  a.went_safe = pty.wait_until([&] { return pty.output_now().safe; }, 10.0);
  const auto applied = pty.applied();
  if (!applied.empty()) a.final_reason = applied.back().output.reason;
  std::error_code ec;
  fs::remove_all(out, ec);
  return a;
}

class KilledSender : public ::testing::TestWithParam<int> {
 protected:
  void SetUp() override {
    const fs::path bin = ::furrow::test::binary_dir();
    if (!fs::exists(bin / "bin" / "furrow")) GTEST_SKIP() << "furrow binary not built";
    for (const char* p : {"sim", "actuation"}) {
      const fs::path lib = bin / "lib" / "furrow" / "plugins" / ("libfurrow_" + std::string(p) + ".so");
      if (!fs::exists(lib)) GTEST_SKIP() << "plugin not built: " << lib;
    }
  }
};

TEST_P(KilledSender, ReceiverGoesSafeByItselfWithinTheValidity) {
  const int sig = GetParam();
  // A machine too busy for the process to be caught mid-drive gets another try (at most 3).
  Attempt a;
  for (int attempt = 0; attempt < 3; ++attempt) {
    a = run_and_kill(sig);
    ASSERT_TRUE(a.drove) << "the receiver never drove; see the log of the run";
    EXPECT_TRUE(a.safe_in_time) << strsignal(sig) << ": not safe " << kValidityMs
                                << " ms after the last frame";
    EXPECT_TRUE(a.went_safe) << strsignal(sig);
    if (a.last_frame_driving || sig != SIGKILL) break;
  }
  if (sig == SIGKILL) {
    ASSERT_TRUE(a.last_frame_driving) << "the last frame before SIGKILL was never a driving one";
  }
  if (a.last_frame_driving) {
    EXPECT_EQ(a.final_reason, ReceiverReason::kExpired)
        << "the receiver did not go safe by itself: " << to_string(a.final_reason);
  }
}

INSTANTIATE_TEST_SUITE_P(Signals, KilledSender, ::testing::Values(SIGKILL, SIGSEGV),
                         [](const ::testing::TestParamInfo<int>& i) {
                           return std::string(i.param == SIGKILL ? "SIGKILL" : "SIGSEGV");
                         });

}  // namespace
}  // namespace furrow::actuation
