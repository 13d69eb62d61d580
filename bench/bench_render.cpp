// Rendering speed of the synthetic cameras (goal: 640x480 downward frame under 2 ms median on one
// core). Run: ./build/bin/bench_render --benchmark_repetitions=5
//
// Instructions per frame (docs/sim_render.md; divide Ir of render() by the frames rendered):
//   valgrind --tool=callgrind --toggle-collect='*GroundCameraRenderer::render*' ./build/bin/bench_render
//     --benchmark_filter='BM_DownwardFrame/0' --benchmark_min_time=0.01   (one line)
#include <memory>

#include <benchmark/benchmark.h>

#include "sim/render/renderer.hpp"
#include "sim/render/stereo_station.hpp"

namespace {

using namespace furrow::sim;

std::shared_ptr<const GroundTexture> soil() {
  static const auto texture = std::make_shared<const ProceduralGroundTexture>();
  return texture;
}

// The tractor driving at 1 m/s, 30 fps, heading 0.3 rad: every frame sees new ground.
FrameState frame_at(std::int64_t i, bool vibrate) {
  static const VibrationGenerator vibration;
  FrameState f;
  f.index = i;
  f.time_s = i / 30.0;
  const double s = (i % 3000) / 30.0;
  f.world_T_body = world_T_body_from_planar(2.0 + s * 0.955, 2.0 + s * 0.296, 0.3);
  f.forward_speed_m_s = 1.0;
  if (vibrate) f.perturbation = vibration.at(f.time_s);
  return f;
}

void BM_DownwardFrame(benchmark::State& state) {
  GroundCameraRenderer renderer(tractor_downward_setup(), soil());
  const bool vibrate = state.range(0) != 0;
  cv::Mat image;
  std::int64_t i = 0;
  for (auto _ : state) {
    renderer.render(frame_at(i++, vibrate), image);
    benchmark::DoNotOptimize(image.data);
  }
  state.SetItemsProcessed(state.iterations());
}
// Arg 0: rigid camera (affine ground mapping); 1: with vibration (projective path).
BENCHMARK(BM_DownwardFrame)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The same with the AVX2 kernels switched off: the portable path a CPU without AVX2 takes (same
// bytes, see SimRenderImage.VectorAndScalarKernelsGiveTheSameBytes).
void BM_DownwardFrameScalarKernels(benchmark::State& state) {
  GroundCameraRenderer renderer(tractor_downward_setup(), soil());
  const bool vibrate = state.range(0) != 0;
  const bool simd = detail::simd_enabled();
  detail::set_simd_enabled(false);
  cv::Mat image;
  std::int64_t i = 0;
  for (auto _ : state) {
    renderer.render(frame_at(i++, vibrate), image);
    benchmark::DoNotOptimize(image.data);
  }
  detail::set_simd_enabled(simd);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_DownwardFrameScalarKernels)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_DownwardFrameCutGrass(benchmark::State& state) {
  ProceduralTextureParams p;
  p.surface = SurfaceKind::kCutGrass;
  GroundCameraRenderer renderer(tractor_downward_setup(), std::make_shared<ProceduralGroundTexture>(p));
  cv::Mat image;
  std::int64_t i = 0;
  for (auto _ : state) {
    renderer.render(frame_at(i++, false), image);
    benchmark::DoNotOptimize(image.data);
  }
}
BENCHMARK(BM_DownwardFrameCutGrass)->Unit(benchmark::kMillisecond);

void BM_ForwardTiltedFrame(benchmark::State& state) {
  GroundCameraRenderer renderer(forward_tilted_setup(), soil());
  cv::Mat image;
  std::int64_t i = 0;
  for (auto _ : state) {
    renderer.render(frame_at(i++, true), image);
    benchmark::DoNotOptimize(image.data);
  }
}
BENCHMARK(BM_ForwardTiltedFrame)->Unit(benchmark::kMillisecond);

void BM_StereoPair(benchmark::State& state) {
  static const StereoStation station;
  std::int64_t i = 0;
  for (auto _ : state) {
    StationFrame f;
    f.index = i;
    f.time_s = i / 5.0;
    f.world_T_body = world_T_body_from_planar(6.0 + 0.01 * i, 7.0, 0.4);
    f.pan_rad = -0.7;
    ++i;
    StereoImages pair = station.render(f);
    benchmark::DoNotOptimize(pair.left.data);
  }
}
BENCHMARK(BM_StereoPair)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_ProceduralTextureBuild(benchmark::State& state) {
  for (auto _ : state) {
    ProceduralGroundTexture texture;
    benchmark::DoNotOptimize(&texture);
  }
}
BENCHMARK(BM_ProceduralTextureBuild)->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
