// SPDX-License-Identifier: Apache-2.0
// Graph parser and validator: one test per error class, each asserting the reported line and a key
// phrase. Types: the real util plugin plus in-process test types (test_nodes.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include "furrow/graph.hpp"
#include "furrow/registry.hpp"
#include "test_nodes.hpp"

namespace fs = std::filesystem;

namespace {

class GraphTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    registry_ = new furrow::NodeRegistry;
    const fs::path util = fs::path(FURROW_TEST_PLUGIN_DIR) / "libfurrow_util.so";
    ASSERT_TRUE(registry_->load_library(util))
        << util << ": " << (registry_->errors().empty() ? "" : registry_->errors()[0].message);
    furrow::test::add_test_types(*registry_);
  }
  static void TearDownTestSuite() {
    delete registry_;
    registry_ = nullptr;
  }

  static furrow::ValidatedGraph check(const std::string& yaml, const furrow::GraphOptions& o = {}) {
    return furrow::validate_graph(furrow::parse_graph_string(yaml, "test.yaml", o), *registry_);
  }
  // The diagnostics of a graph that must be refused (parse or validation).
  static std::vector<furrow::Diagnostic> errors(const std::string& yaml,
                                                const furrow::GraphOptions& o = {}) {
    try {
      check(yaml, o);
    } catch (const furrow::GraphError& e) {
      EXPECT_FALSE(e.diagnostics().empty());
      EXPECT_NE(std::string(e.what()).find("error:"), std::string::npos);
      return e.diagnostics();
    }
    ADD_FAILURE() << "graph was accepted:\n" << yaml;
    return {};
  }
  // Exactly one diagnostic, at `line`, containing every phrase.
  static void expect_one(const std::string& yaml, int line, std::vector<std::string> phrases,
                         const furrow::GraphOptions& o = {}) {
    const auto d = errors(yaml, o);
    ASSERT_EQ(d.size(), 1u) << dump(d);
    EXPECT_EQ(d[0].where.line, line) << d[0].str();
    for (const auto& p : phrases) EXPECT_NE(d[0].message.find(p), std::string::npos) << d[0].str();
  }
  // The first diagnostic is at `line` with every phrase; what follows may only be the
  // "missing required input" that a broken wire also leaves behind.
  static void expect_first(const std::string& yaml, int line, std::vector<std::string> phrases) {
    const auto d = errors(yaml);
    ASSERT_GE(d.size(), 1u);
    EXPECT_EQ(d[0].where.line, line) << d[0].str();
    for (const auto& p : phrases) EXPECT_NE(d[0].message.find(p), std::string::npos) << d[0].str();
    for (std::size_t i = 1; i < d.size(); ++i) {
      EXPECT_NE(d[i].message.find("missing required input"), std::string::npos) << dump(d);
    }
  }
  static std::string dump(const std::vector<furrow::Diagnostic>& d) {
    std::string s;
    for (const auto& x : d) s += x.str() + "\n";
    return s;
  }

  static furrow::NodeRegistry* registry_;
};
furrow::NodeRegistry* GraphTest::registry_ = nullptr;

// A valid base: counter -> scale -> record.
const char* kGood = R"(name: good
vars:
  gain: 2
nodes:
  - id: counter
    type: util.counter
    params: {count: 10, rate_hz: 30}
  - id: scale
    type: util.scale
    params:
      gain: ${gain}
    inputs:
      in: counter.out
  - id: rec
    type: t.record
    inputs:
      a: scale.out
)";

TEST_F(GraphTest, ValidGraphIsAccepted) {
  const auto g = check(kGood);
  ASSERT_EQ(g.nodes.size(), 3u);
  ASSERT_EQ(g.edges.size(), 2u);
  EXPECT_EQ(g.spec.name, "good");
  EXPECT_EQ(g.nodes[1].id, "scale");
  EXPECT_EQ(std::get<double>(g.nodes[1].values.at("gain")), 2.0);
  EXPECT_EQ(std::get<double>(g.nodes[1].values.at("offset")), 0.0);  // default recorded too
  EXPECT_EQ(g.topo_order, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(g.nodes[1].where.line, 8);
}

TEST_F(GraphTest, YamlSyntaxError) {
  const std::string yaml = "nodes:\n  - id: a\n    type: [util.pass\n  - id: b\n";
  const auto d = errors(yaml);
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_NE(d[0].message.find("YAML syntax error"), std::string::npos) << d[0].str();
  EXPECT_GE(d[0].where.line, 3) << d[0].str();
  EXPECT_LE(d[0].where.line, 5) << d[0].str();
  EXPECT_EQ(d[0].where.file, "test.yaml");
}

TEST_F(GraphTest, UnknownNodeTypeListsNearMatches) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
  - id: s
    type: util.scal
    inputs: {in: counter.out}
)";
  expect_one(yaml, 5, {"unknown node type 'util.scal'", "did you mean", "util.scale"});
}

TEST_F(GraphTest, UnknownParameter) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
    params:
      count: 3
      rte_hz: 30
)";
  expect_one(yaml, 6, {"unknown parameter 'rte_hz'", "util.counter", "rate_hz"});
}

TEST_F(GraphTest, WrongParameterType) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
    params:
      count: lots
)";
  expect_one(yaml, 5, {"parameter 'count'", "expected int", "lots"});
}

TEST_F(GraphTest, OutOfRangeValue) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
  - id: p
    type: t.params
    params:
      name: x
      window: 500
    inputs: {in: counter.out}
)";
  expect_one(yaml, 8, {"parameter 'window'", "out of range [1", "100"});
}

TEST_F(GraphTest, ChoiceAndListSizeChecked) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
  - id: p
    type: t.params
    params:
      name: x
      mode: medium
      offsets: [1, 2, 3]
    inputs: {in: counter.out}
)";
  const auto d = errors(yaml);
  ASSERT_EQ(d.size(), 2u) << dump(d);
  EXPECT_EQ(d[0].where.line, 8);
  EXPECT_NE(d[0].message.find("not one of: fast, slow"), std::string::npos) << d[0].str();
  EXPECT_EQ(d[1].where.line, 9);
  EXPECT_NE(d[1].message.find("list of 2 elements"), std::string::npos) << d[1].str();
}

TEST_F(GraphTest, InputWiredToMissingNode) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
  - id: s
    type: util.scale
    inputs:
      in: countr.out
)";
  expect_first(yaml, 7, {"wired to missing node 'countr'"});
}

TEST_F(GraphTest, InputWiredToMissingPort) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
  - id: s
    type: util.scale
    inputs:
      in: counter.output
)";
  expect_first(yaml, 7, {"has no output 'output'", "outputs: out"});
}

TEST_F(GraphTest, WiringToAMissingInputPort) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
  - id: s
    type: util.scale
    inputs:
      in: counter.out
      gain: counter.out
)";
  expect_one(yaml, 8, {"has no input 'gain'", "inputs: in"});
}

TEST_F(GraphTest, PortTypeMismatchNamesBothTypes) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
  - id: sink
    type: t.pose
    inputs:
      pose: counter.out
)";
  expect_first(yaml, 7, {"port type mismatch", "Scalar", "Pose2D"});
}

TEST_F(GraphTest, DuplicateNodeId) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
  - id: counter
    type: util.counter
)";
  expect_one(yaml, 4, {"duplicate node id 'counter'", "test.yaml:2"});
}

const char* kCycle = R"(nodes:
  - id: counter
    type: util.counter
  - id: mux
    type: util.mux
    inputs:
      a: counter.out
      b: {from: back.out%s}
  - id: back
    type: util.pass
    inputs:
      in: mux.out
)";

std::string with_feedback(const char* fmt, const char* extra) {
  char buf[1024];
  std::snprintf(buf, sizeof buf, fmt, extra);
  return buf;
}

TEST_F(GraphTest, CycleWithoutFeedbackEdge) {
  const auto d = errors(with_feedback(kCycle, ""));
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_NE(d[0].message.find("cycle without a declared feedback edge"), std::string::npos);
  EXPECT_NE(d[0].message.find("mux"), std::string::npos) << d[0].str();
  EXPECT_NE(d[0].message.find("back"), std::string::npos) << d[0].str();
  EXPECT_TRUE(d[0].where.line == 4 || d[0].where.line == 9) << d[0].str();
}

TEST_F(GraphTest, SameCycleWithFeedbackValidates) {
  const auto g = check(with_feedback(kCycle, ", feedback: true"));
  ASSERT_EQ(g.edges.size(), 3u);
  int feedback = 0;
  for (const auto& e : g.edges) feedback += e.feedback ? 1 : 0;
  EXPECT_EQ(feedback, 1);
  EXPECT_EQ(g.topo_order, (std::vector<int>{0, 1, 2}));
}

// A node downstream of a cycle but listed before it: the cycle must still be found and named
// (the cycle walk must not start from a node that is only *behind* the cycle).
TEST_F(GraphTest, CycleReportedWhenASinkBehindItComesFirst) {
  const std::string yaml = R"(nodes:
  - id: rec
    type: t.record
    inputs: {a: mux.out}
  - id: counter
    type: util.counter
  - id: mux
    type: util.mux
    inputs:
      a: counter.out
      b: back.out
  - id: back
    type: util.pass
    inputs:
      in: mux.out
)";
  const auto d = errors(yaml);
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_NE(d[0].message.find("cycle without a declared feedback edge"), std::string::npos);
  EXPECT_NE(d[0].message.find("mux"), std::string::npos) << d[0].str();
  EXPECT_NE(d[0].message.find("back"), std::string::npos) << d[0].str();
  EXPECT_EQ(d[0].message.find("rec ->"), std::string::npos) << d[0].str();
}

TEST_F(GraphTest, MissingRequiredInput) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
  - id: s
    type: util.scale
)";
  expect_one(yaml, 4, {"missing required input 'in'", "Scalar", "node 's'"});
}

TEST_F(GraphTest, MissingRequiredParameter) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
  - id: sink
    type: util.csv_sink
    inputs: {in: counter.out}
)";
  expect_one(yaml, 4, {"missing required parameter 'path'", "util.csv_sink"});
}

TEST_F(GraphTest, SeveralErrorsReportedAtOnce) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
    params: {count: -1, colour: red}
  - id: s
    type: util.scal
  - id: p
    type: util.pass
    inputs: {in: nowhere.out}
  - id: sink
    type: util.csv_sink
    inputs: {in: counter.out}
)";
  const auto d = errors(yaml);
  ASSERT_GE(d.size(), 5u) << dump(d);
  std::string all = dump(d);
  for (const char* p : {"test.yaml:4", "out of range", "unknown parameter 'colour'", "test.yaml:6",
                        "unknown node type 'util.scal'", "test.yaml:9", "missing node 'nowhere'",
                        "test.yaml:10", "missing required parameter 'path'"}) {
    EXPECT_NE(all.find(p), std::string::npos) << p << " not in\n" << all;
  }
}

TEST_F(GraphTest, SeveralParseErrorsReportedAtOnce) {
  const std::string yaml = R"(nodes:
  - id: a
    type: util.counter
    colour: red
  - id: 1bad
    type: util.counter
  - type: util.counter
)";
  const auto d = errors(yaml);
  ASSERT_EQ(d.size(), 3u) << dump(d);
  EXPECT_EQ(d[0].where.line, 4);
  EXPECT_NE(d[0].message.find("unknown key 'colour'"), std::string::npos);
  EXPECT_EQ(d[1].where.line, 5);
  EXPECT_NE(d[1].message.find("must start with a letter"), std::string::npos);
  EXPECT_EQ(d[2].where.line, 7);
  EXPECT_NE(d[2].message.find("without 'id'"), std::string::npos);
}

TEST_F(GraphTest, VariableSubstitutionAndOverride) {
  auto g = check(kGood);
  EXPECT_EQ(std::get<double>(g.nodes[1].values.at("gain")), 2.0);
  furrow::GraphOptions o;
  o.vars["gain"] = "-3.5";
  g = check(kGood, o);
  EXPECT_EQ(std::get<double>(g.nodes[1].values.at("gain")), -3.5);
  EXPECT_EQ(g.spec.vars.at("gain"), "-3.5");
}

TEST_F(GraphTest, VariableInsideText) {
  const std::string yaml = R"(vars: {dir: /tmp/x}
nodes:
  - id: counter
    type: util.counter
  - id: sink
    type: util.csv_sink
    params: {path: "${dir}/run_${dir}.csv"}
    inputs: {in: counter.out}
)";
  const auto g = check(yaml);
  EXPECT_EQ(std::get<std::string>(g.nodes[1].values.at("path")), "/tmp/x/run_/tmp/x.csv");
}

TEST_F(GraphTest, UnknownVariable) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
    params:
      count: ${n}
)";
  expect_one(yaml, 5, {"unknown variable '${n}'", "--var n="});
}

TEST_F(GraphTest, VarOnCommandLineDefinesAnUndeclaredVariable) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
    params:
      count: ${n}
)";
  furrow::GraphOptions o;
  o.vars["n"] = "7";
  const auto g = check(yaml, o);
  EXPECT_EQ(std::get<std::int64_t>(g.nodes[0].values.at("count")), 7);
}

TEST_F(GraphTest, UnknownVarOnCommandLine) {
  furrow::GraphOptions o;
  o.vars["gian"] = "1";
  const auto d = errors(kGood, o);
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_NE(d[0].message.find("--var 'gian' is not a variable"), std::string::npos) << d[0].str();
  EXPECT_NE(d[0].message.find("variables: gain"), std::string::npos) << d[0].str();
}

TEST_F(GraphTest, SetOverridesAParameter) {
  furrow::GraphOptions o;
  o.sets = {"scale.offset=4.25", "counter.count=5"};
  const auto g = check(kGood, o);
  EXPECT_EQ(std::get<double>(g.nodes[1].values.at("offset")), 4.25);
  EXPECT_EQ(std::get<std::int64_t>(g.nodes[0].values.at("count")), 5);
  EXPECT_EQ(std::get<double>(g.nodes[0].values.at("rate_hz")), 30.0);  // untouched
}

TEST_F(GraphTest, SetOfAListParameter) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
  - id: p
    type: t.params
    params: {name: x}
    inputs: {in: counter.out}
)";
  furrow::GraphOptions o;
  o.sets = {"p.offsets=[0.5, -1]"};
  const auto g = check(yaml, o);
  EXPECT_EQ(std::get<std::vector<double>>(g.nodes[1].values.at("offsets")),
            (std::vector<double>{0.5, -1.0}));
}

TEST_F(GraphTest, SetToUnknownNode) {
  furrow::GraphOptions o;
  o.sets = {"scaler.gain=2"};
  const auto d = errors(kGood, o);
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_EQ(d[0].where.line, 0);
  EXPECT_NE(d[0].where.file.find("--set scaler.gain=2"), std::string::npos) << d[0].str();
  EXPECT_NE(d[0].message.find("no node 'scaler'"), std::string::npos) << d[0].str();
}

TEST_F(GraphTest, SetOfUnknownParameterIsReported) {
  furrow::GraphOptions o;
  o.sets = {"scale.gian=2"};
  const auto d = errors(kGood, o);
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_NE(d[0].message.find("unknown parameter 'gian'"), std::string::npos) << d[0].str();
  EXPECT_NE(d[0].where.str().find("--set scale.gian=2"), std::string::npos) << d[0].str();
}

TEST_F(GraphTest, MalformedSet) {
  furrow::GraphOptions o;
  o.sets = {"scale=2"};
  expect_one(kGood, 0, {"expected --set node.param=value"}, o);
}

TEST_F(GraphTest, ParseFileRecordsFileNameInDiagnostics) {
  const fs::path dir = fs::temp_directory_path() / ("furrow_graph_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path file = dir / "bad.yaml";
  std::ofstream(file) << "nodes:\n  - id: x\n    type: util.nope\n";
  try {
    furrow::validate_graph(furrow::parse_graph_file(file), *registry_);
    ADD_FAILURE() << "accepted";
  } catch (const furrow::GraphError& e) {
    EXPECT_NE(std::string(e.what()).find(file.string() + ":3:"), std::string::npos) << e.what();
  }
  try {
    furrow::parse_graph_file(dir / "missing.yaml");
    ADD_FAILURE() << "accepted a missing file";
  } catch (const furrow::GraphError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open graph file"), std::string::npos);
  }
  fs::remove_all(dir);
}

TEST_F(GraphTest, ToDotHasNodesAndEdges) {
  const auto g = check(with_feedback(kCycle, ", feedback: true"));
  const std::string dot = furrow::to_dot(g);
  EXPECT_EQ(dot.rfind("digraph", 0), 0u) << dot;
  for (const char* s : {"\"counter\" [label=\"counter\\nutil.counter\"", "\"mux\" [label=",
                        "\"back\" [label=", "\"counter\" -> \"mux\" [label=\"out -> a\\nScalar\"",
                        "\"mux\" -> \"back\"", "\"back\" -> \"mux\" [label=\"out -> b"}) {
    EXPECT_NE(dot.find(s), std::string::npos) << s << " not in\n" << dot;
  }
  EXPECT_NE(dot.find("style=dashed"), std::string::npos) << "feedback edge not drawn dashed";
  EXPECT_EQ(dot.back(), '\n');
}

TEST_F(GraphTest, QueueOptionsParsedAndChecked) {
  const std::string yaml = R"(nodes:
  - id: counter
    type: util.counter
  - id: s
    type: util.pass
    inputs:
      in: {from: counter.out, queue: latest}
  - id: t
    type: util.pass
    inputs:
      in: {from: counter.out, capacity: 4}
)";
  const auto g = check(yaml);
  ASSERT_EQ(g.edges.size(), 2u);
  EXPECT_EQ(g.edges[0].queue, furrow::QueuePolicy::kLatest);
  EXPECT_EQ(g.edges[0].capacity, 1u);
  EXPECT_EQ(g.edges[1].queue, furrow::QueuePolicy::kFifo);
  EXPECT_EQ(g.edges[1].capacity, 4u);

  const std::string bad = R"(nodes:
  - id: counter
    type: util.counter
  - id: s
    type: util.pass
    inputs:
      in: {from: counter.out, capacity: 0, queue: lifo}
)";
  const auto d = errors(bad);
  ASSERT_EQ(d.size(), 2u) << dump(d);
  EXPECT_EQ(d[0].where.line, 7);
  EXPECT_EQ(d[1].where.line, 7);
}

// Any malformed graph must come back as GraphError, never as another exception type.
TEST_F(GraphTest, NonScalarKeysAreGraphErrors) {
  for (const char* yaml : {"? [a, b]\n: 1\nnodes: []\n",
                           "nodes:\n  - id: a\n    type: util.counter\n    params: {[x]: 1}\n",
                           "nodes:\n  - {id: a, type: util.pass, inputs: {[in]: b.out}}\n",
                           "nodes:\n  - id: a\n    ? {k: v}\n    : 1\n"}) {
    try {
      check(yaml);
      ADD_FAILURE() << "accepted:\n" << yaml;
    } catch (const furrow::GraphError&) {
    } catch (const std::exception& e) {
      ADD_FAILURE() << "non-GraphError exception '" << e.what() << "' for:\n" << yaml;
    }
  }
}

// ---- variables read from a YAML file (the VO graphs' camera mounting from dataset.yaml) ----

class FileVars : public GraphTest {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("furrow_file_vars_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    std::ofstream(dir_ / "dataset.yaml")
        << "format: furrow-dataset\ncameras:\n  down: {position_body: [0.75, 0, 0.5], "
           "pitch_down_rad: 1.5707963267949, yaw_rad: 0}\n";
  }
  void TearDown() override { fs::remove_all(dir_); }
  // A graph whose util.scale gain is the camera height read from ${dataset}/dataset.yaml.
  std::string graph(const std::string& var_line) const {
    return "vars:\n  dataset: " + dir_.string() + "\n" + var_line +
           "nodes:\n  - id: c\n    type: util.counter\n  - id: s\n    type: util.scale\n"
           "    params: {gain: \"${h}\"}\n    inputs: {in: c.out}\n";
  }
  fs::path dir_;
};

TEST_F(FileVars, AValueFromTheDatasetAndAVarThatOverridesIt) {
  const std::string yaml =
      graph("  h: {from: \"${dataset}/dataset.yaml\", key: cameras.down.position_body.2}\n");
  auto g = check(yaml);
  EXPECT_EQ(std::get<double>(g.nodes[1].values.at("gain")), 0.5);
  EXPECT_EQ(g.spec.vars.at("h"), "0.5");
  EXPECT_TRUE(g.spec.notes.empty());
  furrow::GraphOptions o;
  o.vars["h"] = "0.6";
  EXPECT_EQ(std::get<double>(check(yaml, o).nodes[1].values.at("gain")), 0.6);
}

TEST_F(FileVars, AMissingFileTakesTheDefaultWithANoteOrIsAnError) {
  furrow::GraphOptions o;
  o.vars["dataset"] = (dir_ / "nowhere").string();
  auto g = check(graph("  h: {from: \"${dataset}/dataset.yaml\", key: cameras.down.position_body.2, "
                       "default: \"0.60\"}\n"),
                 o);
  EXPECT_EQ(std::get<double>(g.nodes[1].values.at("gain")), 0.6);
  ASSERT_EQ(g.spec.notes.size(), 1u);
  EXPECT_NE(g.spec.notes[0].find("test.yaml:3:"), std::string::npos) << g.spec.notes[0];
  EXPECT_NE(g.spec.notes[0].find("does not exist, using the default '0.60'"), std::string::npos);
  expect_one(graph("  h: {from: \"${dataset}/dataset.yaml\", key: cameras.down.position_body.2}\n"),
             3, {"variable 'h' is read from", "nowhere/dataset.yaml", "does not exist",
                 "--var h=VALUE"},
             o);
}

TEST_F(FileVars, AMissingKeyOrABadSpecIsAnErrorAtTheVariable) {
  // The file is there but lacks the key: an error even with a default (the dataset is wrong).
  expect_one(graph("  h: {from: \"${dataset}/dataset.yaml\", key: cameras.front.position_body.2, "
                   "default: \"1\"}\n"),
             3, {"has no 'cameras.front'", "--var h=VALUE"});
  expect_one(graph("  h: {from: \"${dataset}/dataset.yaml\", key: cameras.down.position_body.7}\n"),
             3, {"has no 'cameras.down.position_body.7'"});
  expect_one(graph("  h: {from: \"${dataset}/dataset.yaml\", key: cameras.down}\n"), 3,
             {"is not a single value"});
  expect_one(graph("  h: {from: \"${dataset}/dataset.yaml\"}\n"), 3, {"needs 'from'", "'key'"});
  const auto d = errors(graph("  h: {from: x.yaml, key: a, units: m}\n"));
  ASSERT_GE(d.size(), 1u);
  EXPECT_NE(d[0].message.find("unknown key 'units'"), std::string::npos) << dump(d);
  std::ofstream(dir_ / "broken.yaml") << "a: [1, 2\n";
  expect_one(graph("  h: {from: \"${dataset}/broken.yaml\", key: a}\n"), 3, {"cannot read", "broken.yaml:"});
}

// A key twice in one mapping: YAML forbids it, yaml-cpp keeps the first silently. Every place:
// a parameter, a node entry's key, the top level (a second `nodes:` used to be ignored whole).
TEST_F(GraphTest, DuplicateKeysAreErrorsWithTheirLine) {
  expect_one(R"(nodes:
  - id: counter
    type: util.counter
    params:
      count: 5
      rate_hz: 10
      count: 7
)",
             7, {"duplicate key 'count'", "first at line 5"});
  expect_one(R"(nodes:
  - id: counter
    type: util.counter
    type: util.pass
)",
             4, {"duplicate key 'type'", "first at line 3"});
  expect_one(R"(nodes:
  - id: a
    type: util.counter
nodes:
  - id: b
    type: util.counter
)",
             4, {"duplicate key 'nodes'", "first at line 1"});
  const auto twice = errors(R"(nodes:
  - id: a
    type: util.counter
  - id: s
    type: util.csv_sink
    params: {path: x.csv}
    inputs: {in: a.out, in: a.out}
)");
  ASSERT_FALSE(twice.empty());
  EXPECT_EQ(twice[0].where.line, 7);
  EXPECT_NE(twice[0].message.find("duplicate key 'in'"), std::string::npos) << twice[0].str();
  // The shared check used by the scenario and experiment loaders.
  const auto d = furrow::duplicate_yaml_keys("seed: 1\nname: x\nseed: 2\n", "s.yaml");
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].str(), "s.yaml:3:1: error: duplicate key 'seed' (first at line 1): a key may "
                        "appear only once in a mapping; remove or merge one of them");
  EXPECT_TRUE(furrow::duplicate_yaml_keys("a: [1, {b: 1, c: 2}]\n", "x").empty());
}

// Issue 17 probe, "billion laughs": nine levels of ten aliases (700 bytes, 10^9 nodes if every
// alias is followed). The duplicate-key check followed each alias again, so `furrow check`, `furrow
// sim` and `furrow ab` on such a file never returned. Each mapping or sequence of the text is now
// visited once: a duplicate key inside an anchored mapping is reported once, not once per alias
// (3 levels of 10 aliases gave 1111 reports), and the bomb is just a graph with unknown keys.
std::string alias_bomb(int levels, const std::string& leaf) {
  std::string y = "l0: &l0 " + leaf + "\n";
  for (int k = 1; k <= levels; ++k) {
    y += "l" + std::to_string(k) + ": &l" + std::to_string(k) + " [";
    for (int i = 0; i < 10; ++i) y += (i ? ", *l" : "*l") + std::to_string(k - 1);
    y += "]\n";
  }
  return y;
}

TEST_F(GraphTest, YamlAliasBombIsCheckedOnceNotExpanded) {
  const auto d = furrow::duplicate_yaml_keys(alias_bomb(3, "{a: 1, a: 2}"), "bomb.yaml");
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].str().rfind("bomb.yaml:1:16: error: duplicate key 'a' (first at line 1)", 0), 0u)
      << d[0].str();
  const std::string bomb =
      alias_bomb(9, "[x, x, x, x, x, x, x, x, x, x]") + "nodes:\n  - {id: c, type: util.counter}\n";
  EXPECT_TRUE(furrow::duplicate_yaml_keys(bomb, "bomb.yaml").empty());
  try {
    furrow::parse_graph_string(bomb, "bomb.yaml");
    ADD_FAILURE() << "unknown top-level keys accepted";
  } catch (const furrow::GraphError& e) {
    EXPECT_NE(std::string(e.what()).find("bomb.yaml:1:1:"), std::string::npos) << e.what();
  }
}

// Seconds from a graph become int64 nanoseconds: 1e12 s does not fit (it used to give stamps of
// -2^63). Every parameter with unit "s" is checked, whatever range the node declares.
TEST_F(GraphTest, SecondsBeyondTheNanosecondRangeAreRefused) {
  expect_one(R"(nodes:
  - id: counter
    type: util.counter
    params: {start_s: 1e12}
)",
             4, {"parameter 'start_s'", "too large for a time stamp"});
  EXPECT_NO_THROW(check("nodes:\n  - id: c\n    type: util.counter\n    params: {start_s: 1.7e9}\n"));
  furrow::Timestamp t = 0;
  EXPECT_FALSE(furrow::seconds_to_ns(1e12, t));
  EXPECT_FALSE(furrow::seconds_to_ns(std::nan(""), t));
  EXPECT_TRUE(furrow::seconds_to_ns(-2.5, t));
  EXPECT_EQ(t, -2'500'000'000);
  EXPECT_EQ(furrow::from_seconds(1e12), INT64_MAX) << "saturates instead of wrapping";
  EXPECT_EQ(furrow::from_seconds(-1e12), INT64_MIN);
}

}  // namespace
