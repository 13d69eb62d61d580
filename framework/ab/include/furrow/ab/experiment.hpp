// SPDX-License-Identifier: Apache-2.0
#pragma once
// A/B experiments: the experiment file (variants x datasets x repeats, metrics) parsed into an
// immutable Experiment, and its stable list of cells. The format is in docs/experiments.md.
//
// Thread safety: all functions are reentrant; none keeps global state.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "furrow/eval/report.hpp"

namespace furrow::ab {

// A bad experiment file. what() lists every problem found, one per line, each
// "file:line:column: error: message".
class ExperimentError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One graph configuration: `furrow run graph --set ... --var ...`.
struct Variant {
  std::string name;               // unique, safe as a folder name
  std::filesystem::path graph;    // absolute (resolved against the experiment file's folder)
  std::vector<std::string> sets;  // "node.param=value", may contain {repeat} {dataset} {variant}
  std::map<std::string, std::string> vars;
  // The file under ${out} that is evaluated (a graph may write several estimates, e.g. the
  // fused, the odometry-only and the stereo-only trajectory).
  std::string trajectory = "trajectory.tum";
  int line = 0;  // where it was declared (1-based)
};

// One input dataset: an existing folder, or a scenario simulated once per seed by `furrow sim`
// into <out>/datasets/<name>/.
struct Dataset {
  std::string name;
  std::filesystem::path folder;    // absolute; empty when simulated
  std::filesystem::path scenario;  // absolute; empty for folders
  std::int64_t seed = 1;
  // Simulated once per repeat with seed + repeat, so that repeats are independent runs (a replay
  // of one recording is deterministic and has no run-to-run spread).
  bool seed_per_repeat = false;
  std::map<std::string, std::string> vars;  // extra --var passed with this dataset
  std::vector<std::string> sets;            // extra --set, after the variant's (e.g. image size)
  int line = 0;
  bool simulated() const { return !scenario.empty(); }
  std::int64_t seed_for(int repeat) const { return seed_per_repeat ? seed + repeat : seed; }
};

// A metric reported per cell, taken from furrow::eval::EvalResult.
struct MetricDef {
  std::string name;   // e.g. "ate_rmse_m"
  std::string label;  // e.g. "ATE RMSE (SE(2)-aligned)"
  std::string unit;   // e.g. "m"
  bool lower_is_better = true;
  std::function<double(const eval::EvalResult&)> get;
};

// Every metric an experiment may name, in documentation order.
const std::vector<MetricDef>& metric_catalog();
const MetricDef* find_metric(const std::string& name);

struct Experiment {
  std::filesystem::path file;
  std::string name;
  std::string description;
  std::string reference;  // free text shown in the report (e.g. the thesis's numbers)
  std::vector<Variant> variants;
  std::vector<Dataset> datasets;
  int repeats = 1;
  std::vector<std::string> metrics;             // names in metric_catalog()
  std::pair<std::string, std::string> compare;  // paired comparison (variant names), may be empty
  eval::EvalOptions eval;
  int jobs = 0;          // default --jobs (0: number of cores)
  int threads = 1;       // `furrow run --threads` of every cell
  double timeout_s = 0;  // per cell, 0 = none
  bool plots = true;
  std::vector<std::string> plugin_path;  // `furrow run --plugin-path` (absolute)
};

// Parses and checks an experiment file. Relative paths are taken from the file's folder. Graphs,
// scenarios and dataset folders need not exist yet (missing_inputs() lists them). Throws
// ExperimentError naming file:line:column of every problem.
Experiment parse_experiment_file(const std::filesystem::path& file);
Experiment parse_experiment_string(const std::string& yaml, const std::filesystem::path& name);

// Inputs named by the experiment that do not exist (graphs, scenarios, dataset folders).
std::vector<std::string> missing_inputs(const Experiment& e);

// One run: variant x dataset x repeat. Cells are ordered variant-major, then dataset, then
// repeat; index = (v * D + d) * R + r. The order is stable: sharding depends on it.
struct Cell {
  int index = 0;
  int variant = 0;
  int dataset = 0;
  int repeat = 0;
};
std::vector<Cell> make_cells(const Experiment& e);

// Replaces {repeat}, {variant} and {dataset} in a --set / --var value.
std::string expand_placeholders(const std::string& text, const Cell& cell, const Experiment& e);

// A fingerprint of what defines the cells and their meaning (variants with their settings,
// datasets, repeats, metrics, eval options): shards of one experiment have equal fingerprints.
std::string fingerprint(const Experiment& e);

}  // namespace furrow::ab
