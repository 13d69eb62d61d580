// SPDX-License-Identifier: Apache-2.0
// Benchmarks for plugins/vo (see docs/vo.md for the measured numbers).
//  (a) KltTracker (pyramid reuse, carried features, masked replenish, forward-backward check) vs
//      the naive loop: goodFeaturesToTrack + calcOpticalFlowPyrLK on every frame pair, 320x240.
//  (b) PhaseCorrelator (one DFT per frame, spectrum reuse) vs cv::phaseCorrelate, 320x240 and
//  640x480.
// Frames: a real ground texture (../shared/data/textures/gravel.png) warped by a known small motion
// per frame; a procedural texture when the data folder is absent.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <string>
#include <vector>

#include "furrow/memory.hpp"
#include "vo/klt_tracker.hpp"
#include "vo/phase_correlation.hpp"
#include "vo/real_fft2d.hpp"

namespace {

cv::Mat ground_texture(int size) {
  std::filesystem::path dir = FURROW_SHARED_DATA_DIR;
  if (const char* env = std::getenv("FURROW_SHARED_DATA")) dir = env;
  cv::Mat tex = cv::imread((dir / "textures" / "gravel.png").string(), cv::IMREAD_GRAYSCALE);
  if (tex.empty()) {  // procedural stand-in: blurred noise
    tex.create(512, 512, CV_8U);
    cv::RNG rng(1);
    rng.fill(tex, cv::RNG::UNIFORM, 0, 256);
    cv::GaussianBlur(tex, tex, cv::Size(7, 7), 2.0);
  }
  cv::resize(tex, tex, cv::Size(size, size), 0, 0, cv::INTER_CUBIC);
  return tex;
}

// Frame k+1 is frame k moved by one step: rotation by dtheta about the frame centre, then the
// translation `step`. Frame k is rendered from the texture with that step composed k times.
struct Sequence {
  std::vector<cv::Mat> frames;
  cv::Point2d step;
  double dtheta;
  cv::Point2d centre;  // rotation centre in frame pixels
};

cv::Matx33d step_matrix(cv::Point2d c, cv::Point2d step, double dtheta) {
  const double ca = std::cos(dtheta), sa = std::sin(dtheta);
  return cv::Matx33d(ca, -sa, c.x - ca * c.x + sa * c.y + step.x,  //
                     sa, ca, c.y - sa * c.x - ca * c.y + step.y,   //
                     0, 0, 1);
}

Sequence make_sequence(cv::Size size, int n, cv::Point2d step, double dtheta) {
  const cv::Mat tex = ground_texture(std::max(size.width, size.height) * 2);
  const cv::Rect crop((tex.cols - size.width) / 2, (tex.rows - size.height) / 2, size.width,
                      size.height);
  Sequence s{{}, step, dtheta, cv::Point2d(size.width / 2.0, size.height / 2.0)};
  // In texture coordinates: crop -> frame is a translation by -crop.tl().
  const cv::Matx33d to_frame(1, 0, -crop.x, 0, 1, -crop.y, 0, 0, 1);
  const cv::Matx33d to_tex(1, 0, crop.x, 0, 1, crop.y, 0, 0, 1);
  const cv::Matx33d one = to_tex * step_matrix(s.centre, step, dtheta) * to_frame;
  cv::Matx33d m = cv::Matx33d::eye();
  for (int k = 0; k < n; ++k) {
    cv::Mat moved;
    cv::warpAffine(tex, moved, cv::Matx23d(m.val), tex.size(), cv::INTER_CUBIC,
                   cv::BORDER_REFLECT_101);
    s.frames.push_back(moved(crop).clone());
    m = one * m;
  }
  return s;
}

// True position in frame k+1 of a point at p in frame k.
cv::Point2d true_next(const Sequence& s, cv::Point2f p) {
  const cv::Matx33d m = step_matrix(s.centre, s.step, s.dtheta);
  return cv::Point2d(m(0, 0) * p.x + m(0, 1) * p.y + m(0, 2),
                     m(1, 0) * p.x + m(1, 1) * p.y + m(1, 2));
}

constexpr int kFrames = 60;
constexpr int kMaxFeatures = 200;
const cv::Point2d kStep(1.7, -2.3);
constexpr double kDtheta = 0.004;

const Sequence& klt_sequence() {
  static const Sequence s = make_sequence(cv::Size(320, 240), kFrames, kStep, kDtheta);
  return s;
}

void record_accuracy(benchmark::State& state, const std::vector<double>& errors) {
  if (errors.empty()) return;
  std::vector<double> e = errors;
  std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
  double mean = 0.0;
  for (double v : errors) mean += v;
  state.counters["median_err_px"] = e[e.size() / 2];
  state.counters["mean_err_px"] = mean / errors.size();
}

void BM_KltTracker_320x240(benchmark::State& state) {
  const Sequence& seq = klt_sequence();
  furrow::vo::KltParams params;
  params.max_features = kMaxFeatures;
  std::vector<double> errors;
  double tracks = 0.0, pairs = 0.0, detections = 0.0;
  for (auto _ : state) {
    furrow::vo::KltTracker tracker(params);
    tracker.process(seq.frames[0]);
    for (int k = 1; k < kFrames; ++k) {
      const furrow::vo::FlowField f = tracker.process(seq.frames[k]);
      benchmark::DoNotOptimize(f.tracks.data());
      if (errors.size() < 200000) {
        for (const auto& t : f.tracks) {
          const cv::Point2d gt = true_next(seq, t.prev_pt);
          errors.push_back(std::hypot(t.cur_pt.x - gt.x, t.cur_pt.y - gt.y));
        }
      }
      tracks += f.tracks.size();
      detections += f.detected > 0;
      pairs += 1.0;
    }
  }
  state.counters["frame_pair_us"] =
      benchmark::Counter(pairs, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["tracks_per_pair"] = tracks / pairs;
  state.counters["detect_fraction"] = detections / pairs;
  record_accuracy(state, errors);
}

void BM_NaiveDetectTrack_320x240(benchmark::State& state) {
  const Sequence& seq = klt_sequence();
  const furrow::vo::KltParams p;  // same detector and LK settings as the tracker
  std::vector<double> errors;
  double tracks = 0.0, pairs = 0.0;
  std::vector<cv::Point2f> prev_pts, cur_pts;
  std::vector<unsigned char> status;
  std::vector<float> err;
  const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, p.max_iterations,
                              p.epsilon);
  for (auto _ : state) {
    for (int k = 1; k < kFrames; ++k) {
      cv::goodFeaturesToTrack(seq.frames[k - 1], prev_pts, kMaxFeatures, p.quality_level,
                              p.min_distance, cv::noArray(), p.block_size);
      cv::calcOpticalFlowPyrLK(seq.frames[k - 1], seq.frames[k], prev_pts, cur_pts, status, err,
                               p.win_size, p.max_level, term, 0, p.min_eig_threshold);
      int n = 0;
      for (std::size_t i = 0; i < prev_pts.size(); ++i) {
        if (!status[i]) continue;
        ++n;
        if (errors.size() < 200000) {
          const cv::Point2d gt = true_next(seq, prev_pts[i]);
          errors.push_back(std::hypot(cur_pts[i].x - gt.x, cur_pts[i].y - gt.y));
        }
      }
      benchmark::DoNotOptimize(cur_pts.data());
      tracks += n;
      pairs += 1.0;
    }
  }
  state.counters["frame_pair_us"] =
      benchmark::Counter(pairs, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["tracks_per_pair"] = tracks / pairs;
  record_accuracy(state, errors);
}

const Sequence& pc_sequence(int width) {
  static const Sequence s320 = make_sequence(cv::Size(320, 240), 16, cv::Point2d(2.4, -1.3), 0.0);
  static const Sequence s640 = make_sequence(cv::Size(640, 480), 16, cv::Point2d(4.8, -2.6), 0.0);
  return width == 320 ? s320 : s640;
}

void BM_PhaseCorrelator(benchmark::State& state) {
  state.SetLabel(furrow::vo::RealFft2d::backend());  // fftw3f, kissfft or opencv (CMake FURROW_FFT)
  const Sequence& seq = pc_sequence(static_cast<int>(state.range(0)));
  furrow::vo::PhaseCorrelator pc;
  std::vector<double> errors;
  const int n = static_cast<int>(seq.frames.size());
  pc.process(seq.frames[0]);
  int k = 1;
  double pairs = 0.0;
  for (auto _ : state) {
    const furrow::vo::PhaseShift s = pc.process(seq.frames[k]);
    benchmark::DoNotOptimize(s);
    if (errors.size() < 1000)
      errors.push_back(std::hypot(s.shift.x - seq.step.x, s.shift.y - seq.step.y));
    pairs += 1.0;
    if (++k == n) {  // restart the sequence (outside the correlation of a pair)
      state.PauseTiming();
      pc.reset();
      pc.process(seq.frames[0]);
      k = 1;
      state.ResumeTiming();
    }
  }
  record_accuracy(state, errors);
}

// The default graph's registration (graphs/vo_phase_correlation.yaml: the full-frame shift as
// prior, then 3 x 3 tiles of 64 px), per pair; accuracy is the mean tile shift's error against the
// known step (the sequence has no rotation, so every tile should read the step).
void BM_TiledPhaseRegistration(benchmark::State& state) {
  state.SetLabel(furrow::vo::RealFft2d::backend());
  const Sequence& seq = pc_sequence(static_cast<int>(state.range(0)));
  furrow::vo::TiledPhaseRegistration reg;
  std::vector<double> errors;
  const int n = static_cast<int>(seq.frames.size());
  reg.process(seq.frames[0]);
  int k = 1;
  for (auto _ : state) {
    const furrow::vo::TiledShift s = reg.process(seq.frames[k]);
    benchmark::DoNotOptimize(s.valid_tiles);
    if (errors.size() < 1000 && s.valid_tiles > 0) {
      cv::Point2d mean(0, 0);
      for (const furrow::vo::TileShift& t : s.tiles)
        if (t.valid) mean += t.shift;
      mean *= 1.0 / s.valid_tiles;
      errors.push_back(std::hypot(mean.x - seq.step.x, mean.y - seq.step.y));
    }
    if (++k == n) {  // restart the sequence (outside the registration of a pair)
      state.PauseTiming();
      reg.reset();
      reg.process(seq.frames[0]);
      k = 1;
      state.ResumeTiming();
    }
  }
  record_accuracy(state, errors);
}

// The correlator's two transforms alone at 320x240: one forward DFT, and the cross power with its
// inverse DFT (the back end is the label; -DFURROW_WITH_FFTW=OFF gives cv::dft's figures).
void BM_RealFft2d(benchmark::State& state) {
  furrow::vo::RealFft2d fft;
  state.SetLabel(furrow::vo::RealFft2d::backend());
  fft.prepare(cv::Size(320, 240));
  pc_sequence(320).frames[0].convertTo(fft.input(), CV_32F);
  fft.forward(0, 240);
  fft.forward(1, 240);
  for (auto _ : state) {
    if (state.range(0) == 0) {
      fft.forward(1, 240);
    } else {
      benchmark::DoNotOptimize(fft.correlate(0, 1).data);
    }
  }
}

// What a caller of cv::phaseCorrelate does per pair: both frames to float, window made once.
void BM_CvPhaseCorrelate(benchmark::State& state) {
  const Sequence& seq = pc_sequence(static_cast<int>(state.range(0)));
  cv::Mat hann;
  cv::createHanningWindow(hann, seq.frames[0].size(), CV_32F);
  std::vector<double> errors;
  const int n = static_cast<int>(seq.frames.size());
  int k = 1;
  cv::Mat a, b;
  for (auto _ : state) {
    seq.frames[k - 1].convertTo(a, CV_32F);
    seq.frames[k].convertTo(b, CV_32F);
    const cv::Point2d s = cv::phaseCorrelate(a, b, hann);
    benchmark::DoNotOptimize(s);
    if (errors.size() < 1000) errors.push_back(std::hypot(s.x - seq.step.x, s.y - seq.step.y));
    if (++k == n) k = 1;
  }
  record_accuracy(state, errors);
}

}  // namespace

BENCHMARK(BM_KltTracker_320x240)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_NaiveDetectTrack_320x240)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_PhaseCorrelator)
    ->Arg(320)
    ->Arg(640)
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_TiledPhaseRegistration)
    ->Arg(320)
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_RealFft2d)
    ->ArgName("inverse")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_CvPhaseCorrelate)
    ->Arg(320)
    ->Arg(640)
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

// One core: OpenCV would otherwise split LK over worker threads whose CPU time the per-thread clock
// of Google Benchmark does not see (and the graph's own threads are busy on a tractor).
// The allocator as the furrow CLI sets it (furrow/memory.hpp), so both loops run as in a graph.
int main(int argc, char** argv) {
  furrow::keep_freed_memory();
  cv::setNumThreads(1);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
