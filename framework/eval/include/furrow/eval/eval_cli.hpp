// SPDX-License-Identifier: Apache-2.0
#pragma once
// `furrow eval`: the verb's implementation, called by the `furrow` CLI with the arguments after
// "eval". Thread safety: reentrant except that it starts python3 as a child process for --plots.
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

namespace furrow::eval {

// furrow eval --est EST.tum --gt GT.tum [--align none|se2] [--json FILE] [--plots DIR]
//             [--tolerance SECONDS] [--segments 1,2,5,10,20] [--help]
// Prints the text table on `out`; --json FILE writes the JSON report ("-" writes it to `out`
// instead of the table); --plots DIR writes associated.csv, est_aligned.tum and four PNGs.
// Returns 0 on success, 2 on a usage error (message + usage on `err`), 1 on a data error
// (message naming file and line on `err`). When python3 with matplotlib is missing, the metrics
// are still written, a clear warning goes to `err`, and the result is 0.
int run_eval_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

// The usage text of the verb.
std::string eval_usage();

// The plot script, searched in order: $FURROW_SCRIPTS_DIR/plot_eval.py, <exe>/../share/furrow/
// scripts/plot_eval.py (install and build trees), then the source tree. nullopt if none exists.
std::optional<std::filesystem::path> find_plot_script();

// A Python interpreter that imports matplotlib: $FURROW_PYTHON if set, else python3 on PATH,
// else /usr/bin/python3. nullopt if none does. `tried` (optional) receives what was tried.
std::optional<std::string> find_plot_python(std::vector<std::string>* tried = nullptr);

}  // namespace furrow::eval
