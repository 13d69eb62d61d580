// SPDX-License-Identifier: Apache-2.0
// Dataset replay against plain image decoding (issue 4: replay must not be slower than decoding
// its images). Writes a 60-frame 640x480 grey dataset once with the dataset writer, then measures
// per frame, in the same run:
//   BM_DecodePngs       cv::imread of each PNG file of the stream, one after the other (the floor);
//   BM_DecodePngReader  the same files through io::PngReader, the decoder capture.dataset uses;
//   BM_ReplayInPlace    capture.dataset's produce() with prefetch: 0 (decodes in the call);
//   BM_ReplayPrefetch   the same with the default prefetch: 4 (decodes on the reader thread);
// frames dropped after use (what a graph pays). The sides take turns (bench/interleave.hpp): each
// round runs every side once, and the ratios to cv::imread are taken per round; printed: medians
// and min-max of wall and process CPU time per frame (CPU counts every thread: the decoding moves
// to the reader thread, it does not vanish). Command: ./build/bin/bench_replay --rounds=9
// (one side alone through Google Benchmark: --benchmark_filter=BM_ReplayPrefetch).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "furrow/node.hpp"
#include "io/capture_dataset.hpp"
#include "io/dataset.hpp"
#include "io/png_reader.hpp"
#include "interleave.hpp"

namespace {

constexpr int kFrames = 60;

const std::filesystem::path& dataset_dir() {
  static const std::filesystem::path dir = [] {
    const auto d = std::filesystem::temp_directory_path() / "furrow_bench_replay";
    std::filesystem::remove_all(d);
    furrow::io::DatasetWriter w;
    if (!w.open(d, true).is_ok()) std::abort();
    std::mt19937 rng(7);
    cv::Mat base(480 + kFrames, 640, CV_8UC1);
    cv::randu(base, 0, 255);
    cv::GaussianBlur(base, base, cv::Size(0, 0), 1.5);  // soil-like, compresses like a photo
    for (int i = 0; i < kFrames; ++i) {
      const cv::Mat frame = base.rowRange(i, i + 480).clone();
      if (!w.write_image("down", static_cast<std::int64_t>(i) * 33'333'333, frame).is_ok()) std::abort();
    }
    if (!w.finish(furrow::io::DatasetInfo{}).is_ok()) std::abort();
    return d;
  }();
  return dir;
}

std::vector<std::filesystem::path> pngs() {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dataset_dir() / "down")) {
    if (e.path().extension() == ".png") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// One pass of each side, for the interleaved comparison in main().
void decode_pass_imread(const std::vector<std::filesystem::path>& files) {
  for (const auto& f : files) {
    cv::Mat m = cv::imread(f.string(), cv::IMREAD_UNCHANGED);
    benchmark::DoNotOptimize(m.data);
  }
}

void decode_pass_reader(const std::vector<std::filesystem::path>& files) {
  static furrow::io::PngReader reader;
  for (const auto& f : files) {
    cv::Mat m = reader.read(f);
    benchmark::DoNotOptimize(m.data);
  }
  if (reader.fallbacks() != 0) {
    std::fprintf(stderr, "PngReader fell back to OpenCV\n");
    std::exit(1);
  }
}

void replay_pass(int prefetch);

// Decodes every PNG of the stream with `decode` per iteration; counter: wall time per frame.
template <class Decode>
void decode_all(benchmark::State& state, Decode decode) {
  const auto files = pngs();
  for (auto _ : state) {
    for (const auto& f : files) {
      cv::Mat m = decode(f);
      benchmark::DoNotOptimize(m.data);
    }
  }
  state.counters["us_per_frame"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * static_cast<double>(files.size()),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_DecodePngs(benchmark::State& state) {
  decode_all(state, [](const std::filesystem::path& f) {
    return cv::imread(f.string(), cv::IMREAD_UNCHANGED);
  });
}

// The least a graph needs: the node itself behind a bare Context, each frame dropped after use as a
// consumer would (the test harness keeps every output, which would add fresh-memory page faults).
class BenchContext final : public furrow::Context {
 public:
  const std::string& node_id() const override { return id_; }
  const std::string& node_type() const override { return type_; }
  furrow::RunMode mode() const override { return furrow::RunMode::kReplay; }
  double realtime_factor() const override { return 0.0; }
  bool stop_requested() const override { return false; }
  const std::filesystem::path& graph_dir() const override { return dir_; }
  void info(const std::string&) override {}
  void warning(const std::string&) override {}
  void count(const std::string&, std::int64_t) override {}

 private:
  std::string id_ = "data", type_ = "capture.dataset";
  std::filesystem::path dir_ = std::filesystem::current_path();
};

// The decoder capture.dataset uses (io/png_reader.hpp: libdeflate + our unfiltering), alone.
void BM_DecodePngReader(benchmark::State& state) {
  furrow::io::PngReader reader;
  decode_all(state, [&reader](const std::filesystem::path& f) { return reader.read(f); });
  if (reader.fallbacks() != 0) state.SkipWithError("PngReader fell back to OpenCV");
}

double process_cpu_s() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

void replay(benchmark::State& state, int prefetch) {
  static const furrow::NodeTypeInfo type =
      furrow::make_node_type<furrow::io::CaptureDataset>("capture.dataset");
  furrow::io::CaptureDataset::Params params;
  params.path = dataset_dir().string();
  params.prefetch = prefetch;
  BenchContext ctx;
  std::vector<furrow::OutputSet::Emission> out;
  const double cpu0 = process_cpu_s();
  for (auto _ : state) {
    furrow::io::CaptureDataset node(params);
    if (!node.open(ctx).is_ok()) state.SkipWithError("open failed");
    int frames = 0;
    for (;;) {
      out.clear();
      furrow::OutputSet os(type.contract, out);
      const furrow::Status st = node.produce(os);
      if (st.is_end_of_stream()) break;
      if (!st.is_ok()) {
        state.SkipWithError(st.message().c_str());
        break;
      }
      frames += static_cast<int>(out.size());
    }
    node.close(ctx);
    if (frames != kFrames) state.SkipWithError("replay lost frames");
  }
  const double frames = static_cast<double>(state.iterations()) * kFrames;
  state.counters["us_per_frame"] =
      benchmark::Counter(frames, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["process_cpu_us_per_frame"] = (process_cpu_s() - cpu0) / frames * 1e6;
}

void replay_pass(int prefetch) {
  static const furrow::NodeTypeInfo type =
      furrow::make_node_type<furrow::io::CaptureDataset>("capture.dataset");
  furrow::io::CaptureDataset::Params params;
  params.path = dataset_dir().string();
  params.prefetch = prefetch;
  BenchContext ctx;
  std::vector<furrow::OutputSet::Emission> out;
  furrow::io::CaptureDataset node(params);
  if (!node.open(ctx).is_ok()) std::exit(1);
  int frames = 0;
  for (;;) {
    out.clear();
    furrow::OutputSet os(type.contract, out);
    const furrow::Status st = node.produce(os);
    if (st.is_end_of_stream()) break;
    if (!st.is_ok()) {
      std::fprintf(stderr, "%s\n", st.message().c_str());
      std::exit(1);
    }
    frames += static_cast<int>(out.size());
  }
  node.close(ctx);
  if (frames != kFrames) {
    std::fprintf(stderr, "replay lost frames\n");
    std::exit(1);
  }
}

void BM_ReplayInPlace(benchmark::State& state) { replay(state, 0); }
void BM_ReplayPrefetch(benchmark::State& state) { replay(state, 4); }

BENCHMARK(BM_DecodePngs)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_DecodePngReader)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ReplayInPlace)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ReplayPrefetch)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  const int rounds = furrow::bench::take_rounds_flag(argc, argv, 9);
  bool filtered = false;
  for (int i = 1; i < argc; ++i) filtered |= std::strncmp(argv[i], "--benchmark_filter", 18) == 0;
  benchmark::Initialize(&argc, argv);
  if (filtered) {  // sides alone through Google Benchmark (perf, callgrind)
    benchmark::RunSpecifiedBenchmarks();
  } else {
    const auto files = pngs();
    constexpr double kUsPerFrame = 1e6 / kFrames;
    furrow::bench::interleave(
        std::to_string(kFrames) + " frames 640x480 grey, per frame",
        {{"cv::imread", [&] { decode_pass_imread(files); }, kUsPerFrame},
         {"io::PngReader", [&] { decode_pass_reader(files); }, kUsPerFrame},
         {"replay prefetch 0", [] { replay_pass(0); }, kUsPerFrame},
         {"replay prefetch 4", [] { replay_pass(4); }, kUsPerFrame}},
        0, rounds, "us");
  }
  benchmark::Shutdown();
  std::filesystem::remove_all(dataset_dir());
  return 0;
}
