// SPDX-License-Identifier: Apache-2.0
// Counts heap allocations during filter steps: there must be none after construction.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "fusion/ekf.hpp"
#include "fusion/lagged_ekf.hpp"
#include "fusion_sim.hpp"

namespace {
std::atomic<long> g_allocations{0};

void* counted_alloc(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
}  // namespace

// Replacing the global allocation functions is allowed by the standard ([replacement.functions]).
void* operator new(std::size_t size) { return counted_alloc(size); }
void* operator new[](std::size_t size) { return counted_alloc(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(size == 0 ? 1 : size);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(size == 0 ? 1 : size);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }

namespace furrow::fusion {
namespace {

constexpr std::int64_t kPeriod = 33333333;

TEST(Allocation, EkfAndLaggedEkfStepsDoNotAllocate) {
  test::ModelSimulator sim;
  sim.truth = Eigen::Vector3d(6.0, 2.0, 0.4);
  LaggedEkfOptions options;
  options.ekf.initial_pose = sim.truth;
  Ekf ekf(options.ekf);
  LaggedEkf lagged(options);
  lagged.set_start_time(0);
  // Precompute inputs so the loop only runs filter code.
  constexpr int kSteps = 3000;
  std::vector<OdometryIncrement> increments;
  std::vector<RangeBearingMeasurement> fixes;
  increments.reserve(kSteps);
  fixes.reserve(kSteps);
  for (int k = 0; k < kSteps; ++k) {
    increments.push_back(sim.step(0.04, 0.01));
    fixes.push_back(sim.measure());
  }
  const long before = g_allocations.load();
  for (int k = 0; k < kSteps; ++k) {
    ekf.predict(increments[k]);
    const std::int64_t stamp = (k + 1) * kPeriod;
    lagged.add_increment(stamp, increments[k]);
    if (k % 6 == 5) {
      ekf.update(fixes[k]);
      // Fixes arrive 0.5 s late, stamped between frames: split + replay on every one.
      if (k > 20) lagged.add_measurement(stamp - 15 * kPeriod - kPeriod / 3, fixes[k - 15]);
      // Bad input paths too.
      RangeBearingMeasurement bad = fixes[k];
      bad.range = -1.0;
      lagged.add_measurement(stamp, bad);
      lagged.add_measurement(stamp - 100 * kPeriod * 1000, fixes[k]);
    }
  }
  const long after = g_allocations.load();
  EXPECT_EQ(after - before, 0);
  EXPECT_GT(lagged.measurement_counters().count(Status::kOk), 400u);
}

}  // namespace
}  // namespace furrow::fusion
