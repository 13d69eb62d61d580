// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <cmath>

#include "fusion/chi_square.hpp"

namespace furrow::fusion {
namespace {

TEST(ChiSquare, QuantilesMatchTheTable) {
  // Printed chi-square tables (3 decimals).
  EXPECT_NEAR(chi_square_quantile(0.95, 1), 3.841, 5e-4);
  EXPECT_NEAR(chi_square_quantile(0.95, 2), 5.991, 5e-4);
  EXPECT_NEAR(chi_square_quantile(0.95, 3), 7.815, 5e-4);
  EXPECT_NEAR(chi_square_quantile(0.99, 1), 6.635, 5e-4);
  EXPECT_NEAR(chi_square_quantile(0.99, 2), 9.210, 5e-4);
  EXPECT_NEAR(chi_square_quantile(0.99, 3), 11.345, 5e-4);
}

TEST(ChiSquare, QuantilesMatchHighPrecisionValues) {
  // Reference values (R qchisq / scipy.stats.chi2.ppf).
  EXPECT_NEAR(chi_square_quantile(0.95, 1), 3.841458820694124, 1e-10);
  EXPECT_NEAR(chi_square_quantile(0.99, 3), 11.344866730144373, 1e-10);
  EXPECT_NEAR(chi_square_quantile(0.95, 10), 18.307038053275146, 1e-9);
  EXPECT_NEAR(chi_square_quantile(0.025, 100), 74.22192747492478, 1e-7);
  EXPECT_NEAR(chi_square_quantile(0.975, 100), 129.5611971858367, 1e-7);
  EXPECT_NEAR(chi_square_quantile(0.5, 1), 0.454936423119572, 1e-10);
  EXPECT_NEAR(chi_square_quantile(0.05, 3), 0.351846317749272, 1e-10);
}

TEST(ChiSquare, Dof2ClosedForm) {
  for (double p : {1e-9, 0.01, 0.5, 0.95, 0.999999}) {
    EXPECT_DOUBLE_EQ(chi_square_quantile(p, 2), -2.0 * std::log1p(-p));
    EXPECT_NEAR(chi_square_cdf(chi_square_quantile(p, 2), 2), p, 1e-12);
  }
}

TEST(ChiSquare, QuantileInvertsCdfOverWideRange) {
  for (int dof : {1, 2, 3, 4, 5, 7, 10, 30, 100, 400, 600, 3000}) {
    for (double p : {1e-8, 1e-4, 0.025, 0.1, 0.3, 0.5, 0.7, 0.9, 0.975, 0.9999, 1.0 - 1e-9}) {
      const double x = chi_square_quantile(p, dof);
      ASSERT_TRUE(std::isfinite(x)) << "dof " << dof << " p " << p;
      EXPECT_NEAR(chi_square_cdf(x, dof), p, 1e-9 * std::min(p, 1.0 - p) + 1e-14)
          << "dof " << dof << " p " << p;
    }
  }
}

TEST(ChiSquare, RegularizedGammaKnownForms) {
  for (double x : {0.0, 1e-6, 0.3, 1.0, 2.5, 10.0, 40.0}) {
    EXPECT_NEAR(regularized_gamma_p(1.0, x), 1.0 - std::exp(-x), 1e-14);
    EXPECT_NEAR(regularized_gamma_p(0.5, x), std::erf(std::sqrt(x)), 1e-14);
  }
}

TEST(ChiSquare, EdgeAndInvalidInputs) {
  EXPECT_EQ(chi_square_quantile(0.0, 3), 0.0);
  EXPECT_TRUE(std::isinf(chi_square_quantile(1.0, 3)));
  EXPECT_TRUE(std::isnan(chi_square_quantile(-0.1, 2)));
  EXPECT_TRUE(std::isnan(chi_square_quantile(1.1, 2)));
  EXPECT_TRUE(std::isnan(chi_square_quantile(std::nan(""), 2)));
  EXPECT_TRUE(std::isnan(chi_square_quantile(0.5, 0)));
  EXPECT_TRUE(std::isnan(chi_square_cdf(1.0, 0)));
  EXPECT_EQ(chi_square_cdf(-1.0, 2), 0.0);
  EXPECT_TRUE(std::isnan(regularized_gamma_p(-1.0, 1.0)));
}

}  // namespace
}  // namespace furrow::fusion
