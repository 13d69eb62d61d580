// SPDX-License-Identifier: Apache-2.0
#include "sim_cli.hpp"

#include <chrono>
#include <cstdlib>

#include "furrow/cli_parse.hpp"
#include "scenario.hpp"

namespace furrow::sim {

namespace cli = furrow::cli;

int run_sim_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  std::string scenario_path, out_dir;
  std::optional<std::uint64_t> seed;
  GenerateOptions opt;
  cli::App app(
      "furrow sim",
      "usage: furrow sim SCENARIO.yaml --out DIR [--seed N] [--force] [--quiet]\n\n"
      "Simulates a scenario (vehicle model + synthetic cameras + stereo station) into a dataset\n"
      "folder (docs/dataset.md). Same scenario and seed => bit-identical files. The dataset is\n"
      "written to DIR.partial and renamed to DIR at the end; on any error nothing is left behind.");
  app.add_option("SCENARIO", scenario_path, "the scenario file (YAML)")->required();
  app.add_option("-o,--out", out_dir, "dataset folder to create")->type_name("DIR")->required();
  app.add_option_function<std::uint64_t>(
         "--seed", [&seed](std::uint64_t s) { seed = s; }, "override the scenario's seed")
      ->type_name("N")
      ->check(cli::check([](const std::string& v) -> std::string {
        // strtoull would take "-1" as 2^64-1.
        return !v.empty() && v.find_first_not_of("0123456789") == std::string::npos
                   ? ""
                   : "expects a non-negative integer, got '" + v + "'";
      }));
  app.add_flag("--force", opt.force, "replace DIR if it exists");
  bool quiet = false;
  app.add_flag("-q,--quiet", quiet, "no progress bar");
  app.footer(
      "Scenario format: docs/simulator.md, examples in scenarios/.\n"
      "Exit status: 0 done, 1 the simulation failed, 2 bad usage or an invalid scenario.");
  if (const auto done = cli::parse(app, args, out, err, " (one scenario at a time)")) return *done;
  if (quiet) opt.progress = false;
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
