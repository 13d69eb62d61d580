# Actuation (plugins/actuation): frame encoder/decoder and the fail-safe rule as plain code, the
# node through the harness (replay stamps exactly; live sender thread against a pseudo-terminal),
# and the node in real live graphs run by furrow::run_graph (error elsewhere, stop flag). The
# frame-decoder fuzzer is at the end of tests/CMakeLists.txt (FURROW_FUZZ).
furrow_add_test(test_actuation
  SOURCES
    test_frame.cpp
    test_supervisor.cpp
    test_sink_node.cpp
    test_sink_graph.cpp
  LIBS furrow_actuation_nodes furrow_actuation_core furrow_serial Threads::Threads util)
# test_nodes.hpp (t.source, t.fail) from the framework tests.
target_include_directories(test_actuation PRIVATE ${PROJECT_SOURCE_DIR}/tests/framework)
