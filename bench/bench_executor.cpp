// Per-hop overhead of the Furrow executor against a hand-written raw oneTBB chain.
//
// Both run the same chain of 10 pass-through nodes over the same Packets, single-threaded and
// with 2 threads. Furrow's figure includes everything a graph run does (building the TBB graph,
// open/close, the replay scheduler); with 20000 packets per run that is amortized. After the
// benchmarks, a table prints per-hop nanoseconds for both and their ratio, from this same run.
//
//   ./build/bin/bench_executor --benchmark_repetitions=5
//
// Instructions per hop (one iteration under valgrind; divide by 20000 * 11 hops):
//   valgrind --tool=callgrind --toggle-collect='*BM_Furrow*' ./build/bin/bench_executor
//     --benchmark_filter=BM_Furrow/1/ --benchmark_min_time=0.01   (one line; BM_RawTbb likewise)
#include <benchmark/benchmark.h>
#include <tbb/flow_graph.h>
#include <tbb/global_control.h>

#include <cstdio>
#include <map>
#include <string>

#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "furrow/registry.hpp"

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

void BM_Furrow(benchmark::State& state) {
  furrow::RunOptions options;
  options.threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    const furrow::RunResult r = furrow::run_graph(chain_graph(), options);
    if (!r.status.is_ok()) state.SkipWithError(r.status.message().c_str());
  }
  state.counters["ns_per_hop"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * kPackets * (kHops + 1),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_RawTbb(benchmark::State& state) {
  tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                              static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) {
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
  state.counters["ns_per_hop"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * kPackets * (kHops + 1),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

BENCHMARK(BM_Furrow)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RawTbb)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// Collects ns_per_hop of every run (the median when repetitions are asked for).
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const auto& r : runs) {
      const bool agg = r.run_type == Run::RT_Aggregate;
      if (agg && r.aggregate_name != "median") continue;
      auto it = r.counters.find("ns_per_hop");
      if (it == r.counters.end()) continue;
      std::string name = r.run_name.function_name + "/" + r.run_name.args;
      if (!agg && seen_aggregate_) continue;
      if (agg) seen_aggregate_ = true;
      per_hop_[name] = it->second.value * 1e9;
    }
  }
  void print_ratios() const {
    std::printf("\n%-10s %16s %16s %8s\n", "threads", "furrow ns/hop", "raw tbb ns/hop", "ratio");
    for (const char* t : {"1", "2"}) {
      auto f = per_hop_.find(std::string("BM_Furrow/") + t);
      auto r = per_hop_.find(std::string("BM_RawTbb/") + t);
      if (f == per_hop_.end() || r == per_hop_.end()) continue;
      std::printf("%-10s %16.1f %16.1f %8.2f\n", t, f->second, r->second, f->second / r->second);
    }
  }

 private:
  std::map<std::string, double> per_hop_;
  bool seen_aggregate_ = false;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.print_ratios();
  benchmark::Shutdown();
  return 0;
}
