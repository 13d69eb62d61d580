// SPDX-License-Identifier: Apache-2.0
#pragma once
// python.node's implementation inside the module (docs/python.md).
#include <pybind11/pybind11.h>

#include <string>

namespace furrow::pymod {

// Registers furrow.NodeContext and the capsule furrow._furrow._node_api the plugin imports.
void bind_python_node(pybind11::module_& m);

// A Python exception as Python prints it: "Traceback (most recent call last): ...".
std::string format_python_error(pybind11::error_already_set& e);

}  // namespace furrow::pymod
