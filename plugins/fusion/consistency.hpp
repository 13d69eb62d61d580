// SPDX-License-Identifier: Apache-2.0
#pragma once
// Running NIS consistency monitor.
//
// For a consistent filter the normalized innovation squared (eq. 6.10) of a dof-dimensional
// measurement is chi-square(dof) distributed, so the mean of n independent values is
// chi-square(n * dof) / n. The monitor keeps the last `window` values in a preallocated ring and
// compares their mean with the two-sided `band_probability` interval of that distribution:
//   lower = chi2_quantile((1 - p) / 2, n dof) / n,  upper = chi2_quantile((1 + p) / 2, n dof) / n
// Mean above the band: the filter is overconfident (P or R too small, or unmodelled outliers);
// below: pessimistic. The band is computed once for a full window; until the window is full the
// verdict is kInsufficientData.
// Not synchronized; no allocation after construction.
#include <vector>

namespace furrow::fusion {

enum class NisVerdict { kInsufficientData, kConsistent, kTooLow, kTooHigh };

struct NisConsistency {
  double mean = 0.0;   // mean NIS over the samples held (0 when none)
  double lower = 0.0;  // band for a full window
  double upper = 0.0;
  int count = 0;  // samples held (<= window)
  int window = 0;
  int dof = 0;
  NisVerdict verdict = NisVerdict::kInsufficientData;
};

class NisMonitor {
 public:
  // Precondition: window >= 1, dof >= 1, 0 < band_probability < 1.
  NisMonitor(int window, int dof, double band_probability = 0.95);

  // Non-finite or negative values are ignored (they are not NIS values).
  void add(double nis);
  NisConsistency consistency() const;
  void clear();

  // Band of the mean of `samples` chi-square(dof) values: {lower, upper}.
  static void band(int samples, int dof, double probability, double* lower, double* upper);

 private:
  std::vector<double> values_;
  int window_;
  int dof_;
  int head_ = 0;  // next slot to write
  int count_ = 0;
  double sum_ = 0.0;
  int adds_since_resum_ = 0;
  double lower_ = 0.0;
  double upper_ = 0.0;
};

}  // namespace furrow::fusion
