// SPDX-License-Identifier: Apache-2.0
#include "sim_cli.hpp"

#include <chrono>
#include <cstdlib>

#include "scenario.hpp"

namespace furrow::sim {

namespace {
constexpr const char* kHelp =
    R"(usage: furrow sim SCENARIO.yaml --out DIR [--seed N] [--force] [--quiet]

Simulates a scenario (vehicle model + synthetic cameras + stereo station) into a dataset folder
(docs/dataset.md). Same scenario and seed => bit-identical files. The dataset is written to
DIR.partial and renamed to DIR at the end; on any error nothing is left behind.

options:
  --out DIR     dataset folder to create (required)
  --seed N      override the scenario's seed
  --force       replace DIR if it exists
  --quiet       no progress bar
Scenario format: docs/simulator.md, examples in scenarios/.
Exit status: 0 done, 1 the simulation failed, 2 bad usage or an invalid scenario.
)";
}  // namespace

int run_sim_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  std::string scenario_path, out_dir;
  std::optional<std::uint64_t> seed;
  GenerateOptions opt;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string& v) {
      if (i + 1 >= args.size()) return false;
      v = args[++i];
      return true;
    };
    if (a == "--help" || a == "-h") {
      out << kHelp;
      return 0;
    } else if (a == "--out" || a == "-o") {
      if (!value(out_dir)) {
        err << "furrow sim: --out needs a folder\n";
        return 2;
      }
    } else if (a == "--seed") {
      std::string v;
      char* end = nullptr;
      if (!value(v) || v.empty() || (std::strtoull(v.c_str(), &end, 10), *end != '\0') ||
          v[0] == '-') {
        err << "furrow sim: --seed needs a non-negative integer\n";
        return 2;
      }
      seed = std::strtoull(v.c_str(), nullptr, 10);
    } else if (a == "--force") {
      opt.force = true;
    } else if (a == "--quiet" || a == "-q") {
      opt.progress = false;
    } else if (!a.empty() && a[0] == '-') {
      err << "furrow sim: unknown option '" << a << "' (see furrow sim --help)\n";
      return 2;
    } else if (scenario_path.empty()) {
      scenario_path = a;
    } else {
      err << "furrow sim: one scenario at a time (got '" << scenario_path << "' and '" << a
          << "')\n";
      return 2;
    }
  }
  if (scenario_path.empty() || out_dir.empty()) {
    err << "furrow sim: need SCENARIO.yaml and --out DIR (see furrow sim --help)\n";
    return 2;
  }
  ScenarioLoad load = load_scenario(scenario_path);
  if (!load.ok()) {
    for (const auto& e : load.errors) err << e << "\n";
    err << "furrow sim: invalid scenario, nothing written\n";
    return 2;
  }
  Scenario sc = std::move(*load.scenario);
  if (seed) sc.seed = *seed;
  const auto t0 = std::chrono::steady_clock::now();
  GenerateResult res;
  const Status st = generate_dataset(sc, out_dir, opt, err, &res);
  if (!st) {
    err << "furrow sim: " << st.message() << "\nfurrow sim: nothing written\n";
    return 1;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out << "wrote " << out_dir << ": " << res.simulated_s << " s simulated, " << res.frames_down
      << " down, " << res.frames_front << " front, " << res.pairs << " stereo pairs, " << res.poses
      << " poses in " << wall << " s\n";
  if (res.range_curve_r_squared > 0) {
    out << "station range calibration (thesis 5.5, calib/range_curve.yaml): R^2 = "
        << res.range_curve_r_squared << "\n";
  }
  return 0;
}

}  // namespace furrow::sim
