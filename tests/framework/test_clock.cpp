// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>

#include "furrow/clock.hpp"

namespace furrow {
namespace {

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// monotonic_ns() replaced steady_clock-based copies (io.publish / io.subscribe, actuation.sink):
// it must read the same clock, so it lies between two steady_clock readings taken around it.
TEST(MonotonicNs, IsSteadyClockOnThisPlatform) {
  for (int i = 0; i < 100; ++i) {
    const std::int64_t before = steady_ns();
    const std::int64_t now = monotonic_ns();
    const std::int64_t after = steady_ns();
    EXPECT_LE(before, now);
    EXPECT_LE(now, after);
  }
}

TEST(MonotonicNs, NeverGoesBack) {
  std::int64_t prev = monotonic_ns();
  for (int i = 0; i < 1000; ++i) {
    const std::int64_t now = monotonic_ns();
    EXPECT_GE(now, prev);
    prev = now;
  }
}

}  // namespace
}  // namespace furrow
