// SPDX-License-Identifier: Apache-2.0
// Per-frame cost of undistortion (thesis 4.4.5 step 1) on one core, 640x480 input:
//  (a) the undistort node's path: remap tables built once (CV_16SC2 fixed point), one remap
//      straight to 320x240 (resize folded into the map) / to 640x480;
//  (b) the same with float maps (CV_32FC1);
//  (c) plain cv::undistort per frame (rebuilds its maps every call), and cv::undistort followed
//      by cv::resize to 320x240, the naive pipeline.
// Frame: a real 640x480 chessboard image (../shared/data/calibration/chessboard_stereo) when
// present, else noise. cv::setNumThreads(1): one core, as on the tractor's laptop.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "undistort/rectify_maps.hpp"

namespace {

namespace ud = furrow::undistort;

cv::Mat frame(bool colour) {
  std::filesystem::path dir = FURROW_SHARED_DATA_DIR;
  if (const char* env = std::getenv("FURROW_SHARED_DATA")) dir = env;
  cv::Mat img = cv::imread((dir / "calibration" / "chessboard_stereo" / "left01.jpg").string(),
                           colour ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE);
  if (img.empty() || img.size() != cv::Size(640, 480)) {
    img.create(480, 640, colour ? CV_8UC3 : CV_8UC1);
    cv::RNG(3).fill(img, cv::RNG::UNIFORM, 0, 256);
  }
  return img;
}

ud::CameraCalibration calibration() {
  ud::CameraCalibration c;
  c.image_size = cv::Size(640, 480);
  c.camera_matrix = (cv::Mat_<double>(3, 3) << 533.0, 0, 341.6, 0, 533.3, 234.6, 0, 0, 1);
  c.distortion = (cv::Mat_<double>(1, 5) << -0.288, 0.108, 0.0012, -0.0002, -0.017);
  return c;
}

void BM_RemapPrecomputed(benchmark::State& state) {
  cv::setNumThreads(1);
  const bool colour = state.range(0) != 0;
  const int out_w = static_cast<int>(state.range(1));
  const auto type = state.range(2) != 0 ? ud::MapType::kFloat : ud::MapType::kFixedPoint;
  const cv::Mat in = frame(colour);
  const ud::RemapTable t =
      ud::make_undistort_maps(calibration(), cv::Size(out_w, out_w * 3 / 4), -1.0, type);
  cv::Mat out;
  for (auto _ : state) {
    cv::remap(in, out, t.map1, t.map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    benchmark::DoNotOptimize(out.data);
  }
  state.SetLabel(std::string(colour ? "bgr " : "grey ") + "640x480->" + std::to_string(out_w) +
                 "x" + std::to_string(out_w * 3 / 4) +
                 (type == ud::MapType::kFloat ? " float maps" : " 16SC2"));
}

void BM_CvUndistort(benchmark::State& state) {
  cv::setNumThreads(1);
  const bool colour = state.range(0) != 0;
  const bool resize = state.range(1) != 0;
  const cv::Mat in = frame(colour);
  const auto c = calibration();
  cv::Mat out, small;
  for (auto _ : state) {
    cv::undistort(in, out, c.camera_matrix, c.distortion);
    if (resize) cv::resize(out, small, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
    benchmark::DoNotOptimize(out.data);
    benchmark::DoNotOptimize(small.data);
  }
  state.SetLabel(std::string(colour ? "bgr " : "grey ") +
                 (resize ? "cv::undistort + cv::resize -> 320x240" : "cv::undistort 640x480"));
}

void BM_BuildMaps(benchmark::State& state) {
  cv::setNumThreads(1);
  const auto c = calibration();
  for (auto _ : state) {
    const auto t = ud::make_undistort_maps(c, cv::Size(320, 240), -1.0);
    benchmark::DoNotOptimize(t.map1.data);
  }
  state.SetLabel("once per node, in open()");
}

}  // namespace

BENCHMARK(BM_RemapPrecomputed)
    ->ArgNames({"bgr", "out_w", "float"})
    ->Args({0, 320, 0})
    ->Args({1, 320, 0})
    ->Args({0, 640, 0})
    ->Args({0, 320, 1})
    ->Args({0, 640, 1})
    ->Repetitions(7)
    ->ReportAggregatesOnly(true)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CvUndistort)
    ->ArgNames({"bgr", "resize"})
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({1, 0})
    ->Repetitions(7)
    ->ReportAggregatesOnly(true)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BuildMaps)->Repetitions(3)->ReportAggregatesOnly(true)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
