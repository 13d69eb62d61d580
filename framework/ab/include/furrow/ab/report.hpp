// SPDX-License-Identifier: Apache-2.0
#pragma once
// The experiment report: results.csv, results.json and a self-contained report.html (tables per
// metric with mean and spread over repeats, best variant marked, paired comparison, per-node
// timing, failed cells with their log tail, eval plots per dataset as PNG files next to it).
// Thread safety: reentrant.
#include <filesystem>
#include <string>
#include <vector>

#include "furrow/ab/experiment.hpp"
#include "furrow/ab/runner.hpp"

namespace furrow::ab {

// Mean and spread of one metric of one variant on one dataset, over its ok repeats.
struct Summary {
  int n = 0;
  double mean = 0;
  double std = 0;  // sample standard deviation (n - 1); 0 for n < 2
  double min = 0;
  double max = 0;
};
Summary summarize(const std::vector<double>& values);

// What the report knows about the experiment (also read back from results.json by merge).
struct ReportInput {
  Experiment experiment;
  std::string fingerprint;
  std::vector<CellRecord> records;  // one per cell of the whole experiment, by index
  std::string command;              // how it was made, shown in the report
  int shard_k = 1, shard_n = 1;     // 1/1 for a whole or merged experiment
};

// Writes results.csv, results.json, report.html and plots/<dataset>/<variant>/*.png into `out`.
// Throws std::runtime_error on I/O errors.
void write_report(const ReportInput& in, const std::filesystem::path& out);

// The CSV alone (one row per cell that ran: ok or failed, by index; metrics in %.10g).
std::string results_csv(const ReportInput& in);

// Reads DIR/results.json back (for `furrow ab merge`). Throws std::runtime_error naming the file.
ReportInput read_results_json(const std::filesystem::path& dir);

}  // namespace furrow::ab
