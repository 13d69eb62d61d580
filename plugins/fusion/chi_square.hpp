// SPDX-License-Identifier: Apache-2.0
#pragma once
// Chi-square distribution: CDF and quantile (inverse CDF) for any number of degrees of freedom.
// Used by the validation gate (thesis 6.0.4, eq. 6.10) and by the NIS consistency band.
// Self-contained (no Boost): dof 2 has the closed form -2 ln(1 - p); other dof invert the
// regularized lower incomplete gamma function numerically (safeguarded Newton on a bracket).
// All functions are pure and thread-safe.

namespace furrow::fusion {

// Regularized lower incomplete gamma P(a, x) = gamma(a, x) / Gamma(a).
// Precondition: a > 0, x >= 0. Returns NaN otherwise.
double regularized_gamma_p(double a, double x);

// P(X <= x) for X ~ chi-square(dof). Returns NaN for dof < 1 or NaN x; 0 for x <= 0.
double chi_square_cdf(double x, int dof);

// The x with chi_square_cdf(x, dof) == probability, to about 1e-12 relative.
// probability == 0 gives 0, probability == 1 gives +inf; NaN for probability outside [0, 1] or
// dof < 1.
double chi_square_quantile(double probability, int dof);

}  // namespace furrow::fusion
