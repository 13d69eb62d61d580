// SPDX-License-Identifier: Apache-2.0
// actuation.sink in a real graph run by furrow::run_graph in live mode (sender thread on
// steady_clock, the framework's close() at the end), against a pseudo-terminal: a node failing
// elsewhere in the graph, and the stop flag (what Ctrl-C sets), both end in the safe state with
// reason shutdown, and the last close_ms of frames flagged CLOSING. Counters reach the stats.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "actuation/actuation_sink_node.hpp"
#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/registry.hpp"
#include "pty_peer.hpp"
#include "test_nodes.hpp"  // tests/framework: t.source, t.fail

namespace furrow::actuation {
namespace {

using testing::PtyPeer;

// Driving commands, one every 1 / rate_hz of wall time (roughly), until stopped.
class CommandSource : public Node {
 public:
  struct Params {
    double rate_hz = 50.0;
  };
  static constexpr Output<msg::ActuatorCommand> kOut{"out", "a driving command"};
  static void declare(Contract<Params>& c) {
    c.summary("test command source").source();
    c.output(kOut);
    c.param(&Params::rate_hz, "rate_hz", "rate").range(1, 1000).unit("Hz");
  }
  explicit CommandSource(const Params& p) : p_(p) {}
  Status open(Context& ctx) override {
    ctx_ = &ctx;
    return Status::ok();
  }
  Status produce(OutputSet& out) override {
    if (ctx_->stop_requested()) return Status::end_of_stream();
    std::this_thread::sleep_for(std::chrono::duration<double>(1.0 / p_.rate_hz));
    // left, right, main clutch, brake, throttle, gear
    out.emit(kOut, from_seconds(static_cast<double>(i_++) / p_.rate_hz),
             msg::ActuatorCommand{1.0, 1.0, 1.0, 0.0, 0.7, 1});
    furrow::test::Store::get().counter("t.commands.emitted")++;
    return Status::ok();
  }

 private:
  Params p_;
  Context* ctx_ = nullptr;
  std::int64_t i_ = 0;
};

// The command's throttle as a Scalar: what t.gate takes, so a blocked node can hang off the
// command source itself.
class CommandValue : public Node {
 public:
  struct Params {};
  static constexpr Input<msg::ActuatorCommand> kIn{"in", "a command"};
  static constexpr Output<msg::Scalar> kOut{"out", "its throttle"};
  static void declare(Contract<Params>& c) {
    c.summary("command -> scalar");
    c.input(kIn);
    c.output(kOut);
  }
  explicit CommandValue(const Params&) {}
  Status process(const InputSet& in, OutputSet& out) override {
    out.emit(kOut, in.stamp(), msg::Scalar{in.get(kIn)->throttle});
    return Status::ok();
  }
};

NodeRegistry& registry() {
  static NodeRegistry* r = [] {
    auto* reg = new NodeRegistry;
    furrow::test::add_test_types(*reg);
    reg->add(make_node_type<CommandSource>("t.commands"));
    reg->add(make_node_type<CommandValue>("t.command_value"));
    reg->add(make_node_type<ActuationSinkNode>("actuation.sink"));
    return reg;
  }();
  return *r;
}

std::string graph(const std::string& device, const std::string& extra_nodes,
                  int watchdog_ms = 200) {
  return "nodes:\n"
         "  - id: commands\n    type: t.commands\n    params: {rate_hz: 50}\n"
         "  - id: actuators\n    type: actuation.sink\n"
         "    params: {device: " +
         device +
         ", baud: 115200, period_ms: 20, watchdog_ms: " + std::to_string(watchdog_ms) +
         ", "
         "clear_commands: 2, close_ms: 100}\n"
         "    inputs: {command: commands.out}\n" +
         extra_nodes;
}

const NodeStats& stats(const RunResult& r, const std::string& id) {
  for (const auto& n : r.nodes) {
    if (n.id == id) return n;
  }
  throw std::runtime_error("no node " + id);
}

// Driving frames, then only the safe state; the end: shutdown, the last 5 (close_ms / period)
// flagged CLOSING.
void expect_ends_safe(const std::vector<testing::Received>& got) {
  ASSERT_GT(got.size(), 10u);
  std::size_t last_drive = 0;
  bool drove = false;
  for (std::size_t i = 0; i < got.size(); ++i) {
    if (got[i].frame.reason == Reason::kNone) {
      last_drive = i;
      drove = true;
      EXPECT_EQ(got[i].frame.command.main_clutch, 1.0);
      EXPECT_EQ(got[i].frame.command.throttle, 0.7);
    }
  }
  ASSERT_TRUE(drove) << "the vehicle was driven before the stop";
  ASSERT_GE(got.size() - last_drive - 1, 5u);
  bool shutdown_seen = false;
  for (std::size_t i = last_drive + 1; i < got.size(); ++i) {
    EXPECT_EQ(got[i].frame.command, Command::safe()) << i;
    EXPECT_TRUE(got[i].frame.flags & flag::kSafe);
    if (got[i].frame.reason == Reason::kShutdown) shutdown_seen = true;
    if (shutdown_seen) {
      EXPECT_EQ(got[i].frame.reason, Reason::kShutdown) << "shutdown is final";
    }
  }
  for (std::size_t i = got.size() - 5; i < got.size(); ++i) {
    EXPECT_TRUE(got[i].frame.flags & flag::kClosing) << i;
  }
  EXPECT_EQ(got.back().frame.reason, Reason::kShutdown);
}

TEST(ActuationSinkGraph, ANodeFailingElsewhereEndsInTheSafeState) {
  PtyPeer pty;
  // t.fail returns an error on its 25th packet, i.e. after about half a second at 50 Hz.
  const std::string yaml = graph(
      pty.slave_name(),
      "  - id: ticks\n    type: t.source\n    params: {count: 0, rate_hz: 50, key: act_fail}\n"
      "  - id: fail\n    type: t.fail\n    params: {at: 25, mode: error, key: act_fail}\n"
      "    inputs: {in: ticks.out}\n");
  const auto g = validate_graph(parse_graph_string(yaml, "act.yaml"), registry());
  RunOptions o;
  o.mode = RunMode::kLive;
  o.threads = 2;
  const RunResult r = run_graph(g, o);
  ASSERT_TRUE(r.status.is_error());
  EXPECT_NE(r.status.message().find("fail"), std::string::npos) << r.status.message();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  expect_ends_safe(pty.frames());
  const auto& c = stats(r, "actuators").counters;
  EXPECT_GT(c.at("frames_sent"), 10);
  EXPECT_GE(c.at("safe_frames"), 5);
  EXPECT_NE(format_stats(r).find("frames_sent"), std::string::npos);
}

TEST(ActuationSinkGraph, StopFlagEndsInTheSafeState) {
  PtyPeer pty;
  const auto g =
      validate_graph(parse_graph_string(graph(pty.slave_name(), ""), "act.yaml"), registry());
  std::atomic<bool> stop{false};
  RunOptions o;
  o.mode = RunMode::kLive;
  o.threads = 2;
  o.stop_flag = &stop;
  std::thread stopper([&] {
    // Stop once driving frames have arrived (bounded), as Ctrl-C would.
    for (int i = 0; i < 500; ++i) {
      std::size_t driving = 0;
      for (const auto& f : pty.frames()) driving += f.frame.reason == Reason::kNone ? 1 : 0;
      if (driving >= 10) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    stop = true;
  });
  const RunResult r = run_graph(g, o);
  stopper.join();
  EXPECT_TRUE(r.status.is_ok()) << r.status.message();
  EXPECT_TRUE(r.stopped_by_signal);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  expect_ends_safe(pty.frames());
}

// Issue 17: a slow node on an unrelated branch (a logger sleeping 0.3 s per packet) tripped the
// actuator watchdog 11 times in about 7 s, because live back-pressure held every source back for
// any full queue. Here the other branch is blocked outright (t.gate, capacity 1) until the
// command source has produced 150 commands (3 s at 50 Hz) or a 60 s guard expires: on another
// source, and behind a `latest` edge from the command source itself. The commands keep flowing
// to the sink, which never trips its watchdog. The watchdog is 2 s here, so that only a command
// path held back (not a busy machine's scheduling) can trip it; held back, the source stops
// producing and the guard expires (checked by feeding the blocked node through a fifo edge).
class ActuationSinkGraphSlowBranch : public ::testing::TestWithParam<const char*> {};

TEST_P(ActuationSinkGraphSlowBranch, DoesNotTripTheWatchdog) {
  furrow::test::Store::get().clear();
  const std::string which = GetParam();
  const std::string key = std::string("act_slow_") + which;
  const std::string slow =
      which == std::string("other_source")
          ? "  - id: ticks\n    type: t.source\n    params: {count: 0, rate_hz: 50, key: " + key +
                "_src}\n  - id: logger\n    type: t.gate\n    params: {key: " + key +
                "}\n    inputs: {in: {from: ticks.out, capacity: 1}}\n"
          : "  - id: scalar\n    type: t.command_value\n    inputs: {in: {from: commands.out, "
            "queue: latest}}\n  - id: logger\n    type: t.gate\n    params: {key: " +
                key + "}\n    inputs: {in: {from: scalar.out, capacity: 1}}\n";
  PtyPeer pty;
  const auto g = validate_graph(
      parse_graph_string(graph(pty.slave_name(), slow, 2000), "act.yaml"), registry());
  std::atomic<bool> stop{false};
  std::size_t commands_while_blocked = 0;
  std::thread stopper([&] {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    auto& emitted = furrow::test::Store::get().counter("t.commands.emitted");
    while (std::chrono::steady_clock::now() < deadline && emitted.load() < 150) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    commands_while_blocked = static_cast<std::size_t>(emitted.load());
    furrow::test::Store::get().counter(key + ".open") = 1;
    stop = true;
  });
  RunOptions o;
  o.mode = RunMode::kLive;
  o.threads = 2;
  o.stop_flag = &stop;
  const RunResult r = run_graph(g, o);
  stopper.join();
  ASSERT_TRUE(r.status.is_ok()) << r.status.message();
  EXPECT_GE(commands_while_blocked, 150u) << "the command source waited for the blocked branch";
  EXPECT_GE(stats(r, "actuators").calls, 150) << "the commands did not reach the sink";
  EXPECT_GE(furrow::test::Store::get().counter(key + ".entered").load(), 1)
      << "the other branch was really blocked";
  const auto& c = stats(r, "actuators").counters;
  EXPECT_EQ(c.count("watchdog_trips") ? c.at("watchdog_trips") : 0, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  expect_ends_safe(pty.frames());
}

INSTANTIATE_TEST_SUITE_P(Branches, ActuationSinkGraphSlowBranch,
                         ::testing::Values("other_source", "behind_latest"),
                         [](const auto& info) { return std::string(info.param); });

}  // namespace
}  // namespace furrow::actuation
