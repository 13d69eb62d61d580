// SPDX-License-Identifier: Apache-2.0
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
#include "sim/render/terrain.hpp"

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

// The thesis-conditions downward frame (scenarios/thesis_field_test.yaml's sources that touch the
// renderer): rolling shutter (a pose per row), tilled relief under the camera (parallax offsets
// on the illumination grid), lens dust, the body rocking per row on the terrain and the engine.
void BM_DownwardFrameThesis(benchmark::State& state) {
  RealismParams realism;
  realism.readout_time_s = 0.030;
  realism.lens_dust_spots = 8;
  realism.lens_dust_opacity = 0.3;
  GroundCameraRenderer renderer(tractor_downward_setup(), soil(), realism);
  TerrainParams tp;
  tp.ridge_amplitude_m = 0.015;
  tp.clod_rms_m = 0.012;
  tp.clod_size_m = 0.06;
  tp.sinkage_mean_m = 0.02;
  tp.sinkage_std_m = 0.008;
  const auto terrain = std::make_shared<Terrain>(tp);
  renderer.set_terrain(terrain);
  static const VibrationGenerator vibration;
  cv::Mat image;
  std::int64_t i = 0;
  for (auto _ : state) {
    FrameState f = frame_at(i++, true);
    const double x = f.world_T_body.translation().x(), y = f.world_T_body.translation().y();
    const double t = f.time_s;
    f.perturbation_at = [&, x, y, t](double dt) {
      PosePerturbation p = vibration.at(t + dt);
      const PosePerturbation a = terrain->vehicle_attitude(x + 0.955 * dt, y + 0.296 * dt, 0.3);
      p.dz_m += a.dz_m;
      p.roll_rad += a.roll_rad;
      p.pitch_rad += a.pitch_rad + 0.003 * std::sin(2 * M_PI * 19 * (t + dt));
      return p;
    };
    renderer.render(f, image);
    benchmark::DoNotOptimize(image.data);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_DownwardFrameThesis)->Unit(benchmark::kMillisecond);

// The thesis-conditions stereo pair: both cameras as built (own intrinsics, k1 -0.29, turned a few
// mrad), a tilted rig, rolling shutter, each camera at its own exposure time through state_at,
// the operator in the scene, per-camera gains.
void BM_StereoPairThesis(benchmark::State& state) {
  static const StereoStation station = [] {
    StationParams p;
    StationCameraBuild l, r;
    l.fx = l.fy = 703.2;
    l.cx = 331.0;
    l.cy = 233.0;
    l.distortion.k1 = -0.29;
    l.distortion.k2 = 0.1;
    l.yaw_rad = 0.003;
    r = l;
    r.fx = r.fy = 697.9;
    r.cx = 312.4;
    r.yaw_rad = -0.002;
    r.pitch_rad = 0.004;
    p.left_build = l;
    p.right_build = r;
    p.rig_roll_rad = 0.006;
    p.readout_time_s = 0.030;
    p.draw_operator = true;
    return StereoStation(p);
  }();
  std::int64_t i = 0;
  for (auto _ : state) {
    StationFrame f;
    f.index = i;
    f.time_s = i / 5.0;
    const Eigen::Isometry3d body = world_T_body_from_planar(6.0 + 0.01 * i, 7.0, 0.4);
    f.world_T_body = body;
    f.pan_rad = -0.7;
    f.left_time_s = f.time_s - 0.012;
    f.right_time_s = f.time_s - 0.031;
    f.state_at = [&body, t0 = f.time_s](double t, double* pan, Eigen::Isometry3d* b) {
      *pan = -0.7 + 0.01 * (t - t0);
      *b = body * world_T_body_from_planar(1.3 * (t - t0), 0, 0);
    };
    f.left_gain_bgr = Eigen::Vector3d(1.04, 1.0, 0.97);
    f.right_gain_bgr = Eigen::Vector3d(0.95, 1.0, 1.06);
    ++i;
    StereoImages pair = station.render(f);
    benchmark::DoNotOptimize(pair.left.data);
  }
}
BENCHMARK(BM_StereoPairThesis)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_ProceduralTextureBuild(benchmark::State& state) {
  for (auto _ : state) {
    ProceduralGroundTexture texture;
    benchmark::DoNotOptimize(&texture);
  }
}
BENCHMARK(BM_ProceduralTextureBuild)->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
