# SPDX-License-Identifier: Apache-2.0
# python.node: nodes written in Python (docs/python.md). The plugin links libpython (Debian
# python3-dev) and starts the interpreter when the process has none (the `furrow` CLI); in a
# Python process (a notebook) it uses that one. Everything else is in the `furrow` module
# (python/), which it imports.
if(NOT FURROW_HAVE_PYTHON)
  message(STATUS "plugin python: skipped (no pybind11 / python3-dev, or FURROW_BUILD_PYTHON=OFF)")
  return()
endif()
furrow_add_plugin(python SOURCES
  python_node_type.cpp
  plugin.cpp
  LIBS Python::Python ${CMAKE_DL_LIBS})
target_include_directories(furrow_python_nodes PRIVATE ${PROJECT_SOURCE_DIR}/python/src)
