// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "furrow/angle.hpp"

namespace furrow {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(WrapAngle, MapsToHalfOpenInterval) {
  EXPECT_DOUBLE_EQ(wrap_angle(0.0), 0.0);
  EXPECT_DOUBLE_EQ(wrap_angle(kPi), kPi);
  EXPECT_DOUBLE_EQ(wrap_angle(-kPi), kPi);  // -pi is outside (-pi, pi]
  EXPECT_NEAR(wrap_angle(3.0 * kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(-3.0 * kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(-3.0 * kPi / 2.0), kPi / 2.0, 1e-12);
  EXPECT_NEAR(wrap_angle(2.0 * kPi + 0.25), 0.25, 1e-12);
  EXPECT_NEAR(wrap_angle(-2.0 * kPi - 0.25), -0.25, 1e-12);
  for (double a = -50.0; a <= 50.0; a += 0.37) {
    const double w = wrap_angle(a);
    EXPECT_GT(w, -kPi) << a;
    EXPECT_LE(w, kPi) << a;
    EXPECT_NEAR(std::remainder(w - a, 2.0 * kPi), 0.0, 1e-12) << a;
  }
}

TEST(WrapAngle, PassesNonFiniteThrough) {
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(std::isnan(wrap_angle(std::numeric_limits<double>::quiet_NaN())));
  EXPECT_EQ(wrap_angle(inf), inf);
  EXPECT_EQ(wrap_angle(-inf), -inf);
}

}  // namespace
}  // namespace furrow
