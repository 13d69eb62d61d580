// SPDX-License-Identifier: Apache-2.0
// `furrow check` cost against graph size: parse + validate a chain graph of N nodes (a source and
// N - 1 pass-through nodes, each wired to the previous one), N from 5 000 to 40 000. Google
// Benchmark fits the complexity over the sizes: validation must stay linear or n log n (it was
// quadratic: duplicate-id and wired-twice checks scanned every node / edge for each one; 40 000
// nodes took 14 times as long as 5 000).
//
//   ./build/bin/bench_graph                  (prints the fitted order, e.g. "NlgN" or "N")
#include <benchmark/benchmark.h>

#include <string>

#include "furrow/graph.hpp"
#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "furrow/registry.hpp"

namespace {

class Source : public furrow::Node {
 public:
  struct Params {
    double rate = 1.0;
  };
  static constexpr furrow::Output<furrow::msg::Scalar> kOut{"out", ""};
  static void declare(furrow::Contract<Params>& c) {
    c.source().output(kOut);
    c.param(&Params::rate, "rate", "").range(0, 100);
  }
  explicit Source(const Params&) {}
};

class Pass : public furrow::Node {
 public:
  struct Params {
    double gain = 1.0;
  };
  static constexpr furrow::Input<furrow::msg::Scalar> kIn{"in", ""};
  static constexpr furrow::Output<furrow::msg::Scalar> kOut{"out", ""};
  static void declare(furrow::Contract<Params>& c) {
    c.input(kIn).output(kOut);
    c.param(&Params::gain, "gain", "").range(-10, 10);
  }
  explicit Pass(const Params&) {}
};

std::string chain_yaml(int n) {
  std::string y = "nodes:\n  - id: n0\n    type: b.source\n    params: {rate: 2}\n";
  for (int i = 1; i < n; ++i) {
    y += "  - id: n" + std::to_string(i) + "\n    type: b.pass\n    params: {gain: 0.5}\n" +
         "    inputs: {in: n" + std::to_string(i - 1) + ".out}\n";
  }
  return y;
}

void BM_CheckChain(benchmark::State& state) {
  furrow::NodeRegistry registry;
  registry.add(furrow::make_node_type<Source>("b.source"));
  registry.add(furrow::make_node_type<Pass>("b.pass"));
  const std::string yaml = chain_yaml(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    const auto g =
        furrow::validate_graph(furrow::parse_graph_string(yaml, "chain.yaml", {}), registry);
    benchmark::DoNotOptimize(g.nodes.size());
  }
  state.SetComplexityN(state.range(0));
}
BENCHMARK(BM_CheckChain)
    ->RangeMultiplier(2)
    ->Range(5000, 40000)
    ->Unit(benchmark::kMillisecond)
    ->Complexity();

}  // namespace

BENCHMARK_MAIN();
