// SPDX-License-Identifier: Apache-2.0
#pragma once
// Small helpers shared by the `furrow` verbs.
#include <string>
#include <vector>

#include "furrow/node.hpp"
#include "furrow/registry.hpp"

namespace furrow::cli {

// `furrow nodes` and `furrow nodes TYPE`.
std::string describe_types(const NodeRegistry& registry);
std::string describe_type(const RegisteredType& type);
// A YAML node entry using every parameter's default.
std::string example_yaml(const ContractInfo& contract);
// The parameter table of a contract in Markdown (the generated tables in docs/, `furrow nodes
// --markdown TYPE`).
std::string markdown_params(const ContractInfo& contract);

}  // namespace furrow::cli
