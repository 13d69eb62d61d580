// SPDX-License-Identifier: Apache-2.0
// Executor: determinism across thread counts, merge ordering, `latest` drops, back-pressure,
// clean stops on node failures and on the stop flag. Nodes: the real util plugin and the
// in-process test types of test_nodes.hpp. Assertions are about orders and counts, never speeds.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/registry.hpp"
#include "test_nodes.hpp"

namespace fs = std::filesystem;
using furrow::RunMode;
using furrow::test::Record;
using furrow::test::Store;

namespace {

furrow::NodeRegistry& registry() {
  static furrow::NodeRegistry* r = [] {
    auto* reg = new furrow::NodeRegistry;
    reg->load_library(fs::path(FURROW_TEST_PLUGIN_DIR) / "libfurrow_util.so");
    furrow::test::add_test_types(*reg);
    return reg;
  }();
  return *r;
}

furrow::ValidatedGraph validate(const std::string& yaml, const furrow::GraphOptions& o = {}) {
  EXPECT_NE(registry().find("util.counter"), nullptr)
      << (registry().errors().empty() ? "util plugin missing" : registry().errors()[0].message);
  return furrow::validate_graph(furrow::parse_graph_string(yaml, "test.yaml", o), registry());
}

const furrow::NodeStats& stats(const furrow::RunResult& r, const std::string& id) {
  for (const auto& n : r.nodes) {
    if (n.id == id) return n;
  }
  throw std::runtime_error("no node " + id);
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("furrow_exec_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::vector<std::string> read_lines(const fs::path& file, bool* ends_with_newline = nullptr) {
  std::ifstream f(file, std::ios::binary);
  std::string all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (ends_with_newline) *ends_with_newline = all.empty() || all.back() == '\n';
  std::vector<std::string> lines;
  std::string cur;
  for (char c : all) {
    if (c == '\n') {
      lines.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) lines.push_back(cur);
  return lines;
}

class ExecutorThreads : public ::testing::TestWithParam<int> {
 protected:
  void SetUp() override { Store::get().clear(); }
  furrow::RunOptions options(RunMode mode = RunMode::kReplay) const {
    furrow::RunOptions o;
    o.mode = mode;
    o.threads = GetParam();
    return o;
  }
};

// Fan-out (fast -> p1, p2), fan-in (sync of p1 and p2; merge of that with the slow branch),
// reentrant pass nodes, a stateful node whose output depends on the order it sees packets in.
const char* kDeterminism = R"(nodes:
  - id: fast
    type: util.counter
    params: {count: 300, rate_hz: 30}
  - id: slow
    type: util.counter
    params: {count: 50, rate_hz: 7, value_start: 1000}
  - id: p1
    type: util.pass
    inputs: {in: fast.out}
  - id: p2
    type: util.pass
    inputs: {in: fast.out}
  - id: s1
    type: util.scale
    params: {gain: 0.5}
    inputs: {in: slow.out}
  - id: sync
    type: util.mux
    input_policy: sync
    inputs: {a: p1.out, b: p2.out}
  - id: merge
    type: util.mux
    inputs: {a: sync.out, b: s1.out}
  - id: acc
    type: t.accum
    inputs: {in: merge.out}
  - id: rec
    type: t.record
    params: {key: det}
    inputs: {a: acc.out, b: p2.out}
)";

std::vector<Record> run_determinism(int threads) {
  Store::get().clear();
  const auto g = validate(kDeterminism);
  furrow::RunOptions o;
  o.threads = threads;
  const auto r = furrow::run_graph(g, o);
  EXPECT_TRUE(r.status.is_ok()) << r.status.message();
  return Store::get().records("det");
}

TEST_P(ExecutorThreads, ReplayIsBitIdenticalAcrossThreadCountsAndRuns) {
  const std::vector<Record> reference = run_determinism(1);
  ASSERT_EQ(reference.size(), 300u + 50u + 300u);
  for (std::size_t i = 1; i < reference.size(); ++i) {
    ASSERT_LE(reference[i - 1].stamp, reference[i].stamp) << "merge order broken at " << i;
  }
  for (int run = 0; run < 3; ++run) {
    const std::vector<Record> out = run_determinism(GetParam());
    ASSERT_EQ(out.size(), reference.size()) << "run " << run;
    std::size_t first_diff = out.size();
    for (std::size_t i = 0; i < out.size(); ++i) {
      if (!(out[i] == reference[i])) {
        first_diff = i;
        break;
      }
    }
    EXPECT_EQ(first_diff, out.size()) << "run " << run << " with " << GetParam()
                                      << " threads differs from 1 thread at record " << first_diff;
  }
}

TEST_P(ExecutorThreads, MergeSeesInterleavedRatesInTimestampOrder) {
  const auto g = validate(R"(nodes:
  - id: cam
    type: t.source
    params: {count: 90, rate_hz: 30, key: m_cam}
  - id: range
    type: t.source
    params: {count: 15, rate_hz: 5, start_s: 0.01, key: m_range}
  - id: p
    type: util.pass
    inputs: {in: cam.out}
  - id: q
    type: util.scale
    inputs: {in: p.out}
  - id: rec
    type: t.record
    params: {key: merge}
    inputs: {a: q.out, b: range.out}
)");
  const auto r = furrow::run_graph(g, options());
  ASSERT_TRUE(r.status.is_ok()) << r.status.message();
  const auto rec = Store::get().records("merge");
  ASSERT_EQ(rec.size(), 105u);
  int a = 0, b = 0;
  for (std::size_t i = 0; i < rec.size(); ++i) {
    if (i > 0) {
      EXPECT_LE(rec[i - 1].stamp, rec[i].stamp) << "at " << i;
    }
    EXPECT_NE(rec[i].port, 2) << "merge must deliver one packet per call";
    (rec[i].port == 0 ? a : b)++;
  }
  EXPECT_EQ(a, 90);
  EXPECT_EQ(b, 15);
  EXPECT_EQ(stats(r, "rec").calls, 105);
  EXPECT_EQ(stats(r, "cam").emitted, 90);
}

// A slow consumer behind a `latest` edge in live mode: stale packets are dropped and counted, and
// what was handled plus what was dropped is everything that was sent.
TEST_P(ExecutorThreads, LatestEdgeDropsAndCountsUnderASlowConsumer) {
  const auto g = validate(R"(nodes:
  - id: src
    type: t.source
    params: {count: 200, rate_hz: 1000, key: lat_src}
  - id: slow
    type: t.slow
    params: {duration_s: 0.005, source_key: lat_src, key: lat_slow}
    inputs:
      in: {from: src.out, queue: latest}
  - id: rec
    type: t.record
    params: {key: lat_rec}
    inputs: {a: slow.out}
)");
  const auto r = furrow::run_graph(g, options(RunMode::kLive));
  ASSERT_TRUE(r.status.is_ok()) << r.status.message();
  const auto& src = stats(r, "src");
  const auto& slow = stats(r, "slow");
  EXPECT_EQ(src.emitted, 200);
  EXPECT_GT(slow.dropped, 0) << "200 packets in 0.2 s into a node taking 5 ms each";
  EXPECT_EQ(slow.calls + slow.dropped, src.emitted)
      << "calls " << slow.calls << " + dropped " << slow.dropped << " != emitted " << src.emitted;
  EXPECT_EQ(static_cast<std::int64_t>(Store::get().records("lat_rec").size()), slow.calls);
  EXPECT_EQ(stats(r, "rec").dropped, 0);
}

// A bounded fifo into a slow node in live mode: the source is held back, so what is in flight
// between them stays near the capacity, and nothing is dropped.
TEST_P(ExecutorThreads, FifoBackPressureBoundsWhatIsInFlight) {
  constexpr int kCapacity = 4;
  constexpr int kSlack = 4;
  const auto g = validate(R"(nodes:
  - id: src
    type: t.source
    params: {count: 100, rate_hz: 1000, key: bp_src}
  - id: slow
    type: t.slow
    params: {duration_s: 0.002, source_key: bp_src, key: bp_slow}
    inputs:
      in: {from: src.out, capacity: 4}
  - id: rec
    type: t.record
    params: {key: bp_rec}
    inputs: {a: slow.out}
)");
  furrow::RunOptions o = options(RunMode::kLive);
  o.realtime_factor = 0;  // as fast as possible: only back-pressure holds the source
  const auto r = furrow::run_graph(g, o);
  ASSERT_TRUE(r.status.is_ok()) << r.status.message();
  const auto& slow = stats(r, "slow");
  EXPECT_LE(slow.max_queue, static_cast<std::size_t>(kCapacity + 1));
  for (const auto& n : r.nodes) EXPECT_EQ(n.dropped, 0) << n.id;
  EXPECT_EQ(slow.calls, 100);
  EXPECT_EQ(Store::get().records("bp_rec").size(), 100u);
  const std::int64_t in_flight = Store::get().counter("bp_slow.max_in_flight").load();
  EXPECT_LE(in_flight, kCapacity + kSlack)
      << "packets emitted by the source but not yet handled by the slow node (max)";
}

struct FailCase {
  const char* mode;
  const char* phrase;
};

void run_failing_graph(int threads, const FailCase& fc) {
  Store::get().clear();
  const fs::path dir = temp_dir(std::string("fail_") + fc.mode + std::to_string(threads));
  const fs::path csv = dir / "out.csv";
  furrow::GraphOptions go;
  go.vars["out"] = csv.string();
  go.vars["mode"] = fc.mode;
  const auto g = validate(R"(vars: {out: x, mode: throw}
nodes:
  - id: counter
    type: t.source
    params: {count: 100, rate_hz: 30, key: f_src}
  - id: boom
    type: t.fail
    params: {at: 10, mode: "${mode}", key: f_boom}
    inputs: {in: counter.out}
  - id: sink
    type: util.csv_sink
    params: {path: "${out}"}
    inputs: {in: boom.out}
  - id: rec
    type: t.record
    params: {key: f_rec}
    inputs: {a: counter.out}
)", go);
  furrow::RunOptions o;
  o.threads = threads;
  const auto r = furrow::run_graph(g, o);
  ASSERT_TRUE(r.status.is_error());
  const std::string& m = r.status.message();
  EXPECT_NE(m.find("node 'boom'"), std::string::npos) << m;
  EXPECT_NE(m.find("(t.fail)"), std::string::npos) << m;
  EXPECT_NE(m.find("stamp " + std::to_string(furrow::from_seconds(10.0 / 30.0)) + " ns"),
            std::string::npos) << m;
  EXPECT_NE(m.find(fc.phrase), std::string::npos) << m;
  for (const char* key : {"f_src", "f_boom", "f_rec"}) {
    EXPECT_EQ(Store::get().events(key), (std::vector<std::string>{"open", "close"})) << key;
  }
  // The csv sink was closed: the run failed, so its lines are kept in out.csv.partial (out.csv
  // is not created), one complete line for each of the 10 packets before the failing one (in
  // replay exactly those, whatever the thread timing).
  const auto& sink = stats(r, "sink");
  EXPECT_LE(sink.calls, 10);
  EXPECT_EQ(sink.calls, 10);
  EXPECT_FALSE(fs::exists(csv));
  bool newline = false;
  const auto lines = read_lines(csv.string() + ".partial", &newline);
  EXPECT_TRUE(newline) << "last line incomplete: not flushed";
  ASSERT_EQ(static_cast<std::int64_t>(lines.size()), 1 + sink.calls);
  EXPECT_EQ(lines[0], "stamp_ns,type,value");
  for (std::size_t i = 1; i < lines.size(); ++i) {
    EXPECT_EQ(lines[i], std::to_string(furrow::from_seconds(static_cast<double>(i - 1) / 30.0)) +
                            ",Scalar," + std::to_string(i - 1));
  }
  fs::remove_all(dir);
}

TEST_P(ExecutorThreads, ThrowingNodeStopsCleanly) {
  run_failing_graph(GetParam(), {"throw", "threw: test failure on purpose"});
}

TEST_P(ExecutorThreads, NodeReturningErrorStopsCleanly) {
  run_failing_graph(GetParam(), {"error", "bad packet on purpose"});
}

TEST_P(ExecutorThreads, OpenFailureClosesWhatWasOpened) {
  const auto g = validate(R"(nodes:
  - id: src
    type: t.source
    params: {key: o_src}
  - id: sink
    type: util.csv_sink
    params: {path: /proc/furrow_no_such_dir/out.csv}
    inputs: {in: src.out}
)");
  const auto r = furrow::run_graph(g, options());
  ASSERT_TRUE(r.status.is_error());
  EXPECT_NE(r.status.message().find("node 'sink' (util.csv_sink)"), std::string::npos)
      << r.status.message();
  EXPECT_NE(r.status.message().find("open failed"), std::string::npos) << r.status.message();
  EXPECT_EQ(Store::get().events("o_src"), (std::vector<std::string>{"open", "close"}));
}

// The epoch rings are sized from replay_window (at most that many epochs in flight): any window,
// a power of two or not, gives the same outputs as the default.
TEST_P(ExecutorThreads, ReplayWindowDoesNotChangeOutputs) {
  const std::vector<Record> reference = run_determinism(1);
  const auto g = validate(kDeterminism);
  for (std::size_t window : {1u, 3u, 5u, 200u}) {
    Store::get().clear();
    furrow::RunOptions o = options();
    o.replay_window = window;
    const auto r = furrow::run_graph(g, o);
    ASSERT_TRUE(r.status.is_ok()) << r.status.message();
    const std::vector<Record> out = Store::get().records("det");
    ASSERT_EQ(out.size(), reference.size()) << "window " << window;
    for (std::size_t i = 0; i < out.size(); ++i) {
      ASSERT_TRUE(out[i] == reference[i]) << "window " << window << " differs at record " << i;
    }
  }
}

// A long chain (what bench_executor measures), fanning out at its end into a second chain: every
// packet goes through every node once, in stamp order, whichever thread carries it.
TEST_P(ExecutorThreads, LongChainHandlesEveryPacketInOrder) {
  std::string yaml = "nodes:\n  - {id: src, type: t.source, params: {count: 3000, rate_hz: 1000, key: lc_src}}\n";
  std::string prev = "src";
  for (int i = 0; i < 12; ++i) {
    const std::string id = "p" + std::to_string(i);
    yaml += "  - {id: " + id + ", type: util.pass, inputs: {in: " + prev + ".out}}\n";
    prev = id;
  }
  yaml += "  - {id: q0, type: util.scale, params: {gain: 2}, inputs: {in: p5.out}}\n";
  yaml += "  - {id: q1, type: util.pass, inputs: {in: q0.out}}\n";
  yaml += "  - {id: rec, type: t.record, params: {key: lc}, inputs: {a: " + prev + ".out, b: q1.out}}\n";
  const auto g = validate(yaml);
  const auto r = furrow::run_graph(g, options());
  ASSERT_TRUE(r.status.is_ok()) << r.status.message();
  const auto rec = Store::get().records("lc");
  ASSERT_EQ(rec.size(), 6000u);
  for (std::size_t i = 0; i < rec.size(); ++i) {
    // merge: at equal stamps the first input (a: the long chain) goes first.
    const double k = static_cast<double>(i / 2);
    EXPECT_EQ(rec[i].port, i % 2 == 0 ? 0 : 1) << "at " << i;
    EXPECT_EQ(rec[i].stamp, furrow::from_seconds(k / 1000.0)) << "at " << i;
    EXPECT_EQ(rec[i].value, i % 2 == 0 ? k : 2 * k) << "at " << i;
  }
  for (int i = 0; i < 12; ++i) EXPECT_EQ(stats(r, "p" + std::to_string(i)).calls, 3000);
  EXPECT_EQ(stats(r, "q1").calls, 3000);
  EXPECT_EQ(stats(r, "rec").calls, 6000);
}

INSTANTIATE_TEST_SUITE_P(Threads, ExecutorThreads, ::testing::Values(1, 2, 8),
                         [](const auto& info) { return "t" + std::to_string(info.param); });

// The stop flag (what the CLI's SIGINT handler sets) stops a never-ending source.
class ExecutorStop : public ::testing::TestWithParam<RunMode> {};

TEST_P(ExecutorStop, StopFlagEndsAnEndlessSourceAndClosesEveryNode) {
  Store::get().clear();
  const auto g = validate(R"(nodes:
  - id: src
    type: t.source
    params: {count: 0, rate_hz: 200, key: stop_src}
  - id: p
    type: util.pass
    inputs: {in: src.out}
  - id: rec
    type: t.record
    params: {key: stop_rec}
    inputs: {a: p.out}
)");
  std::atomic<bool> stop{false};
  furrow::RunOptions o;
  o.mode = GetParam();
  o.threads = 2;
  o.stop_flag = &stop;
  o.drain_timeout_s = 2.0;
  using Clock = std::chrono::steady_clock;
  Clock::time_point stop_at;
  std::thread stopper([&] {
    const auto deadline = Clock::now() + std::chrono::seconds(10);
    while (Store::get().records("stop_rec").size() < 20 && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    stop_at = Clock::now();
    stop = true;
  });
  const auto r = furrow::run_graph(g, o);
  const auto returned = Clock::now();
  stopper.join();
  EXPECT_TRUE(r.status.is_ok()) << r.status.message();
  EXPECT_TRUE(r.stopped_by_signal);
  EXPECT_LT(std::chrono::duration<double>(returned - stop_at).count(), 5.0);
  EXPECT_GE(Store::get().records("stop_rec").size(), 20u);
  EXPECT_EQ(Store::get().events("stop_src"), (std::vector<std::string>{"open", "close"}));
  EXPECT_EQ(Store::get().events("stop_rec"), (std::vector<std::string>{"open", "close"}));
}

INSTANTIATE_TEST_SUITE_P(Modes, ExecutorStop, ::testing::Values(RunMode::kReplay, RunMode::kLive),
                         [](const auto& info) { return std::string(furrow::to_string(info.param)); });

// Live mode, a reentrant node whose first call finishes after later ones: what it emits still
// reaches its successor in input order (before: later frames overtook, and a node that checks
// its stamps rejected them, e.g. vo.klt behind the reentrant undistort).
TEST(ExecutorLive, ReentrantNodeKeepsThePacketOrderOfItsSource) {
  Store::get().clear();
  const auto g2 = validate(R"(nodes:
  - id: src
    type: t.source
    params: {count: 60, key: ov_src}
  - id: ov
    type: t.overtake
    params: {key: ov}
    inputs: {in: src.out}
  - id: rec
    type: t.record
    params: {key: ov_rec}
    inputs: {a: ov.out}
)");
  furrow::RunOptions o;
  o.mode = RunMode::kLive;
  o.realtime_factor = 0;
  o.threads = 4;
  const auto r = furrow::run_graph(g2, o);
  ASSERT_TRUE(r.status.is_ok()) << r.status.message();
  const auto recs = Store::get().records("ov_rec");
  ASSERT_EQ(recs.size(), 60u);
  for (std::size_t i = 0; i < recs.size(); ++i) {
    EXPECT_EQ(recs[i].value, static_cast<double>(i)) << "packet " << i << " out of order";
  }
  std::printf("calls that finished before the first one: %lld\n",
              static_cast<long long>(Store::get().counter("ov.overtaken").load()));
}

// Live back-pressure holds a source back only for fifo lanes it feeds through fifo edges: a
// blocked node on another source's branch, or behind a `latest` edge, must not stop it (before:
// any full queue anywhere made every source wait; a slow logger tripped the actuator watchdog).
// The blocked node is opened only once the fast branch got all its packets (or a guard expired).
class ExecutorBackPressure : public ::testing::TestWithParam<const char*> {};

TEST_P(ExecutorBackPressure, BlockedUnrelatedBranchDoesNotHoldTheSourceBack) {
  Store::get().clear();
  const std::string which = GetParam();
  const std::string slow_branch =
      which == std::string("other_source")
          ? "  - id: other\n    type: t.source\n    params: {count: 20, key: bp_other}\n"
            "  - id: gate\n    type: t.gate\n    params: {key: bp_gate}\n"
            "    inputs: {in: {from: other.out, capacity: 1}}\n"
          : "  - id: p\n    type: util.pass\n    inputs: {in: {from: src.out, queue: latest}}\n"
            "  - id: gate\n    type: t.gate\n    params: {key: bp_gate}\n"
            "    inputs: {in: {from: p.out, capacity: 1}}\n";
  const auto g = validate("nodes:\n"
                          "  - id: src\n    type: t.source\n    params: {count: 300, key: bp_src}\n"
                          "  - id: rec\n    type: t.record\n    params: {key: bp_rec}\n"
                          "    inputs: {a: src.out}\n" +
                          slow_branch +
                          "  - id: sink\n    type: t.record\n    params: {key: bp_sink}\n"
                          "    inputs: {a: gate.out}\n");
  std::atomic<std::size_t> at_release{0};
  std::thread opener([&] {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (Store::get().records("bp_rec").size() < 300 &&
           std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    at_release = Store::get().records("bp_rec").size();
    Store::get().counter("bp_gate.open") = 1;
  });
  furrow::RunOptions o;
  o.mode = RunMode::kLive;
  o.realtime_factor = 0;
  o.threads = 4;
  const auto r = furrow::run_graph(g, o);
  opener.join();
  ASSERT_TRUE(r.status.is_ok()) << r.status.message();
  EXPECT_EQ(at_release.load(), 300u) << "the fast branch waited for the blocked one";
  EXPECT_EQ(Store::get().records("bp_rec").size(), 300u);
}

INSTANTIATE_TEST_SUITE_P(Branches, ExecutorBackPressure,
                         ::testing::Values("other_source", "behind_latest"),
                         [](const auto& info) { return std::string(info.param); });

TEST(Executor, StatsTableNamesEveryNode) {
  Store::get().clear();
  const auto g = validate(kDeterminism);
  furrow::RunOptions o;
  o.threads = 2;
  o.collect_stats = true;
  const auto r = furrow::run_graph(g, o);
  ASSERT_TRUE(r.status.is_ok()) << r.status.message();
  ASSERT_EQ(r.nodes.size(), 9u);
  EXPECT_EQ(stats(r, "fast").emitted, 300);
  EXPECT_EQ(stats(r, "merge").calls, 350);
  EXPECT_EQ(stats(r, "sync").calls, 300);
  EXPECT_EQ(stats(r, "sync").dropped, 0);
  const std::string table = furrow::format_stats(r);
  for (const auto& n : r.nodes) EXPECT_NE(table.find(n.id), std::string::npos) << n.id;
  EXPECT_NE(table.find("wall time"), std::string::npos);
}

// ---- Context::degraded ---------------------------------------------------------------------

// 100 packets through t.degrade into a recorder; `params` go to the t.degrade node.
std::string degrade_graph(const std::string& params, const std::string& top = "") {
  return top + R"(nodes:
  - id: src
    type: util.counter
    params: {count: 100, rate_hz: 10}
  - id: d
    type: t.degrade
    params: )" + params + R"(
    inputs: {in: src.out}
  - id: rec
    type: t.record
    params: {key: degrade}
    inputs: {a: d.out}
)";
}

TEST(ExecutorDegraded, CountsPerReasonWarnsOnceAndSummarises) {
  Store::get().clear();
  const auto g = validate(degrade_graph("{every: 2, reason: no_tracks}"));
  furrow::RunOptions o;
  o.threads = 2;
  ::testing::internal::CaptureStderr();
  const auto r = furrow::run_graph(g, o);
  const std::string err = ::testing::internal::GetCapturedStderr();
  ASSERT_TRUE(r.status.is_ok()) << r.status.message();
  const auto& d = stats(r, "d");
  EXPECT_EQ(d.calls, 100);
  EXPECT_EQ(d.degraded, 50);
  ASSERT_EQ(d.degraded_reasons.size(), 1u);
  EXPECT_EQ(d.degraded_reasons.at("no_tracks"), 50);
  EXPECT_EQ(d.counters.at("warnings"), 1);
  // One warning line, at the first degraded call from the 20th on (call 21: 11 degraded), naming
  // node and reason.
  const auto first = err.find("[d] warning: 11 of the first 21 calls without usable output "
                              "(no_tracks 11), more than 5 %");
  EXPECT_NE(first, std::string::npos) << err;
  EXPECT_EQ(err.find("[d] warning", first + 1), std::string::npos) << err;
  EXPECT_EQ(furrow::format_degraded(r),
            "d (t.degrade): 50 of 100 calls (50.0 %) without usable output: no_tracks 50\n");
  EXPECT_NE(furrow::format_stats(r).find("degraded.no_tracks = 50"), std::string::npos);
  EXPECT_EQ(stats(r, "src").degraded, 0);
  EXPECT_EQ(Store::get().records("degrade").size(), 100u);  // degraded calls still emit
}

TEST(ExecutorDegraded, ASmallShareIsSummarisedWithoutAWarning) {
  Store::get().clear();
  // Calls 29, 59, 89: 3 % at each of them, under the 5 % warning share.
  const auto g = validate(degrade_graph("{every: 30, from: 29, reason: weak_peak}"));
  ::testing::internal::CaptureStderr();
  const auto r = furrow::run_graph(g, furrow::RunOptions{});
  const std::string err = ::testing::internal::GetCapturedStderr();
  ASSERT_TRUE(r.status.is_ok()) << r.status.message();
  EXPECT_EQ(stats(r, "d").degraded, 3);
  EXPECT_EQ(stats(r, "d").counters.count("warnings"), 0u);
  EXPECT_EQ(err.find("warning"), std::string::npos) << err;
  EXPECT_EQ(furrow::format_degraded(r),
            "d (t.degrade): 3 of 100 calls (3.0 %) without usable output: weak_peak 3\n");
}

TEST(ExecutorDegraded, TheFirstCallsDoNotWarnOnTheirOwn) {
  Store::get().clear();
  // Only call 0 degrades: 100 % of the first call, 1 % of the run.
  const auto g = validate(degrade_graph("{every: 1000, from: 0}"));
  const auto r = furrow::run_graph(g, furrow::RunOptions{});
  ASSERT_TRUE(r.status.is_ok());
  EXPECT_EQ(stats(r, "d").degraded, 1);
  EXPECT_EQ(stats(r, "d").counters.count("warnings"), 0u);
}

TEST(ExecutorDegraded, MaxDegradedFailsTheRunOnlyAfterEverythingRan) {
  Store::get().clear();
  const auto g = validate(degrade_graph("{every: 4, reason: too_few_tracks}"));  // 25 %
  furrow::RunOptions o;
  o.max_degraded = 0.2;
  const auto r = furrow::run_graph(g, o);
  ASSERT_TRUE(r.status.is_error());
  EXPECT_NE(r.status.message().find("'d' (t.degrade) 25.0 %"), std::string::npos)
      << r.status.message();
  EXPECT_NE(r.status.message().find("max_degraded 20 %"), std::string::npos) << r.status.message();
  EXPECT_NE(r.status.message().find("--max-degraded"), std::string::npos) << r.status.message();
  EXPECT_EQ(Store::get().records("degrade").size(), 100u);  // nothing was cut short
  Store::get().clear();
  o.max_degraded = 0.25;  // at the limit is fine
  EXPECT_TRUE(furrow::run_graph(g, o).status.is_ok());
}

TEST(ExecutorDegraded, TheGraphsMaxDegradedAppliesUnlessTheOptionOverridesIt) {
  Store::get().clear();
  const auto g = validate(degrade_graph("{every: 2}", "max_degraded: 0.1\n"));
  ASSERT_TRUE(g.spec.max_degraded.has_value());
  EXPECT_DOUBLE_EQ(*g.spec.max_degraded, 0.1);
  const auto r = furrow::run_graph(g, furrow::RunOptions{});
  ASSERT_TRUE(r.status.is_error());
  EXPECT_NE(r.status.message().find("the graph's max_degraded"), std::string::npos)
      << r.status.message();
  furrow::RunOptions o;
  o.max_degraded = 0.6;
  EXPECT_TRUE(furrow::run_graph(g, o).status.is_ok());
}

TEST(ExecutorDegraded, ABadGraphMaxDegradedIsAnErrorAtItsLine) {
  for (const char* bad : {"max_degraded: 1.5\n", "max_degraded: lots\n", "max_degraded: -0.1\n"}) {
    try {
      validate(degrade_graph("{every: 2}", std::string("name: x\n") + bad));
      ADD_FAILURE() << "accepted " << bad;
    } catch (const furrow::GraphError& e) {
      EXPECT_NE(std::string(e.what()).find("test.yaml:2:"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("max_degraded"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
