// SPDX-License-Identifier: Apache-2.0
#include "fusion/chi_square.hpp"

#include <cmath>
#include <limits>

namespace furrow::fusion {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kEps = 1e-16;
constexpr int kMaxIterations = 100000;

// Series expansion, converges quickly for x < a + 1 (Numerical Recipes 6.2).
double gamma_p_series(double a, double x) {
  double term = 1.0 / a;
  double sum = term;
  for (int n = 1; n < kMaxIterations; ++n) {
    term *= x / (a + n);
    sum += term;
    if (std::fabs(term) < std::fabs(sum) * kEps) break;
  }
  return sum * std::exp(-x + a * std::log(x) - std::lgamma(a));
}

// Continued fraction for Q(a, x) = 1 - P(a, x), modified Lentz, for x >= a + 1.
double gamma_q_continued_fraction(double a, double x) {
  constexpr double kTiny = 1e-300;
  double b = x + 1.0 - a;
  double c = 1.0 / kTiny;
  double d = 1.0 / b;
  double h = d;
  for (int i = 1; i < kMaxIterations; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = b + an / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::fabs(delta - 1.0) < kEps) break;
  }
  return std::exp(-x + a * std::log(x) - std::lgamma(a)) * h;
}

double chi_square_pdf(double x, int dof) {
  if (x <= 0.0) return 0.0;
  const double k = 0.5 * dof;
  return std::exp((k - 1.0) * std::log(x) - 0.5 * x - k * std::log(2.0) - std::lgamma(k));
}

}  // namespace

double regularized_gamma_p(double a, double x) {
  if (!(a > 0.0) || !(x >= 0.0)) return kNaN;
  if (x == 0.0) return 0.0;
  if (std::isinf(x)) return 1.0;
  if (x < a + 1.0) return gamma_p_series(a, x);
  return 1.0 - gamma_q_continued_fraction(a, x);
}

double chi_square_cdf(double x, int dof) {
  if (dof < 1 || std::isnan(x)) return kNaN;
  if (x <= 0.0) return 0.0;
  return regularized_gamma_p(0.5 * dof, 0.5 * x);
}

double chi_square_quantile(double probability, int dof) {
  if (dof < 1 || !(probability >= 0.0 && probability <= 1.0)) return kNaN;
  if (probability == 0.0) return 0.0;
  if (probability == 1.0) return std::numeric_limits<double>::infinity();
  if (dof == 2) return -2.0 * std::log1p(-probability);

  // Start from the better of two approximations: Wilson-Hilferty (body of the distribution) and
  // the small-x series P(a, x) ~ x^a / Gamma(a + 1) (lower tail); then bracket
  // [lo, hi] with cdf(lo) <= p <= cdf(hi) so the iteration below cannot leave it.
  const double k = dof;
  const double a = 0.5 * k;
  // z: logistic approximation of the standard normal quantile, enough for a start.
  const double z = std::log(probability / (1.0 - probability)) / 1.702;
  const double c = 2.0 / (9.0 * k);
  double x = k * std::pow(std::fmax(1.0 - c + z * std::sqrt(c), 1e-3), 3.0);
  const double x_tail = 2.0 * std::exp((std::log(probability) + std::lgamma(a + 1.0)) / a);
  if (std::fabs(chi_square_cdf(x_tail, dof) - probability) <
      std::fabs(chi_square_cdf(x, dof) - probability)) {
    x = x_tail;
  }
  double lo = 0.0;
  double hi = std::fmax(x, 1e-300);
  while (chi_square_cdf(hi, dof) < probability) {
    lo = hi;
    hi *= 2.0;
    if (std::isinf(hi)) return hi;
  }
  if (!(x > lo && x < hi)) x = 0.5 * (lo + hi);

  for (int i = 0; i < 200; ++i) {
    const double f = chi_square_cdf(x, dof) - probability;
    if (f == 0.0) return x;
    if (f < 0.0) {
      lo = x;
    } else {
      hi = x;
    }
    const double pdf = chi_square_pdf(x, dof);
    double next = (pdf > 0.0) ? x - f / pdf : 0.5 * (lo + hi);
    // Newton step outside the bracket (or not a number): bisect instead.
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    // Relative tolerances: quantiles for small p and dof 1 are far below 1.
    if (std::fabs(next - x) <= 1e-13 * x) return next;
    x = next;
    if (hi - lo <= 1e-15 * hi) return x;
  }
  return x;
}

}  // namespace furrow::fusion
