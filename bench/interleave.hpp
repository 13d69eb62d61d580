// SPDX-License-Identifier: Apache-2.0
// Side-by-side timing for a shared, noisy machine.
//
// Google Benchmark runs all repetitions of one benchmark before the next, so when another
// engineer's compile starts halfway, one side of a comparison gets the quiet minutes and the
// other the busy ones, and the ratio of medians says more about the load than about the code.
// Here the sides take turns: round r runs side 0, side 1, ... once each (the order alternates
// between rounds, so neither side always follows the same one), and the ratio is computed per
// round, from runs a few milliseconds apart. Reported: the median and the min-max spread of each
// side and of each ratio.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <string>
#include <time.h>
#include <vector>

namespace furrow::bench {

struct Side {
  std::string name;
  std::function<void()> run;  // one timed run
  double scale = 1.0;         // the figure printed: seconds of one run * scale (e.g. ns per hop)
};

struct Spread {
  double median = 0, min = 0, max = 0;
};

inline Spread spread_of(std::vector<double> v) {
  Spread s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  s.median = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  s.min = v.front();
  s.max = v.back();
  return s;
}

// `--rounds=N` from argv (removed from it); `fallback` if absent.
inline int take_rounds_flag(int& argc, char** argv, int fallback) {
  int rounds = fallback;
  int out = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--rounds=", 9) == 0) {
      rounds = std::max(1, std::atoi(argv[i] + 9));
    } else {
      argv[out++] = argv[i];
    }
  }
  argc = out;
  return rounds;
}

struct Comparison {
  std::vector<Spread> sides, sides_cpu;
  std::vector<Spread> ratios, ratios_cpu;  // side k / side ref, per round (wall; process CPU)
};

// CPU time of every thread of this process: on a machine whose cores other work takes, wall time
// also counts the time the scheduler gave to others, CPU time does not (it does count what worker
// threads burn while they spin for work).
inline double process_cpu_s() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Runs every side `warmup` times, then `rounds` interleaved rounds; prints one line per side and
// the ratio of every side to `ref` (`unit` names the printed figure).
inline Comparison interleave(const std::string& title, const std::vector<Side>& sides,
                             std::size_t ref, int rounds, const char* unit, int warmup = 1) {
  using Clock = std::chrono::steady_clock;
  for (int w = 0; w < warmup; ++w) {
    for (const Side& s : sides) s.run();
  }
  std::vector<std::vector<double>> t(sides.size()), cpu(sides.size());
  for (int r = 0; r < rounds; ++r) {
    for (std::size_t i = 0; i < sides.size(); ++i) {
      const std::size_t k = r % 2 ? sides.size() - 1 - i : i;
      const double c0 = process_cpu_s();
      const auto t0 = Clock::now();
      sides[k].run();
      t[k].push_back(std::chrono::duration<double>(Clock::now() - t0).count() * sides[k].scale);
      cpu[k].push_back((process_cpu_s() - c0) * sides[k].scale);
    }
  }
  Comparison c;
  std::printf("\n%s: %d interleaved rounds, median [min - max]\n", title.c_str(), rounds);
  for (std::size_t k = 0; k < sides.size(); ++k) {
    c.sides.push_back(spread_of(t[k]));
    c.sides_cpu.push_back(spread_of(cpu[k]));
    const Spread& s = c.sides.back();
    const Spread& u = c.sides_cpu.back();
    std::printf("  %-22s wall %9.1f %s [%.1f - %.1f]   CPU %9.1f [%.1f - %.1f]\n",
                sides[k].name.c_str(), s.median, unit, s.min, s.max, u.median, u.min, u.max);
  }
  for (std::size_t k = 0; k < sides.size(); ++k) {
    std::vector<double> ratio, ratio_cpu;
    for (int r = 0; r < rounds; ++r) {
      ratio.push_back(t[k][r] / t[ref][r]);
      ratio_cpu.push_back(cpu[k][r] / cpu[ref][r]);
    }
    c.ratios.push_back(spread_of(ratio));
    c.ratios_cpu.push_back(spread_of(ratio_cpu));
    if (k == ref) continue;
    const Spread& s = c.ratios.back();
    const Spread& u = c.ratios_cpu.back();
    std::printf("  ratio %s / %s: wall %.2f [%.2f - %.2f], CPU %.2f [%.2f - %.2f]\n",
                sides[k].name.c_str(), sides[ref].name.c_str(), s.median, s.min, s.max, u.median,
                u.min, u.max);
  }
  std::fflush(stdout);
  return c;
}

}  // namespace furrow::bench
