// SPDX-License-Identifier: Apache-2.0
#pragma once
// `furrow ab`: the verb's implementation, called by the `furrow` CLI with the arguments after
// "ab". Not reentrant with itself on one output folder; it starts worker threads and child
// processes (furrow run, furrow sim, python3 for plots).
#include <ostream>
#include <string>
#include <vector>

namespace furrow::ab {

// furrow ab EXPERIMENT.yaml --out DIR [--jobs N] [--shard K/N] [--dry-run] [--no-plots]
//           [--furrow PATH]
// furrow ab merge DIR1 DIR2 ... --out DIR [--no-plots]
// Returns 0 when every cell succeeded, 1 when a cell failed (or is missing after a merge), 2 on
// a usage error or a bad experiment file (file:line:column on `err`).
int run_ab_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

std::string ab_usage();

}  // namespace furrow::ab
