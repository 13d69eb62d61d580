// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: arbitrary bytes as a graph file through parse_graph_string + validate_graph
// (+ to_dot when valid). Only GraphError may come out; any other exception, a crash or a sanitizer
// report is a bug. Types are added in-process (no dlopen: plugins built by another compiler
// would not load here). Build with -DFURROW_FUZZ=ON and clang++; seeds in fuzz_corpus/.
#include <cstddef>
#include <cstdint>
#include <string>

#include "furrow/graph.hpp"
#include "furrow/registry.hpp"
#include "test_nodes.hpp"

namespace {

// Stand-ins with the contracts of the util plugin nodes used by the seeds.
class Pass : public furrow::Node {
 public:
  struct Params {};
  static constexpr furrow::Input<furrow::msg::Scalar> kIn{"in", "any Scalar"};
  static constexpr furrow::Output<furrow::msg::Scalar> kOut{"out", "the same packet"};
  static void declare(furrow::Contract<Params>& c) {
    c.reentrant();
    c.input(kIn);
    c.output(kOut);
  }
  explicit Pass(const Params&) {}
};

class Mux : public furrow::Node {
 public:
  struct Params {};
  static constexpr furrow::Input<furrow::msg::Scalar> kA{"a", "first"};
  static constexpr furrow::Input<furrow::msg::Scalar> kB{"b", "second", true};
  static constexpr furrow::Output<furrow::msg::Scalar> kOut{"out", "merged"};
  static void declare(furrow::Contract<Params>& c) {
    c.input(kA);
    c.input(kB);
    c.output(kOut);
  }
  explicit Mux(const Params&) {}
};

class CsvSink : public furrow::Node {
 public:
  struct Params {
    std::string path;
    bool header = true;
  };
  static constexpr furrow::Input<furrow::AnyMessage> kIn{"in", "anything"};
  static void declare(furrow::Contract<Params>& c) {
    c.input(kIn);
    c.param(&Params::path, "path", "file").required();
    c.param(&Params::header, "header", "header line");
  }
  explicit CsvSink(const Params&) {}
};

const furrow::NodeRegistry& registry() {
  static furrow::NodeRegistry* r = [] {
    auto* reg = new furrow::NodeRegistry;
    furrow::test::add_test_types(*reg);
    reg->add(furrow::make_node_type<furrow::test::TestSource>("util.counter"));
    reg->add(furrow::make_node_type<furrow::test::Accumulator>("util.scale"));
    reg->add(furrow::make_node_type<furrow::test::Slow>("util.sleep"));
    reg->add(furrow::make_node_type<Pass>("util.pass"));
    reg->add(furrow::make_node_type<Mux>("util.mux"));
    reg->add(furrow::make_node_type<CsvSink>("util.csv_sink"));
    return reg;
  }();
  return *r;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  // --var/--set are exercised only when the input starts with '#!': an unknown --var or a --set
  // naming a missing node would make every other input fail before validation.
  furrow::GraphOptions options;
  if (text.rfind("#!", 0) == 0) {
    options.vars["out"] = "/tmp/x";
    options.sets = {"counter.count=3", "p.offsets=[1, 2]"};
  }
  try {
    const furrow::GraphSpec spec = furrow::parse_graph_string(text, "fuzz.yaml", options);
    const furrow::ValidatedGraph graph = furrow::validate_graph(spec, registry());
    (void)furrow::to_dot(graph);
  } catch (const furrow::GraphError& e) {
    (void)e.what();
  }
  return 0;
}
