// SPDX-License-Identifier: Apache-2.0
#pragma once
// What the `furrow` Python module hands the python.node plugin (plugins/python), through the
// capsule `furrow._furrow._node_api`. Both sides are built from this tree with the same compiler
// (the loader's compiler_id check covers the plugin; `abi` covers the module), so C++ types may
// cross. The plugin never links pybind11: it starts the interpreter if the process has none, and
// calls the module for everything else.
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "furrow/node.hpp"
#include "furrow/version.hpp"

namespace furrow::pymod {

inline constexpr const char* kNodeApiCapsule = "furrow._furrow._node_api";

struct NodeApi {
  unsigned abi_major = FURROW_PLUGIN_ABI_MAJOR;
  const char* compiler_id = FURROW_COMPILER_ID;
  // NodeTypeInfo::specialize of python.node: loads the class named by `module` and `class`,
  // reads its declarations and returns the node's full type. Takes the GIL itself. Throws
  // std::runtime_error with the Python traceback on failure.
  std::shared_ptr<const NodeTypeInfo> (*specialize)(const std::map<std::string, ParamValue>& values,
                                                    const std::filesystem::path& graph_dir) = nullptr;
};

}  // namespace furrow::pymod
