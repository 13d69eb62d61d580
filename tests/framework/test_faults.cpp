// SPDX-License-Identifier: Apache-2.0
// Crash isolation and output durability, through the real `furrow` binary: plugin libraries that
// crash or exit in their constructors, nodes that segfault, abort, exit, hang or throw what is not
// a std::exception, SIGKILL, a double Ctrl-C, a failing re-run into the folder of a good result.
// The misbehaving nodes are the fixture plugin "faults" (plugins/fault_nodes.cpp).
//
// Nothing here depends on speed: a test waits for an event (a marker file, lines in an output)
// with a generous guard that only matters when the behaviour is broken.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "sanitizer.hpp"

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kGuardS = 120.0;  // only reached when something hangs

const fs::path kFixtures = FURROW_TEST_FIXTURE_DIR;

using furrow::test::Child;
using furrow::test::count_lines;
using furrow::test::Exit;
using furrow::test::slurp;

Child spawn(const std::vector<std::string>& args, const fs::path& dir) {
  return furrow::test::spawn_furrow(args, dir);
}
Exit wait_for(pid_t pid, double timeout_s = kGuardS) { return furrow::test::wait_exit(pid, timeout_s); }

// Waits (guarded) until `ready()`; false if the guard ran out.
bool wait_until(const std::function<bool()>& ready, double guard_s = kGuardS) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(guard_s);
  while (!ready()) {
    if (Clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

// Every line of a util.csv_sink file for util.counter values is whole: "stamp,Scalar,value".
void expect_whole_csv_lines(const std::string& data) {
  ASSERT_FALSE(data.empty());
  EXPECT_EQ(data.back(), '\n') << "the last line is cut";
  std::size_t start = 0, k = 0;
  while (start < data.size()) {
    const std::size_t nl = data.find('\n', start);
    const std::string line = data.substr(start, nl - start);
    if (k++ > 0) {
      EXPECT_NE(line.find(",Scalar,"), std::string::npos) << "line " << k << ": '" << line << "'";
    }
    start = nl == std::string::npos ? data.size() : nl + 1;
  }
}

class Faults : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(FURROW_TEST_BINARY)) << FURROW_TEST_BINARY;
    dir_ = fs::temp_directory_path() /
           ("furrow_faults_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::permissions(dir_ / "open", fs::perms::owner_all, ec);
    fs::remove_all(dir_, ec);
  }
  // counter -> boom (fault.fail) -> sink (util.csv_sink at `csv`); `extra`: more YAML nodes.
  fs::path graph(const std::string& how, int at, const fs::path& csv, const std::string& counter,
                 const std::string& extra = "") {
    const fs::path g = dir_ / "graph.yaml";
    std::ofstream(g) << "nodes:\n"
                        "  - id: counter\n    type: util.counter\n    params: " << counter << "\n"
                        "  - id: boom\n    type: fault.fail\n"
                        "    params: {at: " << at << ", how: " << how << ", marker: "
                     << (dir_ / "marker").string() << "}\n"
                        "    inputs: {in: counter.out}\n"
                        "  - id: sink\n    type: util.csv_sink\n"
                        "    params: {path: " << csv.string() << "}\n"
                        "    inputs: {in: boom.out}\n" << extra;
    return g;
  }
  std::vector<std::string> faults_args() const {
    return {"--plugin-path", (kFixtures / "faults").string()};
  }
  fs::path dir_;
};

std::vector<std::string> cat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// ---- plugin libraries that misbehave while being loaded ----------------------------------------

TEST_F(Faults, CheckSurvivesAnUnusedPluginWhoseConstructorCrashes) {
  FURROW_SKIP_UNDER_ASAN(
      "ASan's own SIGSEGV handler reports the fixture's crash first, so the plugin scanner sees "
      "exit(1), not the signal this test checks Furrow names");
  Child c = spawn({"check", "graphs/hello.yaml", "--plugin-path", (kFixtures / "ctor_segv").string()},
                  dir_);
  const Exit e = wait_for(c.pid);
  const std::string err = slurp(c.err_file);
  ASSERT_FALSE(e.timed_out);
  EXPECT_FALSE(e.signalled) << "furrow died with signal " << e.code << "\n" << err;
  EXPECT_EQ(e.code, 0) << err;
  EXPECT_NE(slurp(c.out_file).find(": ok"), std::string::npos);
  EXPECT_NE(err.find("libfurrow_fixture_ctor_segv.so"), std::string::npos) << err;
  EXPECT_NE(err.find("crashed with signal"), std::string::npos) << err;
}

TEST_F(Faults, CheckSurvivesAnUnusedPluginWhoseConstructorCallsExit) {
  Child c = spawn({"check", "graphs/hello.yaml", "--plugin-path", (kFixtures / "ctor_exit").string()},
                  dir_);
  const Exit e = wait_for(c.pid);
  const std::string err = slurp(c.err_file);
  ASSERT_FALSE(e.timed_out);
  EXPECT_EQ(e.code, 0) << err;
  // Before: furrow exited 0 from inside dlopen, having checked nothing.
  EXPECT_NE(slurp(c.out_file).find(": ok (3 nodes, 2 edges)"), std::string::npos) << err;
  EXPECT_NE(err.find("libfurrow_fixture_ctor_exit.so"), std::string::npos) << err;
  EXPECT_NE(err.find("called exit(0)"), std::string::npos) << err;
}

TEST_F(Faults, WorldWritablePluginFolderIsRefusedUnlessAllowed) {
  const fs::path open = dir_ / "open";
  fs::create_directories(open);
  fs::copy_file(kFixtures / "faults" / "libfurrow_fixture_faults.so",
                open / "libfurrow_fixture_faults.so");
  ASSERT_EQ(::chmod(open.c_str(), 0777), 0);
  Child c = spawn({"nodes", "--plugin-path", open.string()}, dir_);
  const Exit e = wait_for(c.pid);
  const std::string err = slurp(c.err_file);
  EXPECT_NE(e.code, 0);
  EXPECT_NE(err.find(open.string()), std::string::npos) << err;
  EXPECT_NE(err.find("writable by every user"), std::string::npos) << err;
  EXPECT_NE(err.find("--allow-insecure-plugins"), std::string::npos) << err;
  EXPECT_EQ(slurp(c.out_file).find("fault.fail"), std::string::npos);

  Child ok = spawn({"nodes", "--plugin-path", open.string(), "--allow-insecure-plugins"}, dir_);
  wait_for(ok.pid);
  EXPECT_NE(slurp(ok.out_file).find("fault.fail"), std::string::npos) << slurp(ok.err_file);
}

// ---- the plugin scan cache (docs/plugin_abi.md, "Crashes") ---------------------------------------

// Sets an environment variable for the life of the object (the spawned furrow inherits it).
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    ::setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (old_) ::setenv(name_, old_->c_str(), 1);
    else ::unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

TEST_F(Faults, ScanCacheRescansAPluginThatChanged) {
  FURROW_SKIP_UNDER_ASAN(
      "its crashing fixture meets ASan's SIGSEGV handler first (exit 1, not the signal the scan "
      "cache must record)");
  const ScopedEnv cache("XDG_CACHE_HOME", (dir_ / "cache").string());
  const fs::path plugins = dir_ / "plugins";
  fs::create_directories(plugins);
  const fs::path lib = plugins / "libfurrow_fixture_x.so";
  fs::copy_file(kFixtures / "faults" / "libfurrow_fixture_faults.so", lib);
  Child first = spawn({"nodes", "--plugin-path", plugins.string()}, dir_);
  ASSERT_EQ(wait_for(first.pid).code, 0) << slurp(first.err_file);
  EXPECT_NE(slurp(first.out_file).find("fault.fail"), std::string::npos);
  const std::string entries = slurp(dir_ / "cache" / "furrow" / "plugin-scan.cache");
  EXPECT_NE(entries.find(lib.string() + "\t"), std::string::npos) << entries;

  // The same file name now holds a library that crashes while loading. A cache that still
  // vouched for it would let furrow load it in-process and die.
  fs::copy_file(kFixtures / "ctor_segv" / "libfurrow_fixture_ctor_segv.so", lib,
                fs::copy_options::overwrite_existing);
  Child second = spawn({"check", "graphs/hello.yaml", "--plugin-path", plugins.string()}, dir_);
  const Exit e = wait_for(second.pid);
  const std::string err = slurp(second.err_file);
  EXPECT_FALSE(e.signalled) << "furrow died with signal " << e.code << "\n" << err;
  EXPECT_EQ(e.code, 0) << err;
  EXPECT_NE(err.find("libfurrow_fixture_x.so"), std::string::npos) << err;
  EXPECT_NE(err.find("crashed with signal"), std::string::npos) << err;
}

TEST_F(Faults, ScanCacheStillReportsAPluginThatCrashes) {
  FURROW_SKIP_UNDER_ASAN(
      "its crashing fixture meets ASan's SIGSEGV handler first (exit 1, not the signal the scan "
      "cache must record)");
  const ScopedEnv cache("XDG_CACHE_HOME", (dir_ / "cache").string());
  const std::vector<std::string> args = {"check", "graphs/hello.yaml", "--plugin-path",
                                         (kFixtures / "ctor_segv").string()};
  Child first = spawn(args, dir_);
  ASSERT_EQ(wait_for(first.pid).code, 0) << slurp(first.err_file);
  // Second start: a scanner that reports nothing (it exits at once). Only the cache can still
  // tell furrow that the library crashes; without it furrow would load it and die.
  const ScopedEnv scanner("FURROW_PLUGIN_SCANNER", "/bin/false");
  Child second = spawn(args, dir_);
  const Exit e = wait_for(second.pid);
  const std::string err = slurp(second.err_file);
  EXPECT_FALSE(e.signalled) << "furrow died with signal " << e.code << "\n" << err;
  EXPECT_EQ(e.code, 0) << err;
  EXPECT_NE(slurp(second.out_file).find(": ok"), std::string::npos);
  EXPECT_NE(err.find("libfurrow_fixture_ctor_segv.so"), std::string::npos) << err;
  EXPECT_NE(err.find("crashed with signal"), std::string::npos) << err;
}

TEST_F(Faults, UnwritableScanCacheIsNoError) {
  FURROW_SKIP_UNDER_ASAN(
      "its crashing fixture meets ASan's SIGSEGV handler first (exit 1, not the signal this test "
      "expects reported)");
  std::ofstream(dir_ / "not_a_folder") << "x";  // XDG_CACHE_HOME is a file: nothing can go there
  const ScopedEnv cache("XDG_CACHE_HOME", (dir_ / "not_a_folder").string());
  Child c = spawn({"check", "graphs/hello.yaml", "--plugin-path", (kFixtures / "ctor_segv").string()},
                  dir_);
  const Exit e = wait_for(c.pid);
  const std::string err = slurp(c.err_file);
  EXPECT_FALSE(e.signalled) << err;
  EXPECT_EQ(e.code, 0) << err;
  EXPECT_NE(err.find("crashed with signal"), std::string::npos) << err;
  EXPECT_EQ(err.find("cache"), std::string::npos) << err;
}

// ---- nodes that crash, exit or throw ------------------------------------------------------------

// Whole lines of a prefix of the packets before the crash (0, 1, 2, ...): what the sink had
// written is kept; packets still in flight between the nodes die with the process.
void expect_rows_prefix(const std::string& data, std::size_t at_most) {
  expect_whole_csv_lines(data);
  EXPECT_GE(count_lines(data), 2u) << "nothing kept";
  EXPECT_LE(count_lines(data), at_most);
  std::istringstream in(data);
  std::string line;
  std::getline(in, line);  // header
  for (int i = 0; std::getline(in, line); ++i) {
    EXPECT_EQ(line.substr(line.rfind(',') + 1), std::to_string(i)) << line;
  }
}

void expect_crash_report(const Exit& e, const std::string& err, const fs::path& csv, int signal) {
  ASSERT_FALSE(e.timed_out) << err;
  EXPECT_TRUE(e.signalled) << "exit " << e.code << "\n" << err;
  EXPECT_EQ(e.code, signal) << err;
  EXPECT_NE(err.find("in node 'boom' (fault.fail), in process() at packet stamp " +
                     std::to_string(666666667) + " ns"),
            std::string::npos)
      << err;
  EXPECT_FALSE(fs::exists(csv)) << "a crashed run must not produce the final file";
  expect_rows_prefix(slurp(csv.string() + ".partial"), 21);  // header + packets 0..19 at most
}

TEST_F(Faults, SegfaultInProcessNamesTheNodeAndKeepsTheRows) {
  FURROW_SKIP_UNDER_ASAN(
      "ASan's SIGSEGV handler answers before Furrow's crash handler, which is what this test "
      "checks");
  const fs::path csv = dir_ / "out" / "values.csv";
  const fs::path g = graph("segv", 20, csv, "{count: 100, rate_hz: 30}");
  Child c = spawn(cat({"run", g.string(), "--threads", "1"}, faults_args()), dir_);
  const Exit e = wait_for(c.pid);
  expect_crash_report(e, slurp(c.err_file), csv, SIGSEGV);
}

TEST_F(Faults, AbortInProcessNamesTheNodeAndKeepsTheRows) {
  const fs::path csv = dir_ / "out" / "values.csv";
  const fs::path g = graph("abort", 20, csv, "{count: 100, rate_hz: 30}");
  Child c = spawn(cat({"run", g.string(), "--threads", "1"}, faults_args()), dir_);
  const Exit e = wait_for(c.pid);
  expect_crash_report(e, slurp(c.err_file), csv, SIGABRT);
}

TEST_F(Faults, ExitInProcessIsAFailureNamingTheNode) {
  FURROW_SKIP_UNDER_ASAN(
      "LeakSanitizer turns the node's exit(0) into exit status 23 before Furrow's exit hook can "
      "report it");
  const fs::path csv = dir_ / "values.csv";
  const fs::path g = graph("exit", 20, csv, "{count: 100, rate_hz: 30}");
  Child c = spawn(cat({"run", g.string(), "--threads", "1"}, faults_args()), dir_);
  const Exit e = wait_for(c.pid);
  const std::string err = slurp(c.err_file);
  ASSERT_FALSE(e.timed_out);
  EXPECT_FALSE(e.signalled);
  EXPECT_EQ(e.code, 1) << "exit(0) inside a node must not look like success\n" << err;
  EXPECT_NE(err.find("exit() was called in node 'boom' (fault.fail), in process()"),
            std::string::npos)
      << err;
  expect_rows_prefix(slurp(csv.string() + ".partial"), 21);
}

TEST_F(Faults, NonStdExceptionsFromOpenAndCloseAreNodeErrors) {
  for (const char* where : {"open", "close"}) {
    const fs::path g = dir_ / "throw.yaml";
    std::ofstream(g) << "nodes:\n"
                        "  - id: counter\n    type: util.counter\n    params: {count: 5}\n"
                        "  - id: bad\n    type: fault.open\n    params: {where: " << where << "}\n"
                        "    inputs: {in: counter.out}\n";
    Child c = spawn(cat({"run", g.string()}, faults_args()), dir_);
    const Exit e = wait_for(c.pid);
    const std::string err = slurp(c.err_file);
    ASSERT_FALSE(e.timed_out);
    EXPECT_FALSE(e.signalled) << where << ": std::terminate?\n" << err;
    EXPECT_EQ(e.code, 1) << where << "\n" << err;
    EXPECT_NE(err.find("node 'bad' (fault.open)"), std::string::npos) << err;
    EXPECT_NE(err.find(std::string(where) + "() threw an exception that is not a std::exception"),
              std::string::npos)
        << err;
  }
}

// ---- stuck nodes and signals --------------------------------------------------------------------

// A node stuck in process() (it ignores stop requests) and Ctrl-C: the run gives up after the
// drain timeout, names the node and its packet, closes the other sink (which keeps its rows) and
// exits 1, in both modes. Before: still running 30 s after SIGINT.
TEST_F(Faults, StuckNodePlusSigintExitsAfterTheDrainTimeoutNamingIt) {
  for (const char* mode : {"live", "replay"}) {
    SCOPED_TRACE(mode);
    fs::remove(dir_ / "marker");
    const fs::path csv = dir_ / (std::string(mode) + "_values.csv");
    const fs::path other = dir_ / (std::string(mode) + "_other.csv");
    const fs::path g =
        graph("hang", 10, csv, "{count: 0, rate_hz: 100}",
              "  - id: other\n    type: util.csv_sink\n    params: {path: " + other.string() +
                  "}\n    inputs: {in: counter.out}\n");
    Child c = spawn(cat({"run", g.string(), "--mode", mode, "--drain-timeout", "0.5"}, faults_args()),
                    dir_);
    ASSERT_TRUE(wait_until([&] { return fs::exists(dir_ / "marker"); })) << slurp(c.err_file);
    ASSERT_EQ(::kill(c.pid, SIGINT), 0);
    const Exit e = wait_for(c.pid);
    const std::string err = slurp(c.err_file);
    ASSERT_FALSE(e.timed_out) << "still running " << kGuardS << " s after SIGINT\n" << err;
    EXPECT_FALSE(e.signalled) << err;
    EXPECT_EQ(e.code, 1) << err;
    EXPECT_NE(err.find("node 'boom' (fault.fail) stuck in process() at packet stamp 100000000 ns"),
              std::string::npos)
        << err;
    // The other sink was closed: whole lines, kept aside as the run failed.
    const std::string rows = slurp(other.string() + ".partial");
    expect_whole_csv_lines(rows);
    EXPECT_GE(count_lines(rows), 11u);
  }
}

// Ctrl-C twice, 20 ms apart: the second stops draining, but what was computed is still closed
// and committed under the final name. Before: an empty file in 4 of 4 tries.
TEST_F(Faults, DoubleCtrlCKeepsTheOutput) {
  const fs::path g = dir_ / "endless.yaml";
  const fs::path csv = dir_ / "endless.csv";
  std::ofstream(g) << "nodes:\n"
                      "  - id: counter\n    type: util.counter\n    params: {count: 0, rate_hz: 500}\n"
                      "  - id: sink\n    type: util.csv_sink\n    params: {path: " << csv.string() << "}\n"
                      "    inputs: {in: counter.out}\n";
  Child c = spawn({"run", g.string(), "--mode", "live"}, dir_);
  ASSERT_TRUE(wait_until([&] { return count_lines(slurp(csv.string() + ".partial")) > 20; }))
      << slurp(c.err_file);
  ASSERT_EQ(::kill(c.pid, SIGINT), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ::kill(c.pid, SIGINT);
  const Exit e = wait_for(c.pid);
  const std::string err = slurp(c.err_file);
  ASSERT_FALSE(e.timed_out);
  EXPECT_FALSE(e.signalled) << err;
  EXPECT_EQ(e.code, 130) << err;
  const std::string data = slurp(csv);
  expect_whole_csv_lines(data);
  EXPECT_GT(count_lines(data), 20u);
  EXPECT_FALSE(fs::exists(csv.string() + ".partial"));
}

// SIGKILL in the middle of a replay: every line computed up to a fraction of a second before is
// on disk, whole, in the .partial file; the earlier result under the final name is untouched.
TEST_F(Faults, SigkillLeavesWholeLinesAndTheEarlierResult) {
  const fs::path csv = dir_ / "values.csv";
  std::ofstream(csv) << "stamp_ns,type,value\n0,Scalar,0\n";  // an earlier good result
  const std::string earlier = slurp(csv);
  const fs::path g = dir_ / "slow.yaml";
  std::ofstream(g) << "nodes:\n"
                      "  - id: counter\n    type: util.counter\n    params: {count: 100000}\n"
                      "  - id: slow\n    type: util.sleep\n    params: {duration_s: 0.002}\n"
                      "    inputs: {in: counter.out}\n"
                      "  - id: sink\n    type: util.csv_sink\n    params: {path: " << csv.string() << "}\n"
                      "    inputs: {in: slow.out}\n";
  Child c = spawn({"run", g.string()}, dir_);
  // Lines must appear while the run goes on (before: nothing until close).
  ASSERT_TRUE(wait_until([&] { return count_lines(slurp(csv.string() + ".partial")) > 50; }))
      << slurp(c.err_file);
  ASSERT_EQ(::kill(c.pid, SIGKILL), 0);
  wait_for(c.pid);
  const std::string data = slurp(csv.string() + ".partial");
  expect_whole_csv_lines(data);
  EXPECT_GT(count_lines(data), 50u);
  EXPECT_EQ(slurp(csv), earlier) << "the earlier result was destroyed";
}

// A failing re-run into the folder of a good result: the good file stays, the failed run's rows
// are kept beside it. In replay the rows kept are exactly those before the failing packet.
TEST_F(Faults, FailedRerunKeepsTheEarlierResult) {
  const fs::path csv = dir_ / "out" / "values.csv";
  const fs::path good = graph("error", 1000, csv, "{count: 30}");
  Child a = spawn(cat({"run", good.string()}, faults_args()), dir_);
  ASSERT_EQ(wait_for(a.pid).code, 0) << slurp(a.err_file);
  const std::string result = slurp(csv);
  ASSERT_EQ(count_lines(result), 31u);

  const fs::path bad = graph("error", 5, csv, "{count: 30}");
  for (int k = 0; k < 3; ++k) {
    Child b = spawn(cat({"run", bad.string()}, faults_args()), dir_);
    const Exit e = wait_for(b.pid);
    const std::string err = slurp(b.err_file);
    EXPECT_EQ(e.code, 1) << err;
    EXPECT_NE(err.find("failing on purpose"), std::string::npos) << err;
    EXPECT_NE(err.find("values.csv.partial"), std::string::npos) << "says where the rows are\n"
                                                                 << err;
    EXPECT_EQ(slurp(csv), result) << "the failed run replaced the earlier result";
    EXPECT_EQ(count_lines(slurp(csv.string() + ".partial")), 6u);  // header + packets 0..4
  }
}

}  // namespace
