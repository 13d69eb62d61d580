// SPDX-License-Identifier: Apache-2.0
// Cost of the fusion core (plugins/fusion): EKF predict (eq. 6.11), update (eq. 6.9-6.14 with the
// chi-square gate), one predict + update step, and a lagged fix that forces a replay of N
// odometry steps. Run: ./build-fusion/bin/bench_fusion
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <random>
#include <vector>

#include "fusion/ekf.hpp"
#include "fusion/lagged_ekf.hpp"

namespace {

using furrow::fusion::Ekf;
using furrow::fusion::EkfOptions;
using furrow::fusion::EkfState;
using furrow::fusion::LaggedEkf;
using furrow::fusion::LaggedEkfOptions;
using furrow::fusion::OdometryIncrement;
using furrow::fusion::RangeBearingMeasurement;

constexpr std::int64_t kOdomPeriod = 33333333;  // 30 Hz
constexpr int kInputs = 4096;                   // precomputed, cycled

struct Inputs {
  std::vector<OdometryIncrement> increments;
  std::vector<RangeBearingMeasurement> fixes;
};

// A vehicle driving a gentle curve 6-10 m from the station, with noisy odometry and fixes.
const Inputs& inputs() {
  static const Inputs data = [] {
    Inputs in;
    std::mt19937_64 rng(1);
    std::normal_distribution<double> n(0.0, 1.0);
    Eigen::Vector3d truth(6.0, 2.0, 0.4);
    for (int k = 0; k < kInputs; ++k) {
      OdometryIncrement u;
      u.d_distance = 0.04 + 0.002 * n(rng);
      u.d_theta = 0.005 * std::sin(0.01 * k) + 0.001 * n(rng);
      u.covariance = Eigen::Vector2d(4e-6, 1e-6).asDiagonal();
      truth = furrow::fusion::process_model(truth, u.d_distance, u.d_theta);
      in.increments.push_back(u);
      RangeBearingMeasurement m;
      const Eigen::Vector2d z = furrow::fusion::measurement_model(truth, m.station);
      m.range = z(0) + 0.05 * n(rng);
      m.bearing = z(1) + 0.005 * n(rng);
      m.covariance = Eigen::Vector2d(0.0025, 2.5e-5).asDiagonal();
      in.fixes.push_back(m);
    }
    return in;
  }();
  return data;
}

EkfOptions options() {
  EkfOptions o;
  o.initial_pose = Eigen::Vector3d(6.0, 2.0, 0.4);
  return o;
}

void BM_Predict(benchmark::State& state) {
  const Inputs& in = inputs();
  Ekf ekf(options());
  const EkfState start = ekf.state();
  int k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(ekf.predict(in.increments[k]));
    if (++k == kInputs) {
      k = 0;
      ekf.set_state(start);
    }
  }
}
BENCHMARK(BM_Predict);

void BM_Update(benchmark::State& state) {
  const Inputs& in = inputs();
  Ekf ekf(options());
  for (int k = 0; k < 30; ++k) ekf.predict(in.increments[k]);
  const EkfState prior = ekf.state();
  int k = 0;
  for (auto _ : state) {
    ekf.set_state(prior);
    benchmark::DoNotOptimize(ekf.update(in.fixes[k]));
    k = (k + 1) % 64;
  }
}
BENCHMARK(BM_Update);

void BM_PredictUpdateStep(benchmark::State& state) {
  const Inputs& in = inputs();
  Ekf ekf(options());
  const EkfState start = ekf.state();
  int k = 0;
  for (auto _ : state) {
    ekf.predict(in.increments[k]);
    benchmark::DoNotOptimize(ekf.update(in.fixes[k]));
    if (++k == kInputs) {
      k = 0;
      ekf.set_state(start);
    }
  }
}
BENCHMARK(BM_PredictUpdateStep);

// Steady state of LaggedEkf::add_increment with a full 2 s history (no lagged fix).
void BM_LaggedIncrement(benchmark::State& state) {
  const Inputs& in = inputs();
  LaggedEkfOptions o;
  o.ekf = options();
  LaggedEkf filter(o);
  filter.set_start_time(0);
  std::int64_t stamp = 0;
  int k = 0;
  for (auto _ : state) {
    stamp += kOdomPeriod;
    benchmark::DoNotOptimize(filter.add_increment(stamp, in.increments[k]));
    k = (k + 1) % kInputs;
  }
}
BENCHMARK(BM_LaggedIncrement);

// One fix stamped N odometry steps in the past (between two frames): rewind, split, update and
// replay N increments (and the fixes among them, one per 6 steps). Manual time: only the
// add_measurement call is timed, the filter is restored between iterations.
void BM_LaggedReplay(benchmark::State& state) {
  const int lag_steps = static_cast<int>(state.range(0));
  const Inputs& in = inputs();
  LaggedEkfOptions o;
  o.ekf = options();
  o.history_window_ns = (lag_steps + 30) * kOdomPeriod;
  o.history_capacity = lag_steps + lag_steps / 6 + 96;
  LaggedEkf prepared(o);
  prepared.set_start_time(0);
  const int steps = lag_steps + 60;
  for (int k = 1; k <= steps; ++k) {
    prepared.add_increment(k * kOdomPeriod, in.increments[k]);
    if (k % 6 == 0) prepared.add_measurement(k * kOdomPeriod, in.fixes[k]);
  }
  const std::int64_t lagged_stamp = (steps - lag_steps) * kOdomPeriod - kOdomPeriod / 3;
  LaggedEkf filter = prepared;
  int replayed = 0;
  for (auto _ : state) {
    filter = prepared;
    const auto t0 = std::chrono::steady_clock::now();
    const auto result = filter.add_measurement(lagged_stamp, in.fixes[steps - lag_steps]);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(result);
    replayed = result.replayed;
    state.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
  }
  state.counters["replayed_entries"] = replayed;
}
BENCHMARK(BM_LaggedReplay)
    ->Arg(1)
    ->Arg(10)
    ->Arg(30)
    ->Arg(60)
    ->Arg(150)
    ->Arg(300)
    ->UseManualTime()
    ->Iterations(20000);

}  // namespace

BENCHMARK_MAIN();
