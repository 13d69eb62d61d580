// SPDX-License-Identifier: Apache-2.0
// Per-hop overhead of the Furrow executor against a hand-written raw oneTBB chain.
//
// Both run the same chain of 10 pass-through nodes over the same Packets, single-threaded and
// with 2 threads. Furrow's figure includes everything a graph run does (building the TBB graph,
// open/close, the replay scheduler); with 20000 packets per run that is amortized. After the
// The two sides take turns (bench/interleave.hpp): each round runs Furrow once and raw oneTBB
// once, a ratio is taken per round, and the table gives the medians, the ratio's median and its
// min-max spread over the rounds, at one and at two threads.
//
//   ./build/bin/bench_executor --rounds=15
//
// One side alone through Google Benchmark (for perf or callgrind): pass --benchmark_filter.
//
// Instructions per hop (one iteration under valgrind; divide by 20000 * 11 hops):
//   valgrind --tool=callgrind --toggle-collect='*BM_Furrow*' ./build/bin/bench_executor
//     --benchmark_filter=BM_Furrow/1/ --benchmark_min_time=0.01   (one line; BM_RawTbb likewise)
#include <benchmark/benchmark.h>
#include <tbb/flow_graph.h>
#include <tbb/global_control.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>

#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "furrow/registry.hpp"
#include "interleave.hpp"

namespace {

constexpr int kHops = 10;
constexpr std::int64_t kPackets = 20000;

class Source : public furrow::Node {
 public:
  struct Params {
    std::int64_t count = kPackets;
  };
  static constexpr furrow::Output<furrow::msg::Scalar> kOut{"out", ""};
  static void declare(furrow::Contract<Params>& c) {
    c.source().output(kOut);
    c.param(&Params::count, "count", "");
  }
  explicit Source(const Params& p) : p_(p) {}
  furrow::Status produce(furrow::OutputSet& out) override {
    if (i_ >= p_.count) return furrow::Status::end_of_stream();
    out.emit(kOut, i_, furrow::msg::Scalar{static_cast<double>(i_)});
    ++i_;
    return furrow::Status::ok();
  }

 private:
  Params p_;
  std::int64_t i_ = 0;
};

class Pass : public furrow::Node {
 public:
  struct Params {};
  static constexpr furrow::Input<furrow::msg::Scalar> kIn{"in", ""};
  static constexpr furrow::Output<furrow::msg::Scalar> kOut{"out", ""};
  static void declare(furrow::Contract<Params>& c) { c.input(kIn).output(kOut); }
  explicit Pass(const Params&) {}
  furrow::Status process(const furrow::InputSet& in, furrow::OutputSet& out) override {
    out.emit(kOut, *in.packet(kIn));
    return furrow::Status::ok();
  }
};

class Sink : public furrow::Node {
 public:
  struct Params {};
  static constexpr furrow::Input<furrow::msg::Scalar> kIn{"in", ""};
  static void declare(furrow::Contract<Params>& c) { c.input(kIn); }
  explicit Sink(const Params&) {}
  furrow::Status process(const furrow::InputSet& in, furrow::OutputSet&) override {
    sum_ += in.get(kIn)->value;
    return furrow::Status::ok();
  }
  double sum_ = 0;
};

const furrow::ValidatedGraph& chain_graph() {
  static furrow::NodeRegistry registry;
  static const furrow::ValidatedGraph graph = [] {
    registry.add(furrow::make_node_type<Source>("bench.source"));
    registry.add(furrow::make_node_type<Pass>("bench.pass"));
    registry.add(furrow::make_node_type<Sink>("bench.sink"));
    std::string yaml = "nodes:\n  - {id: src, type: bench.source}\n";
    std::string prev = "src";
    for (int i = 0; i < kHops; ++i) {
      const std::string id = "p" + std::to_string(i);
      yaml += "  - {id: " + id + ", type: bench.pass, inputs: {in: " + prev + ".out}}\n";
      prev = id;
    }
    yaml += "  - {id: sink, type: bench.sink, inputs: {in: " + prev + ".out}}\n";
    return furrow::validate_graph(furrow::parse_graph_string(yaml, "bench"), registry);
  }();
  return graph;
}

void run_furrow(int threads) {
  furrow::RunOptions options;
  options.threads = threads;
  const furrow::RunResult r = furrow::run_graph(chain_graph(), options);
  if (!r.status.is_ok()) {
    std::fprintf(stderr, "furrow run failed: %s\n", r.status.message().c_str());
    std::exit(1);
  }
}

void run_raw_tbb(int threads) {
  tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                              static_cast<std::size_t>(threads));
  tbb::flow::graph g;
  std::vector<std::unique_ptr<tbb::flow::function_node<furrow::Packet, furrow::Packet>>> hops;
  for (int i = 0; i < kHops; ++i) {
    hops.push_back(std::make_unique<tbb::flow::function_node<furrow::Packet, furrow::Packet>>(
        g, tbb::flow::unlimited, [](const furrow::Packet& p) { return p; }));
    if (i > 0) tbb::flow::make_edge(*hops[i - 1], *hops[i]);
  }
  double sum = 0;
  tbb::flow::function_node<furrow::Packet> sink(g, tbb::flow::serial, [&sum](const furrow::Packet& p) {
    sum += p.get<furrow::msg::Scalar>().value;
    return tbb::flow::continue_msg();
  });
  tbb::flow::make_edge(*hops.back(), sink);
  for (std::int64_t i = 0; i < kPackets; ++i) {
    hops.front()->try_put(furrow::Packet::make(i, furrow::msg::Scalar{static_cast<double>(i)}));
  }
  g.wait_for_all();
  benchmark::DoNotOptimize(sum);
}

constexpr double kNsPerHop = 1e9 / (static_cast<double>(kPackets) * (kHops + 1));

void BM_Furrow(benchmark::State& state) {
  for (auto _ : state) run_furrow(static_cast<int>(state.range(0)));
  state.counters["ns_per_hop"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * kPackets * (kHops + 1),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_RawTbb(benchmark::State& state) {
  for (auto _ : state) run_raw_tbb(static_cast<int>(state.range(0)));
  state.counters["ns_per_hop"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * kPackets * (kHops + 1),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

BENCHMARK(BM_Furrow)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RawTbb)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  const int rounds = furrow::bench::take_rounds_flag(argc, argv, 15);
  bool filtered = false;
  for (int i = 1; i < argc; ++i) filtered |= std::strncmp(argv[i], "--benchmark_filter", 18) == 0;
  benchmark::Initialize(&argc, argv);
  if (filtered) {  // one Google Benchmark side alone (callgrind, perf)
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
  }
  std::vector<std::pair<int, furrow::bench::Comparison>> results;
  for (int threads : {1, 2}) {
    const std::vector<furrow::bench::Side> sides = {
        {"furrow", [threads] { run_furrow(threads); }, kNsPerHop},
        {"raw oneTBB", [threads] { run_raw_tbb(threads); }, kNsPerHop},
    };
    results.emplace_back(threads, furrow::bench::interleave(
                                      std::to_string(threads) + " thread(s), " +
                                          std::to_string(kPackets) + " packets x " +
                                          std::to_string(kHops + 1) + " hops",
                                      sides, 1, rounds, "ns/hop"));
  }
  // Medians over the rounds; "ratio" is the median of the per-round ratios (wall time), "CPU
  // ratio" the same for the process's CPU time (less sensitive to other work on the machine).
  std::printf("\n%-8s %14s %11s %7s %14s %10s %14s\n", "threads", "furrow ns/hop", "raw ns/hop",
              "ratio", "ratio min-max", "CPU ratio", "CPU min-max");
  for (const auto& [threads, c] : results) {
    std::printf("%-8d %14.1f %11.1f %7.2f %6.2f - %5.2f %10.2f %6.2f - %5.2f\n", threads,
                c.sides[0].median, c.sides[1].median, c.ratios[0].median, c.ratios[0].min,
                c.ratios[0].max, c.ratios_cpu[0].median, c.ratios_cpu[0].min, c.ratios_cpu[0].max);
  }
  benchmark::Shutdown();
  return 0;
}
