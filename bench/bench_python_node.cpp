// SPDX-License-Identifier: Apache-2.0
// A Python node's per-packet overhead (docs/python.md): the same graph, source -> node -> sink,
// over 320x240 grey ImageFrames, with the node a C++ pass-through or python.node running
//
//     class Pass(furrow.Node):
//         inputs = {"in": "ImageFrame"}; outputs = {"out": "ImageFrame"}
//         def process(self, stamp, inputs): return {"out": inputs["in"]}
//
// and with a Python node that also reads the image as a numpy array (`inputs["in"].image`, a view:
// no copy) and emits a Scalar of one pixel. The overhead per packet is the difference of the
// per-packet times; a table after the benchmarks prints it from this same run (goal: < 50 us).
//
//   ./build/bin/bench_python_node --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/messages.hpp"
#include "furrow/registry.hpp"

namespace {

constexpr std::int64_t kPackets = 3000;

class Frames : public furrow::Node {
 public:
  struct Params {};
  static constexpr furrow::Output<furrow::msg::ImageFrame> kOut{"out", ""};
  static void declare(furrow::Contract<Params>& c) { c.source().output(kOut); }
  explicit Frames(const Params&) {
    frame_.camera = "down";
    frame_.image = cv::Mat(240, 320, CV_8UC1, cv::Scalar(7));
  }
  furrow::Status produce(furrow::OutputSet& out) override {
    if (i_ >= kPackets) return furrow::Status::end_of_stream();
    frame_.index = i_;
    out.emit(kOut, i_ * 33'333'333, frame_);  // shares the pixels (cv::Mat is reference-counted)
    ++i_;
    return furrow::Status::ok();
  }

 private:
  furrow::msg::ImageFrame frame_;
  std::int64_t i_ = 0;
};

class Pass : public furrow::Node {
 public:
  struct Params {};
  static constexpr furrow::Input<furrow::msg::ImageFrame> kIn{"in", ""};
  static constexpr furrow::Output<furrow::msg::ImageFrame> kOut{"out", ""};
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
  static constexpr furrow::Input<furrow::AnyMessage> kIn{"in", ""};
  static void declare(furrow::Contract<Params>& c) { c.input(kIn); }
  explicit Sink(const Params&) {}
  furrow::Status process(const furrow::InputSet&, furrow::OutputSet&) override { return furrow::Status::ok(); }
};

const char* kModule = R"(
import furrow

class Pass(furrow.Node):
    inputs = {"in": "ImageFrame"}
    outputs = {"out": "ImageFrame"}
    def process(self, stamp, inputs):
        return {"out": inputs["in"]}

class Pixel(furrow.Node):
    inputs = {"in": "ImageFrame"}
    outputs = {"out": "Scalar"}
    def process(self, stamp, inputs):
        img = inputs["in"].image
        return {"out": furrow.Scalar(float(img[120, 160]))}
)";

furrow::NodeRegistry& registry() {
  static furrow::NodeRegistry* r = [] {
    auto dir = std::filesystem::temp_directory_path() / "furrow_bench_python";
    std::filesystem::create_directories(dir);
    std::ofstream(dir / "bench_nodes.py") << kModule;
    setenv("FURROW_PYTHON_PATH", dir.c_str(), 1);
    setenv("PYTHONPATH", FURROW_PYTHON_DIR, 0);
    auto* reg = new furrow::NodeRegistry();
    reg->load_directory(FURROW_PLUGIN_DIR);
    reg->add(furrow::make_node_type<Frames>("bench.frames"));
    reg->add(furrow::make_node_type<Pass>("bench.pass"));
    reg->add(furrow::make_node_type<Sink>("bench.sink"));
    return reg;
  }();
  return *r;
}

std::string graph_yaml(const std::string& node) {
  const auto file = (std::filesystem::temp_directory_path() / "furrow_bench_python" / "bench_nodes.py").string();
  std::string n = node == "cpp" ? "type: bench.pass"
                                : "type: python.node\n    params: {module: " + file + ", class: " + node + "}";
  return "nodes:\n  - id: src\n    type: bench.frames\n  - id: node\n    " + n +
         "\n    inputs: {in: src.out}\n  - id: sink\n    type: bench.sink\n    inputs: {in: node.out}\n";
}

std::map<std::string, double> g_ns;  // median-ish: the last repetition's ns per packet

void run(benchmark::State& state, const std::string& node) {
  const furrow::ValidatedGraph g =
      furrow::validate_graph(furrow::parse_graph_string(graph_yaml(node), node), registry());
  furrow::RunOptions o;
  o.threads = static_cast<int>(state.range(0));
  double total = 0;
  std::int64_t n = 0;
  for (auto _ : state) {
    const furrow::RunResult r = furrow::run_graph(g, o);
    if (!r.status.is_ok()) state.SkipWithError(r.status.message().c_str());
    total += r.wall_s;
    n += kPackets;
  }
  state.counters["ns_per_packet"] = benchmark::Counter(total * 1e9 / static_cast<double>(n));
  g_ns[node + "/" + std::to_string(state.range(0))] = total * 1e9 / static_cast<double>(n);
}

void BM_CppPass(benchmark::State& s) { run(s, "cpp"); }
void BM_PythonPass(benchmark::State& s) { run(s, "Pass"); }
void BM_PythonReadsPixels(benchmark::State& s) { run(s, "Pixel"); }
BENCHMARK(BM_CppPass)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MinTime(0.5);
BENCHMARK(BM_PythonPass)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MinTime(0.5);
BENCHMARK(BM_PythonReadsPixels)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MinTime(0.5);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  std::printf("\nper-packet overhead of a Python node over a C++ pass-through (320x240 ImageFrame):\n");
  for (const char* t : {"1", "2"}) {
    const double cpp = g_ns["cpp/" + std::string(t)];
    if (cpp == 0) continue;
    for (const char* py : {"Pass", "Pixel"}) {
      const double p = g_ns[std::string(py) + "/" + t];
      if (p == 0) continue;
      std::printf("  threads %s  %-6s %8.2f us/packet (C++ %6.2f us, Python %6.2f us)  goal < 50 us\n", t, py,
                  (p - cpp) / 1e3, cpp / 1e3, p / 1e3);
    }
  }
  benchmark::Shutdown();
  return 0;
}
