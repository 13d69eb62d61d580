// SPDX-License-Identifier: Apache-2.0
// The real `furrow` binary as a subprocess: run, check, and SIGINT.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "child_process.hpp"

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

using furrow::test::Child;
using furrow::test::count_lines;
using furrow::test::slurp;

Child spawn(const std::vector<std::string>& args, const fs::path& dir) {
  return furrow::test::spawn_furrow(args, dir);
}

// Waits up to `timeout_s`; returns the exit status (128 + signal when signalled), or -1 on
// timeout (the child is then killed).
int wait_for(pid_t pid, double timeout_s, bool* signalled = nullptr) {
  const furrow::test::Exit e = furrow::test::wait_exit(pid, timeout_s);
  if (signalled) *signalled = e.signalled;
  if (e.timed_out) return -1;
  return e.signalled ? 128 + e.code : e.code;
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(FURROW_TEST_BINARY)) << FURROW_TEST_BINARY;
    dir_ = fs::temp_directory_path() /
           ("furrow_cli_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(Cli, RunHelloWrites301Lines) {
  const fs::path out = dir_ / "hello";
  Child c = spawn({"run", "graphs/hello.yaml", "--var", "out=" + out.string()}, dir_);
  const int rc = wait_for(c.pid, 60);
  ASSERT_EQ(rc, 0) << slurp(c.err_file);
  const std::string csv = slurp(out / "values.csv");
  EXPECT_EQ(count_lines(csv), 301u) << slurp(c.err_file);
  EXPECT_EQ(csv.rfind("stamp_ns,type,value\n0,Scalar,1\n", 0), 0u) << csv.substr(0, 80);
  EXPECT_NE(csv.find("\n9966666667,Scalar,150.5\n"), std::string::npos) << "last value";
}

TEST_F(Cli, CheckOnABadGraphExits2WithFileAndLine) {
  const fs::path graph = dir_ / "bad.yaml";
  std::ofstream(graph) << "nodes:\n  - id: counter\n    type: util.counter\n"
                          "  - id: s\n    type: util.scal\n    inputs: {in: counter.out}\n";
  Child c = spawn({"check", graph.string()}, dir_);
  const int rc = wait_for(c.pid, 60);
  EXPECT_EQ(rc, 2);
  const std::string err = slurp(c.err_file);
  EXPECT_NE(err.find(graph.string() + ":5:"), std::string::npos) << err;
  EXPECT_NE(err.find("util.scale"), std::string::npos) << err;
}

TEST_F(Cli, CheckOnAGoodGraphExits0) {
  Child c = spawn({"check", "graphs/hello.yaml"}, dir_);
  EXPECT_EQ(wait_for(c.pid, 60), 0) << slurp(c.err_file);
  EXPECT_NE(slurp(dir_ / "stdout.txt").find("ok (3 nodes, 2 edges)"), std::string::npos);
}

// A signal that ends a run (Ctrl-C, `kill`, a closed ssh session): the sources stop, the graph
// drains, the sink's file is complete under its final name, exit 130.
void expect_signal_stops_and_flushes(const fs::path& dir, int sig, const char* name) {
  SCOPED_TRACE(name);
  const fs::path graph = dir / (std::string("endless_") + name + ".yaml");
  const fs::path csv = dir / (std::string("endless_") + name + ".csv");
  std::ofstream(graph) << "nodes:\n"
                          "  - id: counter\n    type: util.counter\n"
                          "    params: {count: 0, rate_hz: 2000}\n"
                          "  - id: sink\n    type: util.csv_sink\n"
                          "    params: {path: " << csv.string() << "}\n"
                          "    inputs: {in: counter.out}\n";
  Child c = spawn({"run", graph.string(), "--mode", "live"}, dir);
  // Wait until it is running for real (the file exists and has data), then the signal.
  const auto deadline = Clock::now() + std::chrono::seconds(20);
  const fs::path partial = csv.string() + ".partial";  // where lines go while it runs
  while (Clock::now() < deadline && (!fs::exists(partial) || fs::file_size(partial) == 0)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_EQ(::kill(c.pid, sig), 0);
  bool signalled = false;
  const int rc = wait_for(c.pid, 5.0, &signalled);
  ASSERT_NE(rc, -1) << "furrow did not exit within 5 s of " << name;
  EXPECT_FALSE(signalled) << "killed by " << name << " instead of stopping:\n" << slurp(c.err_file);
  EXPECT_EQ(rc, 130) << slurp(c.err_file);
  const std::string data = slurp(csv);
  ASSERT_FALSE(data.empty()) << "no " << csv << " (only the .partial?)";
  EXPECT_EQ(data.back(), '\n') << "last line incomplete: the sink was not flushed";
  EXPECT_GT(count_lines(data), 2u);
  EXPECT_NE(slurp(c.err_file).find("stopped by signal"), std::string::npos);
}

TEST_F(Cli, SigintStopsAnEndlessRunWith130AndFlushesTheSink) {
  expect_signal_stops_and_flushes(dir_, SIGINT, "SIGINT");
}

// Issue 17 probe: SIGHUP (the terminal or ssh session of a run closed) killed furrow, leaving only
// values.csv.partial; SIGTERM (plain `kill`) must stop the same way as Ctrl-C.
TEST_F(Cli, SigtermAndSighupStopLikeCtrlC) {
  expect_signal_stops_and_flushes(dir_, SIGTERM, "SIGTERM");
  struct sigaction hup {};
  ::sigaction(SIGHUP, nullptr, &hup);
  // Under nohup the child inherits an ignored SIGHUP, and furrow rightly keeps ignoring it.
  if (hup.sa_handler == SIG_IGN) GTEST_SKIP() << "SIGHUP is ignored here (nohup)";
  expect_signal_stops_and_flushes(dir_, SIGHUP, "SIGHUP");
}

// `seed` twice in a scenario: an error at the second one's line (the shared duplicate-key check),
// and a seconds value beyond int64 nanoseconds is refused instead of overflowing.
TEST_F(Cli, ScenarioWithADuplicateKeyOrHugeSecondsIsRefused) {
  // `furrow sim` is compiled in with the sim plugin; a FURROW_PLUGINS tree without it (the ASan
  // stage) has no such verb.
  if (!fs::exists(fs::path(FURROW_TEST_PLUGIN_DIR) / "libfurrow_sim.so")) {
    GTEST_SKIP() << "built without the sim plugin: no `furrow sim`";
  }
  const fs::path dup = dir_ / "dup.yaml";
  std::ofstream(dup) << "name: d\nseed: 1\nduration_s: 1\nseed: 2\n";
  Child c = spawn({"sim", dup.string(), "--out", (dir_ / "ds").string()}, dir_);
  const int rc = wait_for(c.pid, 60);
  const std::string err = slurp(c.err_file);
  if (rc == 2 && err.find("unknown verb 'sim'") != std::string::npos) GTEST_SKIP() << "no sim verb";
  EXPECT_NE(rc, 0) << err;
  EXPECT_NE(err.find(dup.string() + ":4:1: duplicate key 'seed' (first at line 2)"),
            std::string::npos)
      << err;
  EXPECT_FALSE(fs::exists(dir_ / "ds"));
}

}  // namespace

// `furrow freeze`: the frozen file runs to the same packets as the source graph with the same
// options, holds every parameter explicitly and no ${var}.
TEST_F(Cli, FreezeGivesAStandaloneGraphThatRunsTheSame) {
  const fs::path out_a = dir_ / "a";
  const fs::path out_b = dir_ / "b";
  const fs::path frozen = dir_ / "frozen.yaml";
  Child f = spawn({"freeze", "graphs/hello.yaml", "--var", "out=" + out_b.string(), "--set",
                   "scale.gain=2.25", "-o", frozen.string()},
                  dir_);
  ASSERT_EQ(wait_for(f.pid, 60), 0) << slurp(f.err_file);
  const std::string text = slurp(frozen);
  EXPECT_EQ(text.find("${"), std::string::npos) << text;
  EXPECT_NE(text.find("gain: 2.25"), std::string::npos) << text;
  EXPECT_NE(text.find("step: 1"), std::string::npos) << "defaults are pinned:\n" << text;
  EXPECT_NE(text.find("# from: graphs/hello.yaml --var out="), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(frozen.string() + ".partial"));

  Child a = spawn({"run", "graphs/hello.yaml", "--var", "out=" + out_a.string(), "--set",
                   "scale.gain=2.25"},
                  dir_);
  ASSERT_EQ(wait_for(a.pid, 60), 0) << slurp(a.err_file);
  Child b = spawn({"run", frozen.string()}, dir_);
  ASSERT_EQ(wait_for(b.pid, 60), 0) << slurp(b.err_file);
  const std::string csv_a = slurp(out_a / "values.csv");
  EXPECT_EQ(count_lines(csv_a), 301u);
  EXPECT_EQ(csv_a, slurp(out_b / "values.csv"));
}

// A relative path that resolved against the source graph's folder is pinned to an absolute one,
// so the frozen file can be stored anywhere.
TEST_F(Cli, FreezePinsPathsRelativeToTheGraphFolder) {
  const fs::path gdir = dir_ / "graphs";
  fs::create_directories(gdir / "results");
  std::ofstream(gdir / "g.yaml") << "nodes:\n  - id: counter\n    type: util.counter\n"
                                    "    params: {count: 3}\n"
                                    "  - id: sink\n    type: util.csv_sink\n"
                                    "    params: {path: results/v.csv}\n"
                                    "    inputs: {in: counter.out}\n";
  const fs::path frozen = dir_ / "elsewhere.yaml";
  Child f = spawn({"freeze", (gdir / "g.yaml").string(), "-o", frozen.string()}, dir_);
  ASSERT_EQ(wait_for(f.pid, 60), 0) << slurp(f.err_file);
  const std::string text = slurp(frozen);
  EXPECT_NE(text.find("path: \"" + (gdir / "results" / "v.csv").string() + "\""), std::string::npos)
      << text;
  Child r = spawn({"run", frozen.string()}, dir_);
  ASSERT_EQ(wait_for(r.pid, 60), 0) << slurp(r.err_file);
  EXPECT_EQ(count_lines(slurp(gdir / "results" / "v.csv")), 4u);
}

// A graph with a subgraph freezes to the expanded graph (dotted ids, no include), which runs to
// the same packets; --set and --var reach the included nodes and variables.
TEST_F(Cli, FreezeExpandsSubgraphs) {
  const fs::path gdir = dir_ / "graphs";
  fs::create_directories(gdir / "chains");
  std::ofstream(gdir / "chains" / "twice.yaml")
      << "inputs: {in: x}\noutputs: {out: s2.out}\nvars: {gain: \"2\"}\nnodes:\n"
         "  - id: s1\n    type: util.scale\n    params: {gain: \"${gain}\"}\n    inputs: {in: inputs.in}\n"
         "  - id: s2\n    type: util.scale\n    inputs: {in: s1.out}\n";
  std::ofstream(gdir / "g.yaml") << "vars: {out: o}\nnodes:\n  - id: counter\n    type: util.counter\n"
                                    "    params: {count: 5}\n"
                                    "  - id: a\n    include: chains/twice.yaml\n    inputs: {in: counter.out}\n"
                                    "  - id: sink\n    type: util.csv_sink\n"
                                    "    params: {path: \"${out}/v.csv\"}\n    inputs: {in: a.out}\n";
  const fs::path frozen = dir_ / "frozen.yaml";
  const std::vector<std::string> opts = {"--var", "a.gain=3", "--set", "a.s2.offset=1"};
  std::vector<std::string> args = {"freeze", (gdir / "g.yaml").string()};
  args.insert(args.end(), opts.begin(), opts.end());
  args.insert(args.end(), {"--var", "out=" + (dir_ / "b").string(), "-o", frozen.string()});
  Child f = spawn(args, dir_);
  ASSERT_EQ(wait_for(f.pid, 60), 0) << slurp(f.err_file);
  const std::string text = slurp(frozen);
  EXPECT_EQ(text.find("include:"), std::string::npos) << text;
  EXPECT_NE(text.find("#   a: " + (gdir / "chains" / "twice.yaml").string()), std::string::npos) << text;
  EXPECT_NE(text.find("id: a.s1"), std::string::npos) << text;
  EXPECT_NE(text.find("in: a.s1.out"), std::string::npos) << text;
  EXPECT_NE(text.find("gain: 3"), std::string::npos) << text;
  args = {"run", (gdir / "g.yaml").string()};
  args.insert(args.end(), opts.begin(), opts.end());
  args.insert(args.end(), {"--var", "out=" + (dir_ / "a").string()});
  Child a = spawn(args, dir_);
  ASSERT_EQ(wait_for(a.pid, 60), 0) << slurp(a.err_file);
  Child b = spawn({"run", frozen.string()}, dir_);
  ASSERT_EQ(wait_for(b.pid, 60), 0) << slurp(b.err_file);
  const std::string csv = slurp(dir_ / "a" / "v.csv");
  EXPECT_EQ(count_lines(csv), 6u);
  EXPECT_NE(csv.find(",Scalar,7"), std::string::npos) << csv;  // s2(s1(2)) = 1 * (3 * 2) + 1
  EXPECT_EQ(csv, slurp(dir_ / "b" / "v.csv"));
}

TEST_F(Cli, FreezeOfAnInvalidGraphExits2AndWritesNothing) {
  const fs::path frozen = dir_ / "never.yaml";
  Child f = spawn({"freeze", "graphs/hello.yaml", "--set", "scale.gian=2", "-o", frozen.string()},
                  dir_);
  EXPECT_EQ(wait_for(f.pid, 60), 2);
  EXPECT_NE(slurp(f.err_file).find("gian"), std::string::npos) << slurp(f.err_file);
  EXPECT_FALSE(fs::exists(frozen));
}

namespace {

// One verb's command line: an option it has, one that takes a value, and the exit status of a
// run missing only that value (2 everywhere: every verb parses through CLI11, cli_parse.hpp).
struct VerbCase {
  std::vector<std::string> verb;  // "calibrate mono" is two words
  std::vector<std::string> options;  // some of the options --help must list
  std::string value_option;          // given last, without its value
};

const std::vector<VerbCase>& verb_cases() {
  static const std::vector<VerbCase> cases = {
      {{"run"}, {"--var", "--set", "--mode", "--threads", "--stats", "--max-degraded"}, "--trace"},
      {{"check"}, {"--var", "--set", "--plugin-path", "--allow-insecure-plugins"}, "--var"},
      {{"dot"}, {"--var", "--set", "--plugin-path"}, "--set"},
      {{"freeze"}, {"--var", "--set", "-o,--output"}, "--output"},
      {{"nodes"}, {"--markdown", "--set", "--plugin-path"}, "--plugin-path"},
      {{"eval"}, {"--est", "--gt", "--align", "--segments", "--json", "--plots"}, "--gt"},
      {{"sim"}, {"--out", "--seed", "--force", "--quiet"}, "--seed"},
      {{"calibrate", "mono"}, {"--images", "--pattern", "--square", "--out"}, "--square"},
      {{"calibrate", "range-curve"}, {"--csv", "--model", "--out"}, "--model"},
      {{"ab"}, {"--out", "--jobs", "--shard", "--dry-run", "--furrow"}, "--shard"},
      {{"view"}, {"--dataset", "--port", "--bind"}, "--port"},
      {{"import"}, {"--images", "--fps", "--gt", "--focal", "--out"}, "--fps"},
  };
  return cases;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& w : v) s += (s.empty() ? "" : " ") + w;
  return s;
}

}  // namespace

// Every verb has its own --help (exit 0, its options listed), and the same usage errors: an
// unknown option exits 2 naming it (with a did-you-mean when one is close), a missing value
// exits 2 naming the option.
TEST_F(Cli, EveryVerbHasHelpAndTheSameUsageErrors) {
  for (const VerbCase& c : verb_cases()) {
    const std::string name = "furrow " + joined(c.verb);
    auto args = [&](std::vector<std::string> more) {
      std::vector<std::string> a = c.verb;
      a.insert(a.end(), more.begin(), more.end());
      return a;
    };
    Child h = spawn(args({"--help"}), dir_);
    const int rc = wait_for(h.pid, 60);
    const std::string err = slurp(h.err_file);
    if (rc == 2 && err.find("unknown verb") != std::string::npos) continue;  // not built here
    ASSERT_EQ(rc, 0) << name << " --help\n" << err;
    const std::string help = slurp(h.out_file);
    for (const auto& o : c.options) EXPECT_NE(help.find(o), std::string::npos) << name << ": " << o << "\n" << help;

    Child u = spawn(args({"--frobnicate"}), dir_);
    EXPECT_EQ(wait_for(u.pid, 60), 2) << name;
    const std::string uerr = slurp(u.err_file);
    EXPECT_NE(uerr.find(name + ": unknown option '--frobnicate'"), std::string::npos) << uerr;
    EXPECT_NE(uerr.find("(see " + name + " --help)"), std::string::npos) << uerr;

    Child m = spawn(args({c.value_option}), dir_);
    EXPECT_EQ(wait_for(m.pid, 60), 2) << name << " " << c.value_option;
    const std::string merr = slurp(m.err_file);
    EXPECT_NE(merr.find(c.value_option + " needs a value"), std::string::npos) << name << "\n" << merr;
  }
}

TEST_F(Cli, AMistypedOptionGetsADidYouMean) {
  Child c = spawn({"run", "graphs/hello.yaml", "--stat"}, dir_);
  EXPECT_EQ(wait_for(c.pid, 60), 2);
  EXPECT_NE(slurp(c.err_file).find("unknown option '--stat'; did you mean --stats?"),
            std::string::npos)
      << slurp(c.err_file);
  Child v = spawn({"check", "graphs/hello.yaml", "--vars", "out=x"}, dir_);
  EXPECT_EQ(wait_for(v.pid, 60), 2);
  EXPECT_NE(slurp(v.err_file).find("did you mean --var?"), std::string::npos) << slurp(v.err_file);
}

TEST_F(Cli, BadValuesNameTheOptionAndRepeatedVarsAllCount) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> bad = {
      {{"run", "graphs/hello.yaml", "--threads", "0"}, "--threads"},
      {{"run", "graphs/hello.yaml", "--mode", "fast"}, "--mode expects replay or live, got 'fast'"},
      {{"run", "graphs/hello.yaml", "--max-degraded", "2"}, "--max-degraded expects a share"},
      {{"run", "graphs/hello.yaml", "--drain-timeout", "x"}, "--drain-timeout expects seconds"},
      {{"check", "graphs/hello.yaml", "--var", "=1"}, "--var expects NAME=VALUE, got '=1'"},
      {{"check", "graphs/hello.yaml", "graphs/hello.yaml"}, "expects one graph file"},
  };
  for (const auto& [args, piece] : bad) {
    Child c = spawn(args, dir_);
    EXPECT_EQ(wait_for(c.pid, 60), 2) << piece;
    EXPECT_NE(slurp(c.err_file).find(piece), std::string::npos) << slurp(c.err_file);
  }
  // check takes run's options (the service: `furrow check G $FURROW_ARGS`, then run with them).
  Child k = spawn({"check", "graphs/hello.yaml", "--threads", "2", "--mode", "live", "--stats"}, dir_);
  EXPECT_EQ(wait_for(k.pid, 60), 0) << slurp(k.err_file);
  Child kb = spawn({"check", "graphs/hello.yaml", "--threads", "0"}, dir_);
  EXPECT_EQ(wait_for(kb.pid, 60), 2) << "a bad run option fails the check already";
  // --var and --set are repeatable, before or after the graph, and each takes one value.
  const fs::path out = dir_ / "out.csv";
  Child f = spawn({"freeze", "--var", "out=" + out.string(), "graphs/hello.yaml", "--set",
                   "scale.gain=3", "--set", "scale.offset=0.5"},
                  dir_);
  ASSERT_EQ(wait_for(f.pid, 60), 0) << slurp(f.err_file);
  const std::string text = slurp(f.out_file);
  EXPECT_NE(text.find("gain: 3"), std::string::npos) << text;
  EXPECT_NE(text.find(out.string()), std::string::npos) << text;
}

// --trace writes JSON a real parser reads whatever the node ids. The hand-written writer it
// replaced formatted each event into a 256-byte buffer, so a long id (subgraph ids grow with
// nesting) cut the event off and the file was not JSON any more.
TEST_F(Cli, TraceIsValidJsonWithLongNodeIds) {
  const std::string id = "scale_" + std::string(240, 'x');
  const fs::path graph = dir_ / "long.yaml";
  std::ofstream(graph) << "nodes:\n  - id: counter\n    type: util.counter\n    params: {count: 5}\n"
                       << "  - id: " << id << "\n    type: util.scale\n    inputs: {in: counter.out}\n";
  const fs::path trace = dir_ / "trace.json";
  Child c = spawn({"run", graph.string(), "--trace", trace.string()}, dir_);
  ASSERT_EQ(wait_for(c.pid, 60), 0) << slurp(c.err_file);
  const auto j = nlohmann::json::parse(slurp(trace), nullptr, /*allow_exceptions=*/false);
  ASSERT_FALSE(j.is_discarded()) << slurp(trace).substr(0, 600);
  int calls = 0;
  for (const auto& e : j["traceEvents"]) {
    if (e["ph"] == "X" && e["name"] == id) {
      ++calls;
      EXPECT_EQ(e["cat"], "util.scale");
      EXPECT_GE(e["dur"].get<double>(), 0.0);
    }
  }
  EXPECT_EQ(calls, 5);
}
