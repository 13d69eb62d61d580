# SPDX-License-Identifier: Apache-2.0
# util: small general-purpose nodes (test sources, pass-through, CSV sink). Used by the framework
# tests, the benchmark and the getting-started graph.
furrow_add_plugin(util SOURCES
  counter.cpp
  pass.cpp
  scale.cpp
  mux.cpp
  sleep.cpp
  csv_sink.cpp
  plugin.cpp)
