// SPDX-License-Identifier: Apache-2.0
// Subgraphs (docs/graph_yaml.md "Subgraphs"): a node entry `include: FILE` expands the file's
// nodes with the include's id as prefix, wires its `inputs:`/`outputs:`, scopes its variables,
// and reports errors at the file and line they are in, with where it was included. The last test
// validates every ready graph in graphs/ (they are built from graphs/chains/*.yaml).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include "furrow/graph.hpp"
#include "furrow/registry.hpp"
#include "test_data.hpp"

namespace fs = std::filesystem;
using furrow::GraphOptions;

namespace {

// A chain of two util.scale nodes: out = g2 * (g1 * in).
const char* const kChain = R"(name: twice
inputs:
  in: the values (Scalar)
outputs:
  out: s2.out
vars:
  gain: "2"
nodes:
  - id: s1
    type: util.scale
    params: {gain: "${gain}"}
    inputs: {in: inputs.in}
  - id: s2
    type: util.scale
    params: {gain: 3}
    inputs: {in: s1.out}
)";

class GraphInclude : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    registry_ = new furrow::NodeRegistry;
    const fs::path util = fs::path(FURROW_TEST_PLUGIN_DIR) / "libfurrow_util.so";
    ASSERT_TRUE(registry_->load_library(util));
  }
  static void TearDownTestSuite() {
    delete registry_;
    registry_ = nullptr;
  }
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("furrow_include_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "chains");
    write("chains/twice.yaml", kChain);
  }
  void TearDown() override { fs::remove_all(dir_); }

  void write(const std::string& name, const std::string& text) { std::ofstream(dir_ / name) << text; }
  // A top graph: counter -> include -> sink, with `entry` lines added to the include entry.
  std::string top(const std::string& entry = "", const std::string& file = "chains/twice.yaml") {
    return "vars:\n  g: \"5\"\n"
           "nodes:\n"
           "  - id: counter\n"
           "    type: util.counter\n"
           "    params: {count: 3}\n"
           "  - id: a\n"
           "    include: " + file + "\n"
           "    inputs: {in: counter.out}\n" + entry +
           "  - id: sink\n"
           "    type: util.csv_sink\n"
           "    params: {path: out.csv}\n"
           "    inputs: {in: a.out}\n";
  }
  furrow::ValidatedGraph load(const std::string& text, const GraphOptions& o = {}) {
    write("g.yaml", text);
    return furrow::validate_graph(furrow::parse_graph_file(dir_ / "g.yaml", o), *registry_);
  }
  std::vector<furrow::Diagnostic> errors(const std::string& text, const GraphOptions& o = {}) {
    try {
      load(text, o);
    } catch (const furrow::GraphError& e) {
      return e.diagnostics();
    }
    ADD_FAILURE() << "accepted:\n" << text;
    return {};
  }
  static const furrow::ValidatedNode& node(const furrow::ValidatedGraph& g, const std::string& id) {
    const auto it = std::find_if(g.nodes.begin(), g.nodes.end(),
                                 [&](const furrow::ValidatedNode& n) { return n.id == id; });
    if (it == g.nodes.end()) throw std::runtime_error("no node " + id);
    return *it;
  }
  static double gain(const furrow::ValidatedGraph& g, const std::string& id) {
    return std::get<double>(node(g, id).values.at("gain"));
  }
  static std::string dump(const std::vector<furrow::Diagnostic>& d) {
    std::string s;
    for (const auto& x : d) s += x.str() + "\n";
    return s;
  }

  static furrow::NodeRegistry* registry_;
  fs::path dir_;
};
furrow::NodeRegistry* GraphInclude::registry_ = nullptr;

TEST_F(GraphInclude, NodesArePrefixedAndWiredThroughInputsAndOutputs) {
  const auto g = load(top());
  std::vector<std::string> ids;
  for (const auto& n : g.nodes) ids.push_back(n.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"counter", "a.s1", "a.s2", "sink"}));
  ASSERT_EQ(g.edges.size(), 3u);
  auto wired = [&](const std::string& from, const std::string& to) {
    return std::any_of(g.edges.begin(), g.edges.end(), [&](const furrow::ValidatedEdge& e) {
      return g.nodes[e.from].id == from && g.nodes[e.to].id == to;
    });
  };
  EXPECT_TRUE(wired("counter", "a.s1"));  // inputs.in -> the include's binding
  EXPECT_TRUE(wired("a.s1", "a.s2"));
  EXPECT_TRUE(wired("a.s2", "sink"));     // a.out -> the output's node
  EXPECT_EQ(gain(g, "a.s1"), 2.0);
  EXPECT_EQ(g.spec.subgraphs.at("a"), (dir_ / "chains/twice.yaml").string());
  // The node's location is in the subgraph file, with where it was included.
  EXPECT_EQ(node(g, "a.s1").where.file, (dir_ / "chains/twice.yaml").string());
  EXPECT_EQ(node(g, "a.s1").where.line, 9);
  EXPECT_NE(node(g, "a.s1").where.included_from.find("g.yaml:8:"), std::string::npos);
}

TEST_F(GraphInclude, SetAndParamsReachIncludedNodes) {
  GraphOptions o;
  o.sets = {"a.s2.gain=7"};
  const auto g = load(top("    params: {s1.gain: 4}\n"), o);
  EXPECT_EQ(gain(g, "a.s1"), 4.0);
  EXPECT_EQ(gain(g, "a.s2"), 7.0);
  o.sets = {"a.gain=7"};
  const auto d = errors(top(), o);
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_NE(d[0].message.find("'a' is a subgraph"), std::string::npos) << d[0].str();
  EXPECT_NE(d[0].message.find("--set a.NODE.gain"), std::string::npos) << d[0].str();
}

TEST_F(GraphInclude, VariablesAreScopedAndOverriddenInOrder) {
  // The include's vars: set the subgraph's, in the including graph's scope (${g} is the top's).
  EXPECT_EQ(gain(load(top("    vars: {gain: \"${g}\"}\n")), "a.s1"), 5.0);
  // --var a.gain wins over the include's value; the value is in spec.vars under its full name.
  GraphOptions o;
  o.vars = {{"a.gain", "6"}};
  const auto g = load(top("    vars: {gain: \"${g}\"}\n"), o);
  EXPECT_EQ(gain(g, "a.s1"), 6.0);
  EXPECT_EQ(g.spec.vars.at("a.gain"), "6");
  // The top graph's variables do not leak in: ${g} inside the subgraph is unknown there.
  write("chains/leak.yaml", "inputs: {in: x}\noutputs: {out: s.out}\nnodes:\n  - id: s\n"
                            "    type: util.scale\n    params: {gain: \"${g}\"}\n    inputs: {in: inputs.in}\n");
  auto d = errors(top("", "chains/leak.yaml"));
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_EQ(d[0].where.file, (dir_ / "chains/leak.yaml").string());
  EXPECT_EQ(d[0].where.line, 6);
  EXPECT_NE(d[0].message.find("unknown variable '${g}'"), std::string::npos) << d[0].str();
  EXPECT_NE(d[0].str().find("[included from " + (dir_ / "g.yaml").string() + ":8:"),
            std::string::npos) << d[0].str();
  // A variable the subgraph does not have, from the graph or the command line.
  d = errors(top("    vars: {gian: \"1\"}\n"));
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_EQ(d[0].where.line, 10);
  EXPECT_NE(d[0].message.find("has no variable 'gian' (variables: gain)"), std::string::npos) << d[0].str();
  o.vars = {{"a.gian", "1"}};
  d = errors(top(), o);
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_NE(d[0].message.find("--var 'a.gian' is not a variable of this graph (variables: a.gain, g)"),
            std::string::npos) << d[0].str();
  // A name from before the subgraph (a_gain, as down_height was) gets the include's variable.
  o.vars = {{"a_gain", "1"}};
  d = errors(top(), o);
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_NE(d[0].message.find("did you mean a.gain?"), std::string::npos) << d[0].str();
}

TEST_F(GraphInclude, NestedIncludesAndTheirVariables) {
  write("chains/outer.yaml", "inputs: {in: x}\noutputs: {out: inner.out}\nnodes:\n"
                             "  - id: inner\n    include: twice.yaml\n    inputs: {in: inputs.in}\n");
  const auto g = load(top("    vars: {inner.gain: \"8\"}\n", "chains/outer.yaml"));
  EXPECT_EQ(gain(g, "a.inner.s1"), 8.0);
  EXPECT_EQ(g.spec.subgraphs.count("a.inner"), 1u);
  GraphOptions o;
  o.vars = {{"a.inner.gain", "9"}};
  EXPECT_EQ(gain(load(top("    vars: {inner.gain: \"8\"}\n", "chains/outer.yaml"), o), "a.inner.s1"), 9.0);
  const auto d = errors(top("    vars: {inner.gian: \"8\"}\n", "chains/outer.yaml"));
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_NE(d[0].message.find("'inner.gian' is not a variable of a subgraph"), std::string::npos)
      << d[0].str();
  // furrow dot: one cluster per include, nested.
  const std::string dot = furrow::to_dot(g);
  EXPECT_NE(dot.find("subgraph \"cluster_a\""), std::string::npos) << dot;
  EXPECT_NE(dot.find("subgraph \"cluster_a.inner\""), std::string::npos) << dot;
  EXPECT_LT(dot.find("cluster_a\""), dot.find("cluster_a.inner")) << dot;
}

TEST_F(GraphInclude, ErrorsInsideASubgraphNameItsFileAndLine) {
  write("chains/bad.yaml", "inputs: {in: x}\noutputs: {out: s.out}\nnodes:\n  - id: s\n"
                           "    type: util.scale\n    params: {gian: 2}\n    inputs: {in: inputs.in}\n");
  const auto d = errors(top("", "chains/bad.yaml"));
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_EQ(d[0].where.file, (dir_ / "chains/bad.yaml").string());
  EXPECT_EQ(d[0].where.line, 6);
  EXPECT_NE(d[0].message.find("gian"), std::string::npos) << d[0].str();
  EXPECT_NE(d[0].str().find("[included from " + (dir_ / "g.yaml").string() + ":8:"),
            std::string::npos) << d[0].str();
}

TEST_F(GraphInclude, InterfaceErrors) {
  // An output the subgraph does not have, at the line that uses it.
  std::string t = top();
  t.replace(t.find("a.out"), 5, "a.ou");
  auto d = errors(t);
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_EQ(d[0].where.line, 13);
  EXPECT_NE(d[0].message.find("has no output 'ou' (outputs: out)"), std::string::npos) << d[0].str();
  // An input not connected, and one it does not have.
  t = top();
  t.replace(t.find("{in: counter.out}"), 17, "{inn: counter.out}");
  d = errors(t);
  ASSERT_EQ(d.size(), 2u) << dump(d);
  EXPECT_NE(dump(d).find("has no input 'inn' (inputs: in)"), std::string::npos) << dump(d);
  EXPECT_NE(dump(d).find("input 'in' of subgraph 'a'"), std::string::npos) << dump(d);
  // A subgraph run as a graph of its own.
  d = errors(kChain);
  ASSERT_FALSE(d.empty());
  EXPECT_NE(d[0].message.find("this file is a subgraph"), std::string::npos) << d[0].str();
  // A missing file, at the include line.
  d = errors(top("", "chains/nothere.yaml"));
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_EQ(d[0].where.line, 8);
  EXPECT_NE(d[0].message.find("cannot open subgraph file"), std::string::npos) << d[0].str();
}

TEST_F(GraphInclude, AnOptionalInputMayStayUnconnected) {
  write("chains/opt.yaml", "inputs:\n  in: x\n  extra: {doc: y, optional: true}\noutputs: {out: m.out}\n"
                           "nodes:\n  - id: m\n    type: util.mux\n"
                           "    inputs: {a: inputs.in, b: inputs.extra}\n");
  const auto g = load(top("", "chains/opt.yaml"));
  EXPECT_EQ(g.edges.size(), 2u);  // counter -> a.m, a.m -> sink; nothing from `extra`
}

TEST_F(GraphInclude, IncludeCyclesAreRefused) {
  write("chains/a.yaml", "inputs: {in: x}\noutputs: {out: b.out}\nnodes:\n"
                         "  - id: b\n    include: b.yaml\n    inputs: {in: inputs.in}\n");
  write("chains/b.yaml", "inputs: {in: x}\noutputs: {out: a.out}\nnodes:\n"
                         "  - id: a\n    include: a.yaml\n    inputs: {in: inputs.in}\n");
  const auto d = errors(top("", "chains/a.yaml"));
  ASSERT_FALSE(d.empty());
  EXPECT_NE(d[0].message.find("include cycle: "), std::string::npos) << dump(d);
  EXPECT_EQ(d[0].where.file, (dir_ / "chains/b.yaml").string());
  EXPECT_EQ(d[0].where.line, 5);
  // A graph that includes itself.
  write("self.yaml", "nodes:\n  - id: me\n    include: self.yaml\n");
  try {
    furrow::parse_graph_file(dir_ / "self.yaml");
    ADD_FAILURE() << "accepted";
  } catch (const furrow::GraphError& e) {
    EXPECT_NE(std::string(e.what()).find("include cycle"), std::string::npos) << e.what();
  }
}

// The camera mounting a dataset states is used unless overridden, and an override that
// contradicts it is never silent.
TEST_F(GraphInclude, FileVariablesInASubgraphAndContradictedOverrides) {
  fs::create_directories(dir_ / "ds");
  write("ds/dataset.yaml", "cameras:\n  down: {position_body: [0.75, 0, 0.5]}\n");
  write("chains/cam.yaml",
        "inputs: {in: x}\noutputs: {out: s.out}\nvars:\n  dataset: none\n  camera: down\n"
        "  height: {from: \"${dataset}/dataset.yaml\", key: \"cameras.${camera}.position_body.2\", "
        "default: \"0.6\"}\n"
        "nodes:\n  - id: s\n    type: util.scale\n    params: {gain: \"${height}\"}\n"
        "    inputs: {in: inputs.in}\n");
  const std::string ds = (dir_ / "ds").string();
  auto g = load(top("    vars: {dataset: \"" + ds + "\"}\n", "chains/cam.yaml"));
  EXPECT_EQ(gain(g, "a.s"), 0.5);
  EXPECT_TRUE(g.spec.notes.empty());
  GraphOptions o;
  o.vars = {{"a.height", "0.6"}};
  g = load(top("    vars: {dataset: \"" + ds + "\"}\n", "chains/cam.yaml"), o);
  EXPECT_EQ(gain(g, "a.s"), 0.6);
  ASSERT_EQ(g.spec.notes.size(), 1u);
  EXPECT_NE(g.spec.notes[0].find("'a.height' is 0.6 (--var), but " + ds + "/dataset.yaml says 0.5"),
            std::string::npos) << g.spec.notes[0];
  // The same value given again is no contradiction.
  o.vars = {{"a.height", "0.50"}};
  EXPECT_TRUE(load(top("    vars: {dataset: \"" + ds + "\"}\n", "chains/cam.yaml"), o).spec.notes.empty());
}

TEST_F(GraphInclude, VariablesMayUseOtherVariables) {
  write("g2.yaml", "vars:\n  base: \"2\"\n  gain: \"${base}.5\"\n  loop: \"${loop}\"\nnodes:\n"
                   "  - id: c\n    type: util.counter\n  - id: s\n    type: util.scale\n"
                   "    params: {gain: \"${gain}\"}\n    inputs: {in: c.out}\n");
  const auto spec = furrow::parse_graph_file(dir_ / "g2.yaml");
  EXPECT_EQ(spec.vars.at("gain"), "2.5");
  EXPECT_EQ(spec.nodes[1].params.at("gain").raw, "2.5");
  std::ofstream(dir_ / "g3.yaml") << "vars:\n  a: \"${b}\"\n  b: \"${a}\"\nnodes:\n"
                                     "  - id: c\n    type: util.counter\n    params: {count: \"${a}\"}\n";
  try {
    furrow::parse_graph_file(dir_ / "g3.yaml");
    ADD_FAILURE() << "accepted";
  } catch (const furrow::GraphError& e) {
    EXPECT_NE(std::string(e.what()).find("refers to itself: a -> b -> a"), std::string::npos) << e.what();
  }
}

// Every plugin of the build tree (not the test fixtures).
void load_plugins(furrow::NodeRegistry& registry) {
  for (const auto& e : fs::directory_iterator(FURROW_TEST_PLUGIN_DIR)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("libfurrow_", 0) == 0 && e.path().extension() == ".so" &&
        name.find("fixture") == std::string::npos && name.find("_core") == std::string::npos) {
      registry.load_library(e.path());
    }
  }
}

// Every ready graph in graphs/ loads and validates against the plugins (the chains they include
// are in graphs/chains/); without a dataset the mounting defaults apply, with notes.
TEST(ReadyGraphs, AllValidate) {
  if (std::string(FURROW_TEST_MISSING_PLUGINS).size() > 0) {
    GTEST_SKIP() << "this build has not every plugin the ready graphs use (FURROW_PLUGINS); "
                    "missing:" FURROW_TEST_MISSING_PLUGINS;
  }
  furrow::NodeRegistry registry;
  load_plugins(registry);
  int graphs = 0;
  for (const auto& e : fs::directory_iterator(furrow::test::source_dir() / "graphs")) {
    if (e.path().extension() != ".yaml") continue;
    ++graphs;
    try {
      const auto g = furrow::validate_graph(furrow::parse_graph_file(e.path()), registry);
      EXPECT_FALSE(g.nodes.empty());
    } catch (const std::exception& ex) {
      ADD_FAILURE() << e.path() << ":\n" << ex.what();
    }
  }
  EXPECT_GE(graphs, 20);
}

// Pixel flow (FlowField) wired into a node that wants ground flow in metres (GroundFlow) is
// refused when the graph is loaded, at the edge, naming both nodes and both types. (When one
// FlowField type carried both units this graph passed `furrow check`.) With vo.ground_projection
// between them the same graph validates.
TEST(ReadyGraphs, PixelFlowIntoAMetricNodeIsRefusedAtLoad) {
  furrow::NodeRegistry registry;
  load_plugins(registry);
  const fs::path dir = fs::temp_directory_path() / ("furrow_units_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const std::string head =
      "nodes:\n"
      "  - id: data\n"
      "    type: capture.dataset\n"
      "    params: {path: no_such_dataset, require: [down]}\n"
      "  - id: flow\n"
      "    type: vo.klt\n"
      "    inputs: {image: data.down}\n";
  const std::string tail =
      "  - id: odom\n"
      "    type: vo.odometry\n"
      "    inputs: {displacement: motion.displacement}\n";
  std::ofstream(dir / "miswired.yaml") << head
                                       << "  - id: motion\n"
                                          "    type: vo.icr\n"
                                          "    inputs: {flow: flow.flow}\n"
                                       << tail;
  try {
    furrow::validate_graph(furrow::parse_graph_file(dir / "miswired.yaml"), registry);
    ADD_FAILURE() << "a pixel flow into vo.icr validated";
  } catch (const furrow::GraphError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("miswired.yaml:10:"), std::string::npos) << what;
    EXPECT_NE(what.find("port type mismatch: flow.flow is FlowField but motion.flow expects "
                        "GroundFlow (pixels, not metres: vo.ground_projection converts them)"),
              std::string::npos)
        << what;
  }
  std::ofstream(dir / "wired.yaml") << head
                                    << "  - id: project\n"
                                       "    type: vo.ground_projection\n"
                                       "    params: {fx: 300, fy: 300}\n"
                                       "    inputs: {flow: flow.flow}\n"
                                       "  - id: motion\n"
                                       "    type: vo.icr\n"
                                       "    inputs: {flow: project.flow}\n"
                                    << tail;
  EXPECT_NO_THROW(furrow::validate_graph(furrow::parse_graph_file(dir / "wired.yaml"), registry));
  fs::remove_all(dir);
}

}  // namespace
