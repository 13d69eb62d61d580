// SPDX-License-Identifier: Apache-2.0
#include "io/import/time_offset.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace furrow::importer {

namespace {

struct Increment {
  std::int64_t t0, t1;
  double d_track;
};

// RMS of (track increment - sense * ground-truth increment at t + offset) over the increments the
// shifted ground truth covers; count in `n`.
double rms_at(const std::vector<Increment>& inc, const std::vector<BodyPose>& gt, double offset_s,
              double sense, std::size_t* n) {
  const auto off = static_cast<std::int64_t>(std::llround(offset_s * 1e9));
  double sum = 0.0;
  std::size_t k = 0;
  for (const Increment& e : inc) {
    const auto a = interpolate(gt, e.t0 + off);
    const auto b = interpolate(gt, e.t1 + off);
    if (!a || !b) continue;
    const double d = wrap_pi(e.d_track - sense * wrap_pi(b->theta - a->theta));
    sum += d * d;
    ++k;
  }
  *n = k;
  return k > 0 ? std::sqrt(sum / static_cast<double>(k)) : std::numeric_limits<double>::infinity();
}

}  // namespace

OffsetEstimate estimate_time_offset(const HeadingTrack& track, const std::vector<BodyPose>& gt,
                                    double max_offset_s, double interval_s) {
  std::vector<Increment> inc;
  const auto step_ns = static_cast<std::int64_t>(std::llround(interval_s * 1e9));
  std::size_t j = 0;
  for (std::size_t i = 0; i < track.t_ns.size(); ++i) {
    j = std::max(j, i + 1);
    while (j < track.t_ns.size() && track.t_ns[j] - track.t_ns[i] < step_ns) ++j;
    if (j >= track.t_ns.size()) break;
    if (track.t_ns[j] - track.t_ns[i] > step_ns + step_ns / 2) continue;  // a gap
    inc.push_back({track.t_ns[i], track.t_ns[j], wrap_pi(track.theta[j] - track.theta[i])});
  }
  // Enough overlap required at the chosen offset: half of the increments, at least 10.
  const std::size_t need = std::max<std::size_t>(10, inc.size() / 2);
  auto search = [&](double sense, double lo, double hi, double step, double* best_off,
                    double* best_rms) {
    for (double o = lo; o <= hi + 1e-12; o += step) {
      std::size_t n = 0;
      const double r = rms_at(inc, gt, o, sense, &n);
      if (n >= need && r < *best_rms) {
        *best_rms = r;
        *best_off = o;
      }
    }
  };
  OffsetEstimate out;
  double best[2] = {0, 0}, rms[2] = {std::numeric_limits<double>::infinity(),
                                     std::numeric_limits<double>::infinity()};
  for (int s = 0; s < 2; ++s) {
    const double sense = s == 0 ? 1.0 : -1.0;
    search(sense, -max_offset_s, max_offset_s, 0.01, &best[s], &rms[s]);
    if (std::isfinite(rms[s])) {
      const double c = best[s];
      search(sense, std::max(-max_offset_s, c - 0.015), std::min(max_offset_s, c + 0.015), 0.0005,
             &best[s], &rms[s]);
    }
  }
  if (!std::isfinite(rms[0]) && !std::isfinite(rms[1])) {
    throw ImportError("time offset: the image heading and the ground truth overlap too little (" +
                      std::to_string(inc.size()) + " increments of " + std::to_string(interval_s) +
                      " s; need 10 covered by the ground truth at some offset within +-" +
                      std::to_string(max_offset_s) + " s)");
  }
  out.offset_s = best[0];
  out.rms_rad = rms[0];
  out.rms_opposite_rad = rms[1];
  out.opposite_sense = rms[1] < 0.5 * rms[0];
  if (out.opposite_sense) {
    out.offset_s = best[1];
  }
  std::size_t n = 0;
  out.rms_at_zero = rms_at(inc, gt, 0.0, out.opposite_sense ? -1.0 : 1.0, &n);
  rms_at(inc, gt, out.offset_s, out.opposite_sense ? -1.0 : 1.0, &out.increments);
  return out;
}

}  // namespace furrow::importer
