// SPDX-License-Identifier: Apache-2.0
#pragma once
// Running an experiment's cells as `furrow run` subprocesses, and the per-cell records they leave
// (DIR/runs/<variant>/<dataset>/<repeat>/cell.json is the done marker, next to eval.json and the
// run log). Thread safety: run_cells() starts its own worker threads; the other functions are
// reentrant.
#include <filesystem>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "furrow/ab/experiment.hpp"

namespace furrow::ab {

// One row of a cell's `furrow run --stats` table.
struct NodeTiming {
  std::string id;
  std::string type;
  double calls = 0;
  double p50_us = 0;
  double p99_us = 0;
};

struct CellRecord {
  Cell cell;
  std::string variant;
  std::string dataset;
  std::string status = "missing";  // "ok", "failed", or "missing" (not run / other shard)
  int exit_code = 0;
  double wall_s = 0;
  std::string message;   // why it failed
  std::string log_tail;  // last lines of the run log of a failed cell
  std::map<std::string, double> metrics;
  std::vector<NodeTiming> timing;
  std::vector<std::string> plots;  // PNG paths relative to `dir`
  std::filesystem::path dir;       // the cell folder (absolute)
  bool reused = false;             // found done, not rerun

  bool ok() const { return status == "ok"; }
};

struct RunSettings {
  std::filesystem::path out;
  std::filesystem::path furrow;  // the furrow binary
  int jobs = 1;
  int shard_k = 1;  // 1-based
  int shard_n = 1;
  bool plots = true;
  bool progress = true;
};

// The cells of shard K/N: index % N == K - 1.
std::vector<Cell> shard_cells(const std::vector<Cell>& cells, int k, int n);

// The folder of a cell under `out`.
std::filesystem::path cell_dir(const std::filesystem::path& out, const Experiment& e,
                               const Cell& c);
// The dataset folder a cell reads (a simulated one lives in out/datasets/<name>, or
// out/datasets/<name>_s<seed> when simulated per repeat).
std::filesystem::path dataset_dir(const std::filesystem::path& out, const Dataset& d, int repeat);

// Simulates missing datasets, then runs every cell not yet done, at most `jobs` at a time.
// Returns one record per given cell, in the given order. Never throws for a failing cell.
std::vector<CellRecord> run_cells(const Experiment& e, const std::vector<Cell>& cells,
                                  const RunSettings& settings, std::ostream& err);

// Parses the table `furrow run --stats` prints (see furrow::format_stats).
std::vector<NodeTiming> parse_stats_table(const std::string& log);

// A cell record as JSON (non-finite numbers as null), and back (throws std::runtime_error on a
// malformed document).
std::string record_to_json(const CellRecord& r, const std::filesystem::path& relative_to);
CellRecord record_from_json_text(const std::string& json, const std::filesystem::path& base_dir);

}  // namespace furrow::ab
