// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "fusion/consistency.hpp"

namespace furrow::fusion {
namespace {

TEST(NisMonitor, BandOfTheMean) {
  double lower = 0.0, upper = 0.0;
  NisMonitor::band(50, 2, 0.95, &lower, &upper);
  EXPECT_NEAR(lower, 74.22192747492478 / 50.0, 1e-9);
  EXPECT_NEAR(upper, 129.5611971858367 / 50.0, 1e-9);
}

TEST(NisMonitor, VerdictFollowsTheSamples) {
  std::mt19937_64 rng(7);
  std::chi_squared_distribution<double> chi2(2.0);
  NisMonitor monitor(50, 2);
  EXPECT_EQ(monitor.consistency().verdict, NisVerdict::kInsufficientData);
  for (int i = 0; i < 49; ++i) monitor.add(chi2(rng));
  EXPECT_EQ(monitor.consistency().verdict, NisVerdict::kInsufficientData);
  EXPECT_EQ(monitor.consistency().count, 49);

  int consistent = 0;
  for (int i = 0; i < 1000; ++i) {
    monitor.add(chi2(rng));
    if (monitor.consistency().verdict == NisVerdict::kConsistent) ++consistent;
  }
  EXPECT_GT(consistent, 850);  // 95 % band, correlated windows

  for (int i = 0; i < 50; ++i) monitor.add(3.0 * chi2(rng));  // overconfident filter
  EXPECT_EQ(monitor.consistency().verdict, NisVerdict::kTooHigh);
  for (int i = 0; i < 50; ++i) monitor.add(0.3 * chi2(rng));  // pessimistic filter
  EXPECT_EQ(monitor.consistency().verdict, NisVerdict::kTooLow);
}

TEST(NisMonitor, MeanIsExactAndIgnoresNonNis) {
  NisMonitor monitor(4, 2);
  monitor.add(1.0);
  monitor.add(std::nan(""));
  monitor.add(-1.0);
  monitor.add(INFINITY);
  monitor.add(3.0);
  EXPECT_EQ(monitor.consistency().count, 2);
  EXPECT_DOUBLE_EQ(monitor.consistency().mean, 2.0);
  for (double v : {4.0, 5.0, 6.0, 7.0}) monitor.add(v);  // window slides past 1 and 3
  EXPECT_DOUBLE_EQ(monitor.consistency().mean, 5.5);
  monitor.clear();
  EXPECT_EQ(monitor.consistency().count, 0);
}

}  // namespace
}  // namespace furrow::fusion
