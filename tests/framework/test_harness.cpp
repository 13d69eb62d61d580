// SPDX-License-Identifier: Apache-2.0
// furrow::testing::NodeHarness on node classes defined in the tests.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "furrow/testing.hpp"
#include "test_nodes.hpp"

using furrow::InputPolicy;
using furrow::msg::Scalar;
using furrow::testing::NodeHarness;

namespace {

class Gain : public furrow::Node {
 public:
  struct Params {
    double gain = 1.0;
    double offset = 0.0;
  };
  static constexpr furrow::Input<Scalar> kIn{"in", "value"};
  static constexpr furrow::Output<Scalar> kOut{"out", "gain * value + offset"};
  static void declare(furrow::Contract<Params>& c) {
    c.summary("affine map");
    c.input(kIn);
    c.output(kOut);
    c.param(&Params::gain, "gain", "multiplier").range(-10, 10);
    c.param(&Params::offset, "offset", "added");
  }
  explicit Gain(const Params& p) : p_(p) {}
  furrow::Status process(const furrow::InputSet& in, furrow::OutputSet& out) override {
    out.emit(kOut, in.stamp(), Scalar{p_.gain * in.get(kIn)->value + p_.offset});
    return furrow::Status::ok();
  }

 private:
  Params p_;
};

// Two inputs; records every call as "stamp:a=<stamp or ->,b=<stamp or ->".
class Pair : public furrow::Node {
 public:
  struct Params {};
  static constexpr furrow::Input<Scalar> kA{"a", "primary"};
  static constexpr furrow::Input<Scalar> kB{"b", "secondary", true};
  static constexpr furrow::Output<Scalar> kOut{"out", "a + b"};
  static void declare(furrow::Contract<Params>& c) {
    c.summary("records its calls");
    c.input(kA);
    c.input(kB);
    c.output(kOut);
  }
  explicit Pair(const Params&) {}
  furrow::Status process(const furrow::InputSet& in, furrow::OutputSet& out) override {
    auto s = [](const furrow::Packet* p) { return p ? std::to_string(p->stamp()) : std::string("-"); };
    calls.push_back(std::to_string(in.stamp()) + ":a=" + s(in.packet(kA)) + ",b=" + s(in.packet(kB)));
    return furrow::Status::ok();
  }
  std::vector<std::string> calls;
};

using Calls = std::vector<std::string>;

TEST(Harness, RunsOneNode) {
  NodeHarness<Gain> h("gain: 2.0\noffset: 0.5");
  ASSERT_TRUE(h.open());
  h.push(Gain::kIn, furrow::Packet::make(10, Scalar{3.0}));
  h.push(Gain::kIn, 20, Scalar{-1.0});
  ASSERT_TRUE(h.run());
  const auto v = h.values(Gain::kOut);
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[0].value, 6.5);
  EXPECT_EQ(v[1].value, -1.5);
  const auto p = h.outputs(Gain::kOut);
  EXPECT_EQ(p[0].stamp(), 10);
  EXPECT_EQ(p[1].stamp(), 20);
  EXPECT_EQ(std::get<double>(h.param_values().at("gain")), 2.0);
  EXPECT_TRUE(h.close());
}

TEST(Harness, DefaultsWhenNoParams) {
  NodeHarness<Gain> h;
  ASSERT_TRUE(h.open());
  h.push(Gain::kIn, 1, Scalar{4.0});
  ASSERT_TRUE(h.run());
  EXPECT_EQ(h.values(Gain::kOut).at(0).value, 4.0);
  EXPECT_EQ(std::get<double>(h.param_values().at("offset")), 0.0);
}

TEST(Harness, BadParamsThrowWithEveryBadKey) {
  try {
    NodeHarness<furrow::test::ParamsNode> h(
        "gain: 50\nwindow: abc\ncolour: red\nmode: medium\noffsets: 3");
    FAIL() << "bad params accepted";
  } catch (const furrow::GraphError& e) {
    const std::string all = e.what();
    EXPECT_EQ(e.diagnostics().size(), 6u) << all;
    for (const char* p : {"parameter 'gain'", "out of range", "parameter 'window'", "expected int",
                          "unknown parameter 'colour'", "parameter 'mode'", "not one of",
                          "parameter 'offsets'", "written as [a, b, ...]",
                          "missing required parameter 'name'"}) {
      EXPECT_NE(all.find(p), std::string::npos) << p << " not in\n" << all;
    }
  }
}

TEST(Harness, ParamsYamlSyntaxErrorIsGraphError) {
  EXPECT_THROW(NodeHarness<Gain>("gain: [1, 2"), furrow::GraphError);
  EXPECT_THROW(NodeHarness<Gain>("- 1\n- 2"), furrow::GraphError);
}

TEST(Harness, PushChecksPortAndType) {
  NodeHarness<Gain> h;
  ASSERT_TRUE(h.open());
  EXPECT_THROW(h.push("nope", furrow::Packet::make(1, Scalar{})), std::invalid_argument);
  EXPECT_THROW(h.push("in", furrow::Packet::make(1, furrow::msg::Pose2D{})), std::invalid_argument);
}

TEST(Harness, MergeCallsInTimestampOrderAcrossInputs) {
  NodeHarness<Pair> h("", "t.pair_merge");
  h.set_input_policy(InputPolicy::kMerge);
  ASSERT_TRUE(h.open());
  h.push(Pair::kA, 10, Scalar{});
  h.push(Pair::kA, 30, Scalar{});
  h.push(Pair::kA, 40, Scalar{});
  h.push(Pair::kB, 20, Scalar{});
  h.push(Pair::kB, 30, Scalar{});
  ASSERT_TRUE(h.run());
  // One packet per call; ties go to the first input.
  EXPECT_EQ(h.get().calls, (Calls{"10:a=10,b=-", "20:a=-,b=20", "30:a=30,b=-", "30:a=-,b=30",
                                  "40:a=40,b=-"}));
}

TEST(Harness, SyncCallsOncePerEqualStamps) {
  NodeHarness<Pair> h;
  h.set_input_policy(InputPolicy::kSync);
  ASSERT_TRUE(h.open());
  h.push(Pair::kA, 10, Scalar{});
  h.push(Pair::kB, 10, Scalar{});
  h.push(Pair::kA, 20, Scalar{});  // no partner: dropped
  h.push(Pair::kA, 30, Scalar{});
  h.push(Pair::kB, 30, Scalar{});
  h.push(Pair::kB, 40, Scalar{});  // no partner yet: waits
  ASSERT_TRUE(h.run());
  EXPECT_EQ(h.get().calls, (Calls{"10:a=10,b=10", "30:a=30,b=30"}));
  h.push(Pair::kA, 40, Scalar{});
  ASSERT_TRUE(h.run());
  EXPECT_EQ(h.get().calls.back(), "40:a=40,b=40");
  EXPECT_EQ(h.get().calls.size(), 3u);
}

TEST(Harness, LatestCallsPerPrimaryWithNewestSecondary) {
  NodeHarness<Pair> h;
  h.set_input_policy(InputPolicy::kLatest);
  ASSERT_TRUE(h.open());
  h.push(Pair::kB, 5, Scalar{});
  ASSERT_TRUE(h.run());
  EXPECT_TRUE(h.get().calls.empty()) << "a secondary packet alone must not call process()";
  h.push(Pair::kA, 10, Scalar{});
  ASSERT_TRUE(h.run());
  h.push(Pair::kB, 12, Scalar{});
  h.push(Pair::kB, 15, Scalar{});
  h.push(Pair::kA, 20, Scalar{});
  h.push(Pair::kA, 30, Scalar{});
  ASSERT_TRUE(h.run());
  EXPECT_EQ(h.get().calls, (Calls{"10:a=10,b=5", "20:a=20,b=15", "30:a=30,b=15"}));
}

// "absent until one has arrived": a secondary packet stamped after the primary has not arrived
// when the primary is handled, also when both were pushed before the same run() (the runtime
// handles them in timestamp order).
TEST(Harness, LatestDoesNotPairWithAFutureSecondary) {
  NodeHarness<Pair> h;
  h.set_input_policy(InputPolicy::kLatest);
  ASSERT_TRUE(h.open());
  h.push(Pair::kA, 10, Scalar{});
  h.push(Pair::kB, 20, Scalar{});
  h.push(Pair::kA, 30, Scalar{});
  ASSERT_TRUE(h.run());
  EXPECT_EQ(h.get().calls, (Calls{"10:a=10,b=-", "30:a=30,b=20"}));
}

TEST(Harness, SourceProducesUntilEndOfStream) {
  furrow::test::Store::get().clear();
  NodeHarness<furrow::test::TestSource> h("count: 4\nrate_hz: 2\nkey: harness_src");
  ASSERT_TRUE(h.open());
  ASSERT_TRUE(h.produce());
  const auto p = h.outputs(furrow::test::TestSource::kOut);
  ASSERT_EQ(p.size(), 4u);
  EXPECT_EQ(p[3].stamp(), furrow::from_seconds(1.5));
  EXPECT_EQ(p[3].get<Scalar>().value, 3.0);
  ASSERT_TRUE(h.close());
  EXPECT_EQ(furrow::test::Store::get().events("harness_src"),
            (std::vector<std::string>{"open", "close"}));
}

TEST(Harness, NodeFailureIsAStatus) {
  NodeHarness<furrow::test::Fail> h("at: 1\nmode: throw");
  ASSERT_TRUE(h.open());
  h.push(furrow::test::Fail::kIn, 1, Scalar{});
  h.push(furrow::test::Fail::kIn, 2, Scalar{});
  h.push(furrow::test::Fail::kIn, 3, Scalar{});
  const furrow::Status st = h.run();
  ASSERT_TRUE(st.is_error());
  EXPECT_NE(st.message().find("test failure on purpose"), std::string::npos) << st.message();
  EXPECT_EQ(h.outputs(furrow::test::Fail::kOut).size(), 1u);
}

class Warn : public furrow::Node {
 public:
  struct Params {};
  static constexpr furrow::Input<Scalar> kIn{"in", "value"};
  static void declare(furrow::Contract<Params>& c) { c.input(kIn); }
  explicit Warn(const Params&) {}
  furrow::Status open(furrow::Context& ctx) override {
    ctx.warning("careful");
    ctx.count("opened", 2);
    return furrow::Status::ok();
  }
};

TEST(Harness, CountersAndWarningsAreVisible) {
  NodeHarness<Warn> h;
  ASSERT_TRUE(h.open());
  EXPECT_EQ(h.warnings(), std::vector<std::string>{"careful"});
  EXPECT_EQ(h.counters().at("opened"), 2);
  EXPECT_EQ(h.counters().at("warnings"), 1);
}

}  // namespace
