// SPDX-License-Identifier: Apache-2.0
#pragma once
// Graph files: parsing, variable substitution, --set overrides and validation.
//
// A graph is validated as a whole into an immutable ValidatedGraph before any TBB node exists.
// Every problem found is reported at once, each with file:line:column and what was expected.
// See docs/graph_yaml.md for the format.
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "furrow/node.hpp"
#include "furrow/params.hpp"
#include "furrow/registry.hpp"

namespace furrow {

struct SourceLocation {
  SourceLocation() = default;
  SourceLocation(std::string file_, int line_ = 0, int column_ = 0, std::string included_from_ = {})
      : file(std::move(file_)), line(line_), column(column_), included_from(std::move(included_from_)) {}
  std::string file;
  int line = 0;    // 1-based; 0 = unknown
  int column = 0;  // 1-based
  // In a subgraph file: where it was included, "graphs/a.yaml:25:14" (nested: "inner <- outer").
  // Diagnostic::str() appends it; str() does not.
  std::string included_from;
  std::string str() const;  // "file:line:col"
};

struct Diagnostic {
  SourceLocation where;
  std::string message;
  std::string str() const;  // "file:line:col: error: message"
};

// Thrown by parse/validate with every diagnostic found.
class GraphError : public std::runtime_error {
 public:
  explicit GraphError(std::vector<Diagnostic> diagnostics);
  const std::vector<Diagnostic>& diagnostics() const { return diagnostics_; }

 private:
  std::vector<Diagnostic> diagnostics_;
};

// Every key that appears twice in one YAML mapping of `yaml`, at its file:line:column (none if
// the text does not parse: the caller's parser reports that). The one check shared by the graph,
// scenario and experiment loaders.
std::vector<Diagnostic> duplicate_yaml_keys(const std::string& yaml, const std::string& file);

enum class QueuePolicy { kFifo, kLatest };
const char* to_string(QueuePolicy q);

struct EdgeSpec {
  std::string from_node, from_port;
  std::string to_node, to_port;
  bool feedback = false;            // closes a cycle; delivered to the next epoch (docs/threading.md)
  QueuePolicy queue = QueuePolicy::kFifo;  // live mode only
  std::size_t capacity = 16;        // live mode only
  SourceLocation where;
};

struct ParamSetting {
  std::string raw;      // scalar text, or flow-style YAML for lists
  bool is_list = false;
  std::vector<std::string> items;  // list elements
  SourceLocation where;
  bool quoted = false;
};

struct NodeSpec {
  std::string id;
  std::string type;
  std::map<std::string, ParamSetting> params;
  std::optional<InputPolicy> input_policy;
  SourceLocation where;
  SourceLocation type_where;
};

struct GraphSpec {
  std::filesystem::path file;  // "" for graphs from strings
  std::string name;
  std::string description;
  std::map<std::string, std::string> vars;  // after --var overrides; a subgraph's as down.height
  std::vector<NodeSpec> nodes;  // subgraphs expanded: an included node's id is "down.flow"
  std::vector<EdgeSpec> edges;
  // Every include by its full id ("down", "a.b" for one nested in a) -> its file. For `furrow dot`.
  std::map<std::string, std::string> subgraphs;
  // Top-level `max_degraded`: the run fails when a node had no usable output (Context::degraded)
  // on more than this share of its calls; `furrow run --max-degraded` overrides it.
  std::optional<double> max_degraded;
  // What the parser wants the user to know without it being an error, "file:line:col: note: ...":
  // a variable read from a file that does not exist took its `default`. `furrow run` and
  // `furrow check` print them.
  std::vector<std::string> notes;
};

struct GraphOptions {
  std::map<std::string, std::string> vars;  // --var name=value; down.name for include 'down'
  std::vector<std::string> sets;            // --set node.param=value (down.flow.param)
};

// Parses YAML into a GraphSpec: syntax, structure, ${var} substitution, --set overrides.
// Throws GraphError.
GraphSpec parse_graph_file(const std::filesystem::path& file, const GraphOptions& options = {});
GraphSpec parse_graph_string(const std::string& yaml, const std::string& name,
                             const GraphOptions& options = {});

struct ValidatedNode {
  std::string id;
  // Shared with the registry and declared before `params`: the type's library stays loaded until
  // the Params it made are gone, so a ValidatedGraph may outlive its registry.
  std::shared_ptr<const RegisteredType> type;
  std::shared_ptr<void> params;  // filled Params of the node type
  std::map<std::string, ParamValue> values;  // every parameter's value actually used
  InputPolicy input_policy = InputPolicy::kMerge;
  SourceLocation where;
  // Message type of each output port: the contract's, or for a port declared with
  // Contract::output_typed_by the value of its parameter ("" if that value was invalid).
  std::vector<std::string> output_types;
};

struct ValidatedEdge {
  int from = -1, from_port = -1;  // node and output port index
  int to = -1, to_port = -1;      // node and input port index
  bool feedback = false;
  QueuePolicy queue = QueuePolicy::kFifo;
  std::size_t capacity = 16;
};

struct ValidatedGraph {
  GraphSpec spec;
  std::vector<ValidatedNode> nodes;  // in file order
  std::vector<ValidatedEdge> edges;
  std::vector<int> topo_order;       // ignoring feedback edges
};

// Checks types, parameters, ports and the structure against the registry. Throws GraphError.
ValidatedGraph validate_graph(const GraphSpec& spec, const NodeRegistry& registry);

// Fills a Params object for `type` from a YAML mapping text (for the test harness).
// Throws GraphError naming `origin`.
std::shared_ptr<void> make_params_from_yaml(const NodeTypeInfo& type, const std::string& yaml,
                                            const std::string& origin = "<params>",
                                            std::map<std::string, ParamValue>* values = nullptr);

// Graphviz DOT text of a validated graph.
std::string to_dot(const ValidatedGraph& graph);

}  // namespace furrow
