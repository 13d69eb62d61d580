# SPDX-License-Identifier: Apache-2.0
# An out-of-tree Furrow plugin, built against an installed Furrow:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/path/to/furrow/prefix && cmake --build build
#   FURROW_PLUGIN_PATH=$PWD/build furrow run graph.yaml
cmake_minimum_required(VERSION 3.20)
project(furrow_example_plugin LANGUAGES CXX)
find_package(Furrow 0.1 REQUIRED)
furrow_add_plugin(example_threshold
  SOURCES threshold_node.cpp plugin.cpp
  OUTPUT_DIR ${CMAKE_BINARY_DIR})
