// SPDX-License-Identifier: Apache-2.0
#pragma once
// `furrow sim SCENARIO.yaml --out DIR [--seed N] [--force] [--quiet]`: simulate a scenario into a
// dataset folder (docs/simulator.md "Scenarios and furrow sim", docs/dataset.md).
#include <ostream>
#include <string>
#include <vector>

namespace furrow::sim {

// Returns the process exit status: 0 done, 1 the simulation failed, 2 bad usage or scenario.
int run_sim_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace furrow::sim
