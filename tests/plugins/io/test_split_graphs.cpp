// SPDX-License-Identifier: Apache-2.0
// The split system of thesis 7.1 as two `furrow` processes: graphs/station.yaml (stereo chain ->
// io.publish) and graphs/tractor.yaml (VO -> EKF <- io.subscribe), on a small simulated dataset
// (scenarios/small_default.yaml: 4 s, 121 downward frames, 21 stereo pairs), against
// graphs/field_test.yaml in one process.
//  - replay mode: trajectory.tum and nis.csv are byte-identical (tolerance 0). Why: fixes cross
//    the link bit-exactly with their int64 stamps, the subscriber's produce() blocks until the
//    next fix, and the replay scheduler orders the tractor's two sources by stamp (dataset before
//    subscriber at equal stamps, by graph order), which is the order in which field_test.yaml's
//    EKF gets the same packets inside one epoch (increment before fix, by input order).
//  - live mode (--mode live, both at a quarter of the recorded pace, tractor started first): the
//    EKF gets the fixes
//    late by the station's start-up, processing and transfer time and applies them at their
//    stamps (lagged replay, history_window 10 s so that none is too old). Poses are causal (what
//    was known when each increment came), so the last one misses the last fixes: the final
//    position agrees with the replay result within 5 cm (1.6 cm measured).
// Sockets are ipc:// files in a per-process folder (no port collisions). Skips when the furrow
// binary or a plugin is missing.
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "sanitizer.hpp"
#include "test_data.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;

const fs::path kBin = fs::path(::furrow::test::binary_dir());
const fs::path kSrc = fs::path(::furrow::test::source_dir());
const fs::path kFurrow = kBin / "bin" / "furrow";

std::string quote(const std::string& s) { return "'" + s + "'"; }

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Starts `cmd` under /bin/sh in the background; returns its pid (or -1).
pid_t spawn_shell(const std::string& cmd) {
  pid_t pid = -1;
  std::vector<std::string> args = {"/bin/sh", "-c", cmd};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  if (posix_spawn(&pid, "/bin/sh", nullptr, nullptr, argv.data(), environ) != 0) return -1;
  return pid;
}

// Waits up to `timeout_s` for `pid`; kills it after that. Returns its exit status or -1.
int wait_for(pid_t pid, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    int status = 0;
    const pid_t r = waitpid(pid, &status, WNOHANG);
    if (r == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    if (r < 0) return -1;
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

class SplitGraphs : public ::testing::Test {
 protected:
  void SetUp() override {
    // Under TSan they run (TSAN_SPLIT=1 ./setup.sh test tsan, docs/testing.md).
    FURROW_SKIP_UNDER_ASAN(
        "station and tractor as two furrow processes on a rendered dataset, many minutes under "
        "ASan; their nodes and the network link are covered by the Network and VoNodes tests");
    if (!fs::exists(kFurrow)) GTEST_SKIP() << "furrow binary not built: " << kFurrow;
    for (const char* p : {"io", "vo", "undistort", "stereo", "fusion", "util", "sim"}) {
      const fs::path lib = kBin / "lib" / "furrow" / "plugins" / ("libfurrow_" + std::string(p) + ".so");
      if (!fs::exists(lib)) GTEST_SKIP() << "plugin not built: " << lib;
    }
    root_ = kBin / "test_data" / "io_split";
    data_ = root_ / "small_default";
    const std::string failed =
        ::furrow::test::simulate_once(kSrc / "scenarios" / "small_default.yaml", data_);
    ASSERT_TRUE(failed.empty()) << failed;
    sock_ = fs::temp_directory_path() / ("furrow-split-" + std::to_string(::getpid()));
    fs::create_directories(sock_);
  }
  void TearDown() override {
    std::error_code ec;
    if (!sock_.empty()) fs::remove_all(sock_, ec);
  }

  std::string run(const fs::path& graph, const std::vector<std::string>& vars,
                  const std::string& extra, const fs::path& log) const {
    std::string cmd = quote(kFurrow.string()) + " run " + quote((kSrc / "graphs" / graph).string());
    for (const auto& v : vars) cmd += " --var " + quote(v);
    return cmd + " " + extra + " --stats > " + quote(log.string()) + " 2>&1";
  }

  // Runs station.yaml in the background and tractor.yaml in the foreground (or the other way
  // round when `tractor_first`); returns the tractor's output folder.
  fs::path run_split(const std::string& name, const std::string& mode, bool tractor_first,
                     const std::string& tractor_extra = "") {
    const fs::path out = root_ / name;
    fs::remove_all(out);
    fs::create_directories(out);
    const std::string fix = "ipc://" + (sock_ / (name + "_fix")).string();
    const std::string time = "ipc://" + (sock_ / (name + "_time")).string();
    const std::string station = run(
        "station.yaml",
        {"dataset=" + data_.string(), "out=" + (out / "station").string(),
         "calibration=" + (data_ / "calib" / "stereo.yaml").string(), "fix_endpoint=" + fix,
         "fix_time_endpoint=" + time, "fix_subscribers=1"},
        mode, out / "station.log");
    const std::string tractor = run(
        "tractor.yaml",
        {"dataset=" + data_.string(), "out=" + (out / "tractor").string(), "station=" + fix,
         "station_time=" + time},
        mode + " " + tractor_extra, out / "tractor.log");
    const pid_t bg = spawn_shell(tractor_first ? tractor : station);
    EXPECT_GT(bg, 0);
    if (tractor_first) std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const int fg = std::system((tractor_first ? station : tractor).c_str());
    const int bg_status = wait_for(bg, 300);
    EXPECT_EQ(fg, 0) << read_file(out / (tractor_first ? "station.log" : "tractor.log"));
    EXPECT_EQ(bg_status, 0) << read_file(out / (tractor_first ? "tractor.log" : "station.log"));
    return out / "tractor";
  }

  fs::path run_single() {
    // Run every time (about a second): a cached result would outlive a change to the nodes.
    // One folder per test: ctest -j runs the tests of this file in parallel processes, and one
    // test's remove_all must not delete the other's outputs while its furrow writes them.
    const fs::path out =
        root_ / ("single_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::error_code ec;
    fs::remove_all(out, ec);
    const std::string cmd =
        run("field_test.yaml", {"dataset=" + data_.string(), "out=" + out.string()}, "",
            out.string() + ".log");
    EXPECT_EQ(std::system(cmd.c_str()), 0) << read_file(out.string() + ".log");
    return out;
  }

  fs::path root_, data_, sock_;
};

std::vector<std::vector<double>> read_tum(const fs::path& p) {
  std::vector<std::vector<double>> rows;
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    std::vector<double> v(8);
    for (double& x : v) s >> x;
    if (s) rows.push_back(v);
  }
  return rows;
}

TEST_F(SplitGraphs, ReplayGivesTheSingleProcessEstimateExactly) {
  const fs::path single = run_single();
  for (bool tractor_first : {false, true}) {
    // link_timeout 60 s (tractor.yaml: 1 s): in replay the tractor waits for every fix anyway,
    // and a station process that a loaded machine leaves unscheduled for over a second between
    // heartbeats is no lost link; "no link_lost" below then still means the link never broke.
    const fs::path split = run_split(tractor_first ? "replay_tractor_first" : "replay", "",
                                     tractor_first, "--set fixes.link_timeout=60");
    const std::string a = read_file(single / "trajectory.tum");
    ASSERT_FALSE(a.empty());
    EXPECT_EQ(read_tum(single / "trajectory.tum").size(), 121u);
    EXPECT_TRUE(a == read_file(split / "trajectory.tum"))
        << "trajectory.tum differs from field_test.yaml's (tractor first: " << tractor_first << ")";
    EXPECT_TRUE(read_file(single / "nis.csv") == read_file(split / "nis.csv"));
    EXPECT_TRUE(read_file(single / "vo_trajectory.tum") == read_file(split / "vo_trajectory.tum"));
    const std::string log = read_file(split.parent_path() / "tractor.log");
    EXPECT_NE(log.find("messages = 21"), std::string::npos) << log;
    EXPECT_EQ(log.find("link_lost"), std::string::npos) << log;
    EXPECT_EQ(log.find("decode_errors"), std::string::npos) << log;
  }
}

TEST_F(SplitGraphs, LiveRunAgreesWithReplayWithinFiveCentimetres) {
  const fs::path single = run_single();
  // The station starts after the tractor and its fixes arrive late by its start-up time plus
  // processing; a 10 s history lets the EKF apply every one of them at its stamp (and a 5 s
  // max_future keeps fixes that beat a slow VO chain). Both replay
  // the dataset's stamps, not their machine's clock, so the offset is 0 (`fixed`): an estimated
  // one (a few us here) would move the fix stamped 0 before the first increment (too_old).
  // Both at a quarter of the recorded pace: the test checks the link and the lagged fusion, not
  // whether this machine keeps up with 30 fps. On a loaded machine (load 19 on 2 cores measured)
  // the tractor's VO ran 2.4 times slower than recorded time at pace 1, so its increments fell
  // more than the EKF's 16 pending future fixes behind the station's and fixes were lost (final
  // position off by 0.28 m). The executor's own ordering problem (frames overtaking behind the
  // reentrant undistort, "not after the previous one: rejected") is fixed in the executor and
  // checked by ExecutorLive.ReentrantNodeKeepsThePacketOrderOfItsSource.
  const fs::path split = run_split("live", "--mode live --realtime 0.25", true,
                                   "--set ekf.history_window=10 --set ekf.max_future=5 "
                                   "--set fixes.offset_mode=fixed");
  const auto ref = read_tum(single / "trajectory.tum");
  const auto live = read_tum(split / "trajectory.tum");
  ASSERT_FALSE(ref.empty());
  ASSERT_EQ(live.size(), ref.size()) << read_file(split.parent_path() / "tractor.log");
  const double dx = live.back()[1] - ref.back()[1], dy = live.back()[2] - ref.back()[2];
  // Live poses are causal: each is what the EKF knew when its increment came, before the later
  // arriving fixes; the fixes themselves are applied at their stamps, so their NIS usually
  // equals the replay's exactly (printed, not asserted: a tractor slower than the station would
  // see some fixes before their increment).
  const bool same_nis = read_file(single / "nis.csv") == read_file(split / "nis.csv");
  std::printf("live split vs single-process replay: final position difference %.4f m, nis.csv %s\n",
              std::hypot(dx, dy), same_nis ? "identical" : "different");
  EXPECT_LT(std::hypot(dx, dy), 0.05);
  const std::string log = read_file(split.parent_path() / "tractor.log");
  EXPECT_NE(log.find("messages = 21"), std::string::npos) << log;
  EXPECT_EQ(log.find("too_old"), std::string::npos) << log;
}

}  // namespace
