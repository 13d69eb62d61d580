# SPDX-License-Identifier: Apache-2.0
# bench_python_node: a Python node's per-packet overhead against a C++ pass-through (docs/python.md).
if(TARGET furrow_python AND TARGET furrow_pymodule)
  add_executable(bench_python_node ${CMAKE_CURRENT_SOURCE_DIR}/bench_python_node.cpp)
  target_link_libraries(bench_python_node PRIVATE furrow_core benchmark::benchmark furrow_warnings)
  target_compile_definitions(bench_python_node PRIVATE
    FURROW_PLUGIN_DIR="${FURROW_PLUGIN_OUTPUT_DIR}"
    FURROW_PYTHON_DIR="${CMAKE_BINARY_DIR}/python")
  add_dependencies(bench_python_node furrow_python furrow_pymodule)
endif()
