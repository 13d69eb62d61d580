// SPDX-License-Identifier: Apache-2.0
// Writes the thesis 3.3.5.2 validation manoeuvre (20 s straight in third gear, right clutch out
// for 5 s, 25 s straight) simulated by the power-tiller model as CSV on stdout:
//   t [s], x [m], y [m], theta [rad], v [m/s forward body velocity u]
// Usage: sim_validation_dump [period_s=0.05] [throttle=0.8]
// scripts/plot_validation_manoeuvre.py plots it.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <exception>
#include <string>

#include "furrow/cli_parse.hpp"
#include "sim/manoeuvre.hpp"
#include "sim/power_tiller_model.hpp"

int main(int argc, char** argv) {
  using namespace furrow::sim;
  double period_s = 0.05;
  ValidationManoeuvreOptions options;
  furrow::cli::App app(
      "sim_validation_dump",
      "The thesis 3.3.5.2 validation manoeuvre simulated by the power-tiller model, as CSV "
      "(t,x,y,theta,v) on stdout; scripts/plot_validation_manoeuvre.py plots it.");
  app.add_option("PERIOD", period_s, "sample period in seconds")->check(furrow::cli::positive());
  app.add_option("THROTTLE", options.throttle, "throttle in [0, 1]")->check(CLI::Range(0.0, 1.0));
  if (const auto done = furrow::cli::parse(app, {argv + 1, argv + argc}, std::cout, std::cerr)) {
    return *done;
  }
  try {
    const Manoeuvre m = thesis_validation_manoeuvre(options);
    const PowerTillerParams params;
    const auto stamps =
        regular_stamps(m.end_ns, static_cast<std::int64_t>(std::llround(period_s * 1e9)));
    const auto states = sample_states(params, State{}, m.segments, stamps);
    std::printf("t,x,y,theta,v\n");
    for (std::size_t i = 0; i < states.size(); ++i) {
      const State& s = states[i];
      std::printf("%.9f,%.9f,%.9f,%.9f,%.9f\n", static_cast<double>(stamps[i]) * 1e-9, s.x, s.y,
                  s.theta, s.u);
    }
    return 0;
  } catch (const std::exception& ex) {
    std::fprintf(stderr, "sim_validation_dump: %s\n", ex.what());
    return 1;
  }
}
