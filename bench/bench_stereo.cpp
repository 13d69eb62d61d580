// SPDX-License-Identifier: Apache-2.0
// Stereo station cost per 640x480 pair on one core: tag detection (HSV filter, smoothing, blobs
// on the right image), scan-line matching (NCC + sub-pixel + centroid refinement) and range /
// bearing, separately and chained. Pairs are rendered once by furrow_sim_render (ball at 3, 7,
// 11 and 15 m). Goal: >= 100 pairs/s for the chain (thesis 5.6 ran at 5 Hz).
#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "sim/render/stereo_station.hpp"
#include "stereo/match_node.hpp"
#include "stereo/stereo_geometry.hpp"
#include "stereo/tag_detect_node.hpp"

namespace {

using namespace furrow;

struct Data {
  std::vector<msg::ImagePair> pairs;
  std::vector<msg::TagObservation> detected, matched;
  stereo::TagDetectNode::Params detect_params;
  stereo::MatchNode::Params match_params;
  stereo::TagDetector detector{stereo::TagDetectNode::detector_params(stereo::TagDetectNode::Params{})};
  stereo::TagDetector colour{stereo::MatchNode::colour_params(stereo::MatchNode::Params{})};
  stereo::StereoCalibration calib;
};

const Data& data() {
  static const Data d = [] {
    cv::setNumThreads(1);  // one core
    Data d;
    const sim::StereoStation station;
    int i = 0;
    for (double r : {3.0, 7.0, 11.0, 15.0}) {
      const double b = 0.6;
      sim::StationFrame f;
      f.index = i++;
      f.pan_rad = b - M_PI / 2 + 0.1;
      f.world_T_body = sim::world_T_body_from_planar(r * std::cos(b), r * std::sin(b), 0.4);
      const sim::StereoImages im = station.render(f);
      msg::ImagePair p;
      p.left.image = im.left;
      p.right.image = im.right;
      d.pairs.push_back(p);
    }
    for (const auto& p : d.pairs) {
      const stereo::TagDetection t = d.detector.detect(p.right.image);
      msg::TagObservation o;
      o.found = t.found;
      o.confidence = t.confidence;
      o.right_px = t.center;
      d.detected.push_back(o);
      d.matched.push_back(stereo::MatchNode::match(d.match_params, d.colour, p, o));
    }
    return d;
  }();
  return d;
}

stereo::RangeBearingInput rb_input(const msg::TagObservation& t) {
  stereo::RangeBearingInput in;
  in.disparity = t.disparity;
  in.u_left = t.left_px.x;
  in.u_right = t.right_px.x;
  in.pan_rad = -0.9;
  return in;
}

void BM_TagDetect(benchmark::State& state) {
  const Data& d = data();
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(d.detector.detect(d.pairs[i++ % d.pairs.size()].right.image));
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_Match(benchmark::State& state) {
  const Data& d = data();
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ % d.pairs.size();
    benchmark::DoNotOptimize(stereo::MatchNode::match(d.match_params, d.colour, d.pairs[k], d.detected[k]));
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_RangeBearing(benchmark::State& state) {
  const Data& d = data();
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(stereo::range_bearing(d.calib, rb_input(d.matched[i++ % d.matched.size()])));
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_Chain(benchmark::State& state) {
  const Data& d = data();
  std::size_t i = 0;
  for (auto _ : state) {
    const msg::ImagePair& p = d.pairs[i++ % d.pairs.size()];
    const stereo::TagDetection t = d.detector.detect(p.right.image);
    msg::TagObservation o;
    o.found = t.found;
    o.confidence = t.confidence;
    o.right_px = t.center;
    const msg::TagObservation m = stereo::MatchNode::match(d.match_params, d.colour, p, o);
    benchmark::DoNotOptimize(stereo::range_bearing(d.calib, rb_input(m)));
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel("items/s = pairs/s");
}

BENCHMARK(BM_TagDetect)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Match)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RangeBearing)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Chain)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
