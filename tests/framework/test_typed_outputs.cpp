// SPDX-License-Identifier: Apache-2.0
// Outputs typed by a parameter (Contract::output_typed_by, used by io.subscribe): the validator
// resolves the port's type from the node's parameter, type-checks its edges with it, reports a bad
// name at the parameter's file:line:col, and `furrow dot` shows the resolved type; packets flow
// through such a port at run time. Also: the live executor's `merge` policy does not wait for an
// input that stays silent (the EKF must keep running on odometry while the fix link is down).
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/registry.hpp"
#include "test_nodes.hpp"

namespace fs = std::filesystem;
using furrow::test::Store;

namespace furrow::test {
namespace {

// Forwards whatever it gets on an output whose type the graph names with `type`.
class TypedForward : public Node {
 public:
  struct Params {
    std::string type;
  };
  static constexpr Input<AnyMessage> kIn{"in", "packets of the type named by `type`"};
  static constexpr Output<AnyMessage> kOut{"out", "the same packets"};
  static void declare(Contract<Params>& c) {
    c.summary("forwards on a parameter-typed output");
    c.input(kIn);
    c.output_typed_by(kOut, "type");
    c.param(&Params::type, "type", "message type of out").choices({"Scalar", "Pose2D"}).required();
  }
  explicit TypedForward(const Params&) {}
  Status process(const InputSet& in, OutputSet& out) override {
    out.emit(kOut, *in.packet(kIn));
    return Status::ok();
  }
};

// A contract bug: the type parameter is not a string.
class BadTypedContract : public Node {
 public:
  struct Params {
    double type = 0;
  };
  static constexpr Output<AnyMessage> kOut{"out", "?"};
  static void declare(Contract<Params>& c) {
    c.summary("typed by a number").source();
    c.output_typed_by(kOut, "type");
    c.param(&Params::type, "type", "not a string");
  }
  explicit BadTypedContract(const Params&) {}
};

// A source that stays silent for `silence_s` (live mode), then emits one packet at stamp
// `stamp_s` and records how many packets the recorder `watch` had seen by then.
class LateSource : public Node {
 public:
  struct Params {
    double silence_s = 3.0;
    double stamp_s = 0.0;
    std::string watch = "record";
  };
  static constexpr Output<msg::Scalar> kOut{"out", "one packet, late"};
  static void declare(Contract<Params>& c) {
    c.summary("silent, then one packet").source();
    c.output(kOut);
    c.param(&Params::silence_s, "silence_s", "wall time before the packet").unit("s").range(0, 60);
    c.param(&Params::stamp_s, "stamp_s", "its stamp").unit("s");
    c.param(&Params::watch, "watch", "recorder key to sample");
  }
  explicit LateSource(const Params& p) : p_(p) {}
  Status open(Context& ctx) override {
    ctx_ = &ctx;
    t0_ = std::chrono::steady_clock::now();
    return Status::ok();
  }
  Status produce(OutputSet& out) override {
    if (done_) return Status::end_of_stream();
    while (std::chrono::steady_clock::now() - t0_ < std::chrono::duration<double>(p_.silence_s)) {
      if (ctx_->stop_requested()) return Status::end_of_stream();
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    Store::get().counter(p_.watch + ".seen_before_late") =
        static_cast<std::int64_t>(Store::get().records(p_.watch).size());
    out.emit(kOut, from_seconds(p_.stamp_s), msg::Scalar{1000.0});
    done_ = true;
    return Status::ok();
  }

 private:
  Params p_;
  Context* ctx_ = nullptr;
  std::chrono::steady_clock::time_point t0_;
  bool done_ = false;
};

NodeRegistry& registry() {
  static NodeRegistry* r = [] {
    auto* reg = new NodeRegistry;
    add_test_types(*reg);
    reg->add(make_node_type<TypedForward>("t.typed"));
    reg->add(make_node_type<BadTypedContract>("t.bad_typed"));
    reg->add(make_node_type<LateSource>("t.late"));
    return reg;
  }();
  return *r;
}

ValidatedGraph validate(const std::string& yaml) {
  return validate_graph(parse_graph_string(yaml, "typed.yaml"), registry());
}

// The diagnostics of a graph that must fail validation, joined.
std::string errors_of(const std::string& yaml) {
  try {
    validate(yaml);
  } catch (const GraphError& e) {
    return e.what();
  }
  return "";
}

std::string chain(const std::string& type, const std::string& sink = "t.record",
                  const std::string& port = "a") {
  return "nodes:\n"
         "  - id: src\n"
         "    type: t.source\n"
         "    params: {count: 5, key: typed_src}\n"
         "  - id: fwd\n"
         "    type: t.typed\n"
         "    params:\n"
         "      type: " + type + "\n"
         "    inputs: {in: src.out}\n"
         "  - id: sink\n"
         "    type: " + sink + "\n"
         "    inputs: {" + port + ": fwd.out}\n";
}

TEST(TypedOutputs, ParameterNamesThePortTypeForValidationAndDot) {
  const ValidatedGraph g = validate(chain("Scalar"));
  ASSERT_EQ(g.nodes[1].output_types.size(), 1u);
  EXPECT_EQ(g.nodes[1].output_types[0], "Scalar");
  EXPECT_EQ(g.nodes[0].output_types[0], "Scalar");  // declared types are copied as they are
  const std::string dot = to_dot(g);
  EXPECT_NE(dot.find("\"fwd\" -> \"sink\" [label=\"out -> a\\nScalar\""), std::string::npos) << dot;
  // The same node feeding a Pose2D input validates when it says Pose2D.
  EXPECT_NO_THROW(validate(chain("Pose2D", "t.pose", "pose")));
}

TEST(TypedOutputs, WrongTypeIsAPortMismatchNamingBothTypes) {
  const std::string err = errors_of(chain("Pose2D"));
  EXPECT_NE(err.find("port type mismatch: fwd.out is Pose2D but sink.a expects Scalar"),
            std::string::npos)
      << err;
}

TEST(TypedOutputs, UnknownTypeNameIsReportedAtTheParameter) {
  const std::string err = errors_of(chain("RangeBearng"));
  // Line 8, column 7: the `type:` key under params of node fwd.
  EXPECT_NE(err.find("typed.yaml:8:7: error: parameter 'type' of node 'fwd' (t.typed): value "
                     "'RangeBearng' is not one of: Scalar, Pose2D"),
            std::string::npos)
      << err;
  // No cascade: the edge of the unresolved port is not reported as a mismatch too.
  EXPECT_EQ(err.find("mismatch"), std::string::npos) << err;
}

TEST(TypedOutputs, MissingTypeIsAMissingRequiredParameterOnly) {
  const std::string yaml =
      "nodes:\n"
      "  - id: src\n"
      "    type: t.source\n"
      "  - id: fwd\n"
      "    type: t.typed\n"
      "    inputs: {in: src.out}\n"
      "  - id: sink\n"
      "    type: t.record\n"
      "    inputs: {a: fwd.out}\n";
  const std::string err = errors_of(yaml);
  EXPECT_NE(err.find("missing required parameter 'type' for node 'fwd'"), std::string::npos) << err;
  EXPECT_EQ(err.find("\n"), std::string::npos) << "one diagnostic expected: " << err;
}

TEST(TypedOutputs, ContractTypedByANonStringParameterIsReported) {
  const std::string err = errors_of("nodes:\n  - id: b\n    type: t.bad_typed\n");
  EXPECT_NE(err.find("takes its message type from parameter 'type', which is not a string"),
            std::string::npos)
      << err;
}

TEST(TypedOutputs, PacketsFlowThroughAParameterTypedPort) {
  Store::get().clear();
  std::string yaml = chain("Scalar");
  yaml += "    params: {key: typed_sink}\n";
  const ValidatedGraph g = validate(yaml);
  for (RunMode mode : {RunMode::kReplay, RunMode::kLive}) {
    Store::get().clear();
    RunOptions o;
    o.mode = mode;
    o.realtime_factor = 0;
    const RunResult r = run_graph(g, o);
    ASSERT_TRUE(r.status.is_ok()) << r.status.message();
    const auto rec = Store::get().records("typed_sink");
    ASSERT_EQ(rec.size(), 5u) << to_string(mode);
    for (std::size_t i = 0; i < rec.size(); ++i) EXPECT_EQ(rec[i].value, static_cast<double>(i));
  }
}

// Live mode: input `a` gets 20 packets at 100 Hz, input `b` nothing for 3 s. `merge` hands every
// packet of `a` to the node as it arrives; it never waits for `b` (replay mode waits for the
// scheduler instead, which is what makes it deterministic). So a fix stream that goes silent does
// not stall the EKF in live mode.
TEST(TypedOutputs, LiveMergeDoesNotWaitForASilentInput) {
  Store::get().clear();
  const ValidatedGraph g = validate(
      "nodes:\n"
      "  - id: fast\n"
      "    type: t.source\n"
      "    params: {count: 20, rate_hz: 100, key: merge_fast}\n"
      "  - id: silent\n"
      "    type: t.late\n"
      "    params: {silence_s: 3.0, stamp_s: 0.05, watch: merge_sink}\n"
      "  - id: sink\n"
      "    type: t.record\n"
      "    input_policy: merge\n"
      "    params: {key: merge_sink}\n"
      "    inputs: {a: fast.out, b: silent.out}\n");
  RunOptions o;
  o.mode = RunMode::kLive;
  o.realtime_factor = 1.0;
  const RunResult r = run_graph(g, o);
  ASSERT_TRUE(r.status.is_ok()) << r.status.message();
  EXPECT_EQ(Store::get().counter("merge_sink.seen_before_late").load(), 20)
      << "merge waited for the silent input";
  const auto rec = Store::get().records("merge_sink");
  ASSERT_EQ(rec.size(), 21u);
  // The late packet is handled when it arrives (after newer stamps): live order is arrival order.
  EXPECT_EQ(rec.back().port, 1);
  EXPECT_EQ(rec.back().stamp, from_seconds(0.05));
}

}  // namespace
}  // namespace furrow::test
