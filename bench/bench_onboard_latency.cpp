// SPDX-License-Identifier: Apache-2.0
// Onboard latency (issue 9): from a camera frame entering the tractor graph to the actuator frame
// that answers it leaving actuation.sink, in live mode, on graphs/field_test_onboard.yaml (the
// field-test chain: undistort, KLT + ICR VO, stereo station, gated EKF, then the path follower and
// the actuator sink). capture.dataset replays a small simulated recording at its recorded pace and
// stamps each packet with CLOCK_MONOTONIC at emission; the sink measures wire time minus stamp
// for every frame carrying a fresh command (actuation.sink stamp_clock: monotonic).
//
//   ./build/bin/bench_onboard_latency --benchmark_repetitions=5
//
// Arg send_on_command:1 is the sink's default; :0 sends only at the 50 ms period tick (the
// difference is the wait for the tick). One iteration = one live run of the 4 s recording (121 frames). Counters: p50_ms, p99_ms,
// max_ms of that run's frame-to-actuator latency, and frames measured. The dataset is simulated
// once into <build>/bench_data/small_default with the build's `furrow sim`.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>

#include <benchmark/benchmark.h>

#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/registry.hpp"

namespace {

namespace fs = std::filesystem;

const fs::path kBuild = FURROW_BENCH_BINARY_DIR;
const fs::path kSource = FURROW_BENCH_SOURCE_DIR;

fs::path dataset() {
  static const fs::path dir = [] {
    const fs::path d = kBuild / "bench_data" / "small_default";
    if (fs::exists(d / "dataset.yaml")) return d;
    fs::create_directories(d.parent_path());
    const fs::path mine = d.string() + ".tmp" + std::to_string(::getpid());
    const std::string cmd = "\"" + (kBuild / "bin" / "furrow").string() + "\" sim \"" +
                            (kSource / "scenarios" / "small_default.yaml").string() + "\" --out \"" +
                            mine.string() + "\" --force --quiet";
    if (std::system(cmd.c_str()) != 0) return fs::path();
    std::error_code ec;
    fs::rename(mine, d, ec);
    if (ec) fs::remove_all(mine, ec);
    return d;
  }();
  return dir;
}

std::int64_t counter(const furrow::RunResult& r, const std::string& node, const std::string& name) {
  for (const auto& n : r.nodes) {
    if (n.id != node) continue;
    const auto it = n.counters.find(name);
    return it == n.counters.end() ? -1 : it->second;
  }
  return -1;
}

void BM_FrameToActuatorLatency(benchmark::State& state) {
  const fs::path data = dataset();
  if (data.empty()) {
    state.SkipWithError("could not simulate the dataset (is bin/furrow built?)");
    return;
  }
  furrow::NodeRegistry registry;
  registry.load_directory(kBuild / "lib" / "furrow" / "plugins");
  furrow::GraphOptions opt;
  opt.vars["dataset"] = data.string();
  opt.vars["out"] = (kBuild / "bench_data" / ("onboard_out." + std::to_string(::getpid()))).string();
  // Arg 1: actuation.sink sends fresh commands at once (the default); 0: only at its 50 ms tick.
  if (state.range(0) == 0) opt.sets.push_back("actuators.send_on_command=false");
  furrow::ValidatedGraph graph;
  try {
    graph = furrow::validate_graph(
        furrow::parse_graph_file(kSource / "graphs" / "field_test_onboard.yaml", opt), registry);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  furrow::RunOptions run;
  run.mode = furrow::RunMode::kLive;
  run.realtime_factor = 1.0;
  double p50 = 0, p99 = 0, mx = 0, frames = 0;
  for (auto _ : state) {
    const furrow::RunResult r = furrow::run_graph(graph, run);
    if (r.status.is_error()) {
      state.SkipWithError(r.status.message().c_str());
      break;
    }
    p50 = counter(r, "actuators", "latency_p50_us") / 1000.0;
    p99 = counter(r, "actuators", "latency_p99_us") / 1000.0;
    mx = counter(r, "actuators", "latency_max_us") / 1000.0;
    frames = static_cast<double>(counter(r, "actuators", "latency_frames"));
  }
  state.counters["p50_ms"] = p50;
  state.counters["p99_ms"] = p99;
  state.counters["max_ms"] = mx;
  state.counters["frames"] = frames;
  std::error_code ec;
  fs::remove_all(opt.vars["out"], ec);
}
BENCHMARK(BM_FrameToActuatorLatency)
    ->ArgName("send_on_command")
    ->Arg(1)
    ->Arg(0)
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
