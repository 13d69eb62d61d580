// SPDX-License-Identifier: Apache-2.0
#pragma once
// `furrow freeze`: writes a validated graph back out as a standalone YAML file for deployment.
//
// Freezing pins what a graph means at the moment it was chosen (after an A/B experiment, say):
// every ${var} substituted, every --set folded into the node's params, and every parameter
// written out explicitly, defaults included, so that a later plugin release that changes a
// default cannot silently change the deployed behaviour. A header comment records where the graph
// came from (file, --var/--set, furrow version, the plugin file of every node type). Relative
// path parameters that resolved against the source graph's folder are made absolute, so the
// frozen file may live anywhere (e.g. /etc/furrow/graphs/). Running the frozen graph gives the
// same packets as running the source graph with the same options (tests/framework/test_freeze).
#include <string>

#include "furrow/graph.hpp"

namespace furrow::cli {

struct FreezeInfo {
  std::string source;                     // the graph file as given on the command line
  std::vector<std::string> command_line;  // the options used (--var/--set), for the header
};

// The frozen YAML text of `graph`.
std::string freeze_graph(const ValidatedGraph& graph, const FreezeInfo& info);

}  // namespace furrow::cli
