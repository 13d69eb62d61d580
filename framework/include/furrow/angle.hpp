// SPDX-License-Identifier: Apache-2.0
#pragma once
// Angle helpers shared by the framework and the plugins. Header-only and free of framework types,
// so the plain-C++ libraries (eval, the plugins' *_core libraries) use it through the
// `furrow_headers` target without linking libfurrow.
#include <cmath>

namespace furrow {

// Wraps an angle (rad) to (-pi, pi]: -pi maps to +pi, odd multiples of pi map to +pi.
// Non-finite input (NaN, +-inf) is returned unchanged: it is never turned into a valid-looking
// angle. A caller that wants a fallback for non-finite input tests std::isfinite itself.
inline double wrap_angle(double a) {
  constexpr double kPi = 3.14159265358979323846;
  if (!std::isfinite(a)) return a;
  double w = std::remainder(a, 2.0 * kPi);  // [-pi, pi]
  if (w <= -kPi) w += 2.0 * kPi;
  return w;
}

}  // namespace furrow
