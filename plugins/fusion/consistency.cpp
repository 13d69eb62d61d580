// SPDX-License-Identifier: Apache-2.0
#include "fusion/consistency.hpp"

#include <cassert>
#include <cmath>

#include "fusion/chi_square.hpp"

namespace furrow::fusion {

NisMonitor::NisMonitor(int window, int dof, double band_probability)
    : values_(static_cast<std::size_t>(window > 0 ? window : 1), 0.0), window_(window), dof_(dof) {
  assert(window >= 1 && dof >= 1 && band_probability > 0.0 && band_probability < 1.0);
  band(window_, dof_, band_probability, &lower_, &upper_);
}

void NisMonitor::band(int samples, int dof, double probability, double* lower, double* upper) {
  const int total_dof = samples * dof;
  *lower = chi_square_quantile(0.5 * (1.0 - probability), total_dof) / samples;
  *upper = chi_square_quantile(0.5 * (1.0 + probability), total_dof) / samples;
}

void NisMonitor::add(double nis) {
  if (!std::isfinite(nis) || nis < 0.0) return;
  if (count_ == window_) {
    sum_ -= values_[head_];
  } else {
    ++count_;
  }
  values_[head_] = nis;
  sum_ += nis;
  head_ = (head_ + 1) % window_;
  // The running sum drifts by rounding; recompute it exactly once per window.
  if (++adds_since_resum_ >= window_) {
    adds_since_resum_ = 0;
    sum_ = 0.0;
    for (int i = 0; i < count_; ++i) sum_ += values_[i];
  }
}

NisConsistency NisMonitor::consistency() const {
  NisConsistency c;
  c.count = count_;
  c.window = window_;
  c.dof = dof_;
  c.lower = lower_;
  c.upper = upper_;
  c.mean = count_ > 0 ? sum_ / count_ : 0.0;
  if (count_ < window_) {
    c.verdict = NisVerdict::kInsufficientData;
  } else if (c.mean > upper_) {
    c.verdict = NisVerdict::kTooHigh;
  } else if (c.mean < lower_) {
    c.verdict = NisVerdict::kTooLow;
  } else {
    c.verdict = NisVerdict::kConsistent;
  }
  return c;
}

void NisMonitor::clear() {
  head_ = 0;
  count_ = 0;
  sum_ = 0.0;
  adds_since_resum_ = 0;
}

}  // namespace furrow::fusion
