// SPDX-License-Identifier: Apache-2.0
#include "furrow/graph.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <regex>
#include <set>
#include <sstream>

#include "furrow/edit_distance.hpp"

namespace furrow {

std::string SourceLocation::str() const {
  std::string s = file.empty() ? "<graph>" : file;
  if (line > 0) s += ":" + std::to_string(line) + ":" + std::to_string(column);
  return s;
}

std::string Diagnostic::str() const {
  return where.str() + ": error: " + message +
         (where.included_from.empty() ? "" : " [included from " + where.included_from + "]");
}

namespace {
std::string join_diagnostics(const std::vector<Diagnostic>& d) {
  std::string s;
  for (std::size_t i = 0; i < d.size(); ++i) s += (i ? "\n" : "") + d[i].str();
  return s;
}
}  // namespace

namespace {
// One-diagnostic error (spelled out: nested brace-init here trips a GCC 12 false warning).
GraphError error_at(const std::string& file, int line, int column, std::string message) {
  Diagnostic d;
  d.where.file = file;
  d.where.line = line;
  d.where.column = column;
  d.message = std::move(message);
  return GraphError(std::vector<Diagnostic>{d});
}
}  // namespace

GraphError::GraphError(std::vector<Diagnostic> diagnostics)
    : std::runtime_error(join_diagnostics(diagnostics)), diagnostics_(std::move(diagnostics)) {}

const char* to_string(QueuePolicy q) { return q == QueuePolicy::kFifo ? "fifo" : "latest"; }

namespace {

// YAML itself forbids a key twice in one mapping, but yaml-cpp keeps both entries and a lookup
// sees only the first: a parameter given twice, a second `nodes:`, silently half-ignored.
// Each mapping or sequence of the text is visited once: an alias is the anchored node itself
// (same start mark), and following aliases every time made a "billion laughs" file (nine
// levels of ten aliases, 700 bytes) take 10^9 visits - `furrow check` never returned.
using Visited = std::set<std::pair<int, int>>;
void collect_duplicate_keys(const YAML::Node& n, const std::string& file,
                            std::vector<Diagnostic>& out, int depth, Visited& visited) {
  if (depth > 512) return;  // aliases may nest deeply; the parser's own checks still run
  if (n.IsMap() || n.IsSequence()) {
    const YAML::Mark m = n.Mark();
    if (!m.is_null() && !visited.emplace(m.line, m.column).second) return;
  }
  if (n.IsMap()) {
    std::map<std::string, int> first_line;
    for (const auto& kv : n) {
      if (kv.first.IsScalar()) {
        const YAML::Mark m = kv.first.Mark();
        const auto [it, inserted] = first_line.emplace(kv.first.Scalar(), m.line + 1);
        if (!inserted) {
          Diagnostic d;
          d.where = {file, m.line + 1, m.column + 1};
          d.message = "duplicate key '" + kv.first.Scalar() + "' (first at line " +
                      std::to_string(it->second) +
                      "): a key may appear only once in a mapping; remove or merge one of them";
          out.push_back(std::move(d));
        }
      }
      collect_duplicate_keys(kv.second, file, out, depth + 1, visited);
    }
  } else if (n.IsSequence()) {
    for (const auto& e : n) collect_duplicate_keys(e, file, out, depth + 1, visited);
  }
}

void collect_duplicate_keys(const YAML::Node& n, const std::string& file,
                            std::vector<Diagnostic>& out) {
  Visited visited;
  collect_duplicate_keys(n, file, out, 0, visited);
}

}  // namespace

std::vector<Diagnostic> duplicate_yaml_keys(const std::string& yaml, const std::string& file) {
  std::vector<Diagnostic> out;
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception&) {
    return out;  // the caller's parser reports the syntax error
  }
  collect_duplicate_keys(root, file, out);
  return out;
}

namespace {

// Parses a graph file and, recursively, the subgraph files it includes, into one flat GraphSpec.
// Every file is parsed in its own Scope: its own variables (nothing leaks in or out; an include
// passes values explicitly), its own file for locations, and an id prefix ("down.") for its nodes.
class Parser {
 public:
  Parser(std::string file, const GraphOptions& options) : file_(std::move(file)), options_(options) {}

  SourceLocation at(const YAML::Node& n) const {
    const YAML::Mark m = n.Mark();
    SourceLocation loc{s_->file, 0, 0, s_->included_from};
    if (m.is_null()) return loc;
    loc.line = m.line + 1;
    loc.column = m.column + 1;
    return loc;
  }
  void error(const SourceLocation& where, std::string msg) { diags_.push_back({where, std::move(msg)}); }

  GraphSpec parse(const YAML::Node& root) {
    GraphSpec g;
    g.file = file_;
    Scope top;
    top.file = file_;
    for (const auto& [k, v] : options_.vars) {
      if (k.find('.') == std::string::npos) top.overrides[k] = {v, "--var"};
    }
    s_ = &top;
    collect_duplicate_keys(root, file_, diags_);
    if (!root.IsMap()) {
      error(at(root), "a graph file must be a mapping with keys 'nodes' (required), 'name', "
                      "'description', 'vars'");
      throw GraphError(diags_);
    }
    if (root["name"]) g.name = scalar(root["name"], "name");
    if (root["description"]) g.description = scalar(root["description"], "description");
    parse_body(root, g);
    if (const YAML::Node m = root["max_degraded"]) {
      const std::string text = scalar(m, "max_degraded");
      char* end = nullptr;
      const double v = std::strtod(text.c_str(), &end);
      if (text.empty() || *end != '\0' || !(v >= 0.0 && v <= 1.0)) {
        error(at(m), "'max_degraded' must be a share from 0 to 1 (e.g. 0.05), got '" + text + "'");
      } else {
        g.max_degraded = v;
      }
    }
    resolve_edges(g);
    apply_sets(g);
    check_unused_vars();
    if (!diags_.empty()) throw GraphError(diags_);
    return g;
  }

 private:
  struct Override {
    std::string value;
    std::string origin;  // "--var", or where the including graph set it
  };
  // A variable whose default is a value in a YAML file, e.g. the camera height in a dataset's
  // dataset.yaml:  height: {from: "${dataset}/dataset.yaml", key: cameras.down.position_body.2}
  struct FileVar {
    std::string name, from, key, fallback;
    bool has_fallback = false;
    SourceLocation where;
  };
  struct Scope {
    std::string file;           // for locations and relative paths
    std::string prefix;         // "" for the top graph, "down." for the nodes of include 'down'
    std::string included_from;  // "graphs/a.yaml:25:5", see SourceLocation
    std::map<std::string, Override> overrides;  // --var and the include entry's vars:
    std::map<std::string, std::string> vars, declared;
    std::set<std::string> used;
    std::vector<FileVar> file_vars;
  };
  struct Instance {  // one include, by its full id ("down", "a.b")
    std::string file;
    std::vector<std::string> inputs, outputs;
    std::set<std::string> optional;  // inputs that may stay unconnected: their edges are left out
  };

  // The keys shared by a graph and a subgraph file; a subgraph may have `inputs` and `outputs`,
  // the top graph `max_degraded`.
  void parse_body(const YAML::Node& root, GraphSpec& g) {
    const bool sub = !s_->prefix.empty();
    static const std::set<std::string> kTop = {"name", "description", "vars", "nodes",
                                               "max_degraded", "inputs", "outputs"};
    for (const auto& kv : root) {
      const std::string name = key(kv.first);
      if (!kTop.count(name)) {
        error(at(kv.first), "unknown top-level key '" + name +
                                "' (expected one of: name, description, vars, nodes, " +
                                (sub ? "inputs, outputs)" : "max_degraded)"));
      } else if (sub && name == "max_degraded") {
        error(at(kv.first), "'max_degraded' belongs to the top graph, not to a subgraph");
      } else if (!sub && (name == "inputs" || name == "outputs")) {
        error(at(kv.first), "this file is a subgraph (it declares '" + name +
                                "'): include it from a graph with '- id: NAME' 'include: " +
                                std::filesystem::path(s_->file).filename().string() +
                                "' (docs/graph_yaml.md \"Subgraphs\")");
      }
    }
    parse_vars(root["vars"], g);
    if (sub) parse_interface(root);
    const YAML::Node nodes = root["nodes"];
    if (!nodes) {
      error(at(root), "missing key 'nodes': a graph needs a list of nodes");
    } else if (!nodes.IsSequence()) {
      error(at(nodes), "'nodes' must be a list of node entries ('- id: ...')");
    } else {
      for (const auto& n : nodes) parse_node(n, g);
    }
    if (sub) parse_outputs(root);
    // Which --var this scope took: declared here, or used here as ${name} without a default.
    for (const auto& [k, v] : options_.vars) {
      if (k.size() <= s_->prefix.size() || k.compare(0, s_->prefix.size(), s_->prefix) != 0) continue;
      const std::string local = k.substr(s_->prefix.size());
      if (local.find('.') != std::string::npos) continue;
      if (s_->declared.count(local) || s_->used.count(local)) consumed_vars_.insert(k);
    }
    for (const auto& [name, v] : s_->declared) {
      all_vars_.push_back(s_->prefix + name);
      declared_full_.insert(s_->prefix + name);
    }
    // As the nodes see them: a value that uses other variables is expanded (errors are the
    // nodes' to report, where the variable is used).
    const std::size_t reported = diags_.size();
    const std::set<std::string> used = s_->used;
    for (const auto& [name, v] : s_->vars) g.vars[s_->prefix + name] = substitute(v, {});
    diags_.resize(reported);
    s_->used = used;
  }

  // A subgraph's `inputs:` (name: description) become the pseudo-node `inputs` of its edges.
  void parse_interface(const YAML::Node& root) {
    Instance& inst = instances_[instance_id()];
    const YAML::Node in = root["inputs"];
    if (!in || in.IsNull()) return;
    if (!in.IsMap()) {
      error(at(in), "'inputs' of a subgraph must be a mapping name: description");
      return;
    }
    for (const auto& kv : in) {
      const std::string name = key(kv.first);
      inst.inputs.push_back(name);
      if (kv.second.IsMap()) {  // {doc: ..., optional: true}
        for (const auto& d : kv.second) {
          const std::string k = key(d.first);
          if (k == "optional") {
            const std::string v = scalar(d.second, "optional");
            if (v == "true") inst.optional.insert(name);
            else if (v != "false") error(at(d.second), "optional must be true or false, got '" + v + "'");
          } else if (k != "doc") {
            error(at(d.first), "unknown key '" + k + "' in input '" + name + "' (expected: doc, optional)");
          }
        }
      } else if (!kv.second.IsScalar() && !kv.second.IsNull()) {
        error(at(kv.second), "input '" + name + "' is described by a text or {doc: ..., optional: true}");
      }
    }
  }
  void parse_outputs(const YAML::Node& root) {
    Instance& inst = instances_[instance_id()];
    const YAML::Node out = root["outputs"];
    if (!out || out.IsNull()) return;
    if (!out.IsMap()) {
      error(at(out), "'outputs' of a subgraph must be a mapping name: node.port");
      return;
    }
    for (const auto& kv : out) {
      const std::string name = key(kv.first);
      const std::string target = scalar(kv.second, "outputs." + name);
      if (target.rfind('.') == std::string::npos) {
        error(at(kv.second), "output '" + name + "': expected 'node.port', got '" + target + "'");
        continue;
      }
      inst.outputs.push_back(name);
      aliases_[s_->prefix + name] = s_->prefix + target;
    }
  }
  std::string instance_id() const { return s_->prefix.substr(0, s_->prefix.size() - 1); }

  // A mapping key; anything but a plain scalar is reported here (and yields "").
  std::string key(const YAML::Node& k) {
    if (k.IsScalar()) return k.Scalar();
    error(at(k), "keys must be plain names, not lists, mappings or empty");
    return "";
  }

  std::string scalar(const YAML::Node& n, const std::string& what) {
    if (!n.IsScalar()) {
      error(at(n), "'" + what + "' must be a single value");
      return "";
    }
    return substitute(n.Scalar(), at(n));
  }

  void parse_vars(const YAML::Node& vars, GraphSpec& g) {
    Scope& s = *s_;
    if (vars) {
      if (!vars.IsMap()) {
        error(at(vars), "'vars' must be a mapping of name: default value");
      } else {
        for (const auto& kv : vars) {
          if (kv.second.IsMap()) {
            parse_file_var(key(kv.first), kv.second);
            continue;
          }
          if (!kv.second.IsScalar()) {
            error(at(kv.second), "variable '" + key(kv.first) +
                                     "' must be a single value or {from: FILE, key: a.b.0}");
            continue;
          }
          s.vars[key(kv.first)] = kv.second.Scalar();
        }
      }
    }
    for (const auto& fv : s.file_vars) s.vars.erase(fv.name);
    s.declared = s.vars;
    for (const auto& fv : s.file_vars) s.declared[fv.name] = "";
    for (const auto& [k, o] : s.overrides) s.vars[k] = o.value;
    // Variables read from a file, once the plain ones (and overrides) are known: `from` may name
    // them. An overridden one is still looked up, to say when it contradicts the file.
    for (const auto& fv : s.file_vars) {
      const auto o = s.overrides.find(fv.name);
      if (o == s.overrides.end()) {
        resolve_file_var(fv, g);
      } else {
        note_contradiction(fv, o->second, g);
      }
    }
  }

  void parse_file_var(const std::string& name, const YAML::Node& m) {
    FileVar fv;
    fv.name = name;
    fv.where = at(m);
    for (const auto& kv : m) {
      const std::string k = key(kv.first);
      if (k != "from" && k != "key" && k != "default") {
        error(at(kv.first), "unknown key '" + k + "' in variable '" + name +
                                "' (expected from, key, default)");
      } else if (!kv.second.IsScalar()) {
        error(at(kv.second), "'" + k + "' of variable '" + name + "' must be a single value");
      }
    }
    s_->vars[name] = "";  // an error below is reported once, not again at every use
    if (!m["from"] || !m["key"]) {
      error(fv.where, "variable '" + name + "' read from a file needs 'from' (a YAML file) and " +
                          "'key' (a dotted path, e.g. cameras.down.position_body.2)");
      return;
    }
    if (!m["from"].IsScalar() || !m["key"].IsScalar()) return;
    fv.from = m["from"].Scalar();
    fv.key = m["key"].Scalar();
    if (m["default"] && m["default"].IsScalar()) {
      fv.fallback = m["default"].Scalar();
      fv.has_fallback = true;
    }
    s_->file_vars.push_back(fv);
  }

  // The value at `fv.key` in `fv.from`. Returns false with `problem` set ("" when the file does
  // not exist).
  bool lookup_file_var(const FileVar& fv, std::string& value, std::string& shown,
                       std::string& problem) {
    const std::filesystem::path given(substitute(fv.from, fv.where));
    shown = given.string();
    // As Context::resolve_path: from the working directory if it is there, else the file's folder.
    std::filesystem::path path = given;
    std::error_code ec;
    if (!given.is_absolute() && !std::filesystem::exists(given, ec) && !s_->file.empty()) {
      path = std::filesystem::path(s_->file).parent_path() / given;
    }
    if (!std::filesystem::exists(path, ec)) {
      problem = "";
      return false;
    }
    YAML::Node node;
    try {
      node = YAML::LoadFile(path.string());
    } catch (const YAML::Exception& e) {
      problem = "cannot read " + path.string() + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg;
      return false;
    }
    const std::string dotted = substitute(fv.key, fv.where);
    std::string walked;
    std::stringstream parts(dotted);
    for (std::string part; std::getline(parts, part, '.');) {
      walked += (walked.empty() ? "" : ".") + part;
      YAML::Node next;
      if (node.IsSequence()) {
        char* end = nullptr;
        const long k = std::strtol(part.c_str(), &end, 10);
        if (!part.empty() && *end == '\0' && k >= 0 && static_cast<std::size_t>(k) < node.size()) {
          next = node[static_cast<std::size_t>(k)];
        }
      } else if (node.IsMap()) {
        next = node[part];
      }
      if (!next || next.IsNull()) {
        problem = path.string() + " has no '" + walked + "'";
        return false;
      }
      node.reset(next);  // rebinds; `node = next` would overwrite the document's node
    }
    if (!node.IsScalar()) {
      problem = "'" + dotted + "' in " + path.string() + " is not a single value";
      return false;
    }
    value = node.Scalar();
    return true;
  }

  void resolve_file_var(const FileVar& fv, GraphSpec& g) {
    s_->vars[fv.name] = "";  // an error below is reported once, not again at every use
    const std::string full = s_->prefix + fv.name;
    const std::string hint = " (or give --var " + full + "=VALUE)";
    std::string value, shown, problem;
    if (lookup_file_var(fv, value, shown, problem)) {
      s_->vars[fv.name] = value;
      return;
    }
    if (!problem.empty()) {
      error(fv.where, "variable '" + fv.name + "': " + problem + hint);
    } else if (fv.has_fallback) {
      const std::string fallback = substitute(fv.fallback, fv.where);
      s_->vars[fv.name] = fallback;
      g.notes.push_back(fv.where.str() + ": note: variable '" + full + "': " + shown +
                        " does not exist, using the default '" + fallback + "'" + hint);
    } else {
      error(fv.where, "variable '" + fv.name + "' is read from " + shown +
                          ", which does not exist" + hint);
    }
  }

  // An override of a value the dataset states (the camera mounting) is what the user asked for,
  // but never silent: a different value is a note (`furrow run` and `furrow check` print it).
  void note_contradiction(const FileVar& fv, const Override& o, GraphSpec& g) {
    std::string value, shown, problem;
    if (!lookup_file_var(fv, value, shown, problem)) return;
    char* e1 = nullptr;
    char* e2 = nullptr;
    const double a = std::strtod(value.c_str(), &e1);
    const double b = std::strtod(o.value.c_str(), &e2);
    const bool numbers = !value.empty() && !o.value.empty() && *e1 == '\0' && *e2 == '\0';
    if (numbers ? a == b : value == o.value) return;
    g.notes.push_back(fv.where.str() + ": note: variable '" + s_->prefix + fv.name + "' is " +
                      o.value + " (" + o.origin + "), but " + shown + " says " + value + " at " +
                      substitute(fv.key, fv.where) + ": the file's value is overridden");
  }

  void check_unused_vars() {
    for (const auto& [k, v] : options_.vars) {
      if (consumed_vars_.count(k)) continue;
      std::string known, near;
      // `--var down_height` from before the chains were shared: did you mean down.camera.height?
      const std::string tail = k.substr(k.find_last_of("._") == std::string::npos ? 0 : k.find_last_of("._") + 1);
      for (const auto& name : all_vars_) {
        known += (known.empty() ? "" : ", ") + name;
        if (name.size() > tail.size() && name.compare(name.size() - tail.size() - 1, std::string::npos, "." + tail) == 0) {
          near += (near.empty() ? "" : ", ") + name;
        }
      }
      error({file_, 0, 0}, "--var '" + k + "' is not a variable of this graph" +
                               (near.empty() ? "" : "; did you mean " + near + "?") +
                               (known.empty() ? std::string(" (it has none)")
                                              : " (variables: " + known + ")"));
    }
  }

  // Replaces ${name} with its value; an unknown name is an error at `where`.
  std::string substitute(const std::string& text, const SourceLocation& where) {
    std::string out;
    std::size_t i = 0;
    while (i < text.size()) {
      if (text.compare(i, 2, "${") == 0) {
        const std::size_t end = text.find('}', i + 2);
        if (end == std::string::npos) {
          error(where, "unterminated '${' in '" + text + "'");
          return text;
        }
        const std::string name = text.substr(i + 2, end - i - 2);
        s_->used.insert(name);
        auto it = s_->vars.find(name);
        if (std::find(expanding_.begin(), expanding_.end(), name) != expanding_.end()) {
          std::string chain;
          for (const auto& v : expanding_) chain += v + " -> ";
          error(where, "variable '" + name + "' refers to itself: " + chain + name);
        } else if (it != s_->vars.end() && it->second.find("${") != std::string::npos) {
          // A variable's value may use the others ("${dataset}/calib/${camera}.yaml").
          expanding_.push_back(name);
          out += substitute(it->second, where);
          expanding_.pop_back();
        } else if (it == s_->vars.end()) {
          error(where, "unknown variable '${" + name + "}': define it under 'vars:'" +
                           (s_->prefix.empty() ? " or pass --var " + name + "=VALUE"
                                               : " of this subgraph, or pass it from the including "
                                                 "graph ('vars:' of the include)"));
        } else {
          out += it->second;
        }
        i = end + 1;
      } else {
        out += text[i++];
      }
    }
    return out;
  }

  ParamSetting setting(const YAML::Node& v) {
    ParamSetting s;
    s.where = at(v);
    if (v.IsScalar()) {
      s.raw = substitute(v.Scalar(), s.where);
      s.quoted = v.Tag() == "!";
    } else if (v.IsSequence()) {
      s.is_list = true;
      for (const auto& e : v) {
        if (!e.IsScalar()) {
          error(at(e), "list elements must be single values");
          continue;
        }
        s.items.push_back(substitute(e.Scalar(), at(e)));
      }
    } else if (v.IsNull()) {
      s.raw = "";
    } else {
      error(s.where, "a parameter value must be a single value or a list");
    }
    return s;
  }

  // The id of a node entry (or include), registered; "" after an error.
  std::string parse_id(const YAML::Node& n) {
    const std::string id = scalar(n["id"], "id");
    static const std::regex kId("[A-Za-z_][A-Za-z0-9_]*");
    // A frozen graph holds the dotted ids of expanded subgraphs ("down.flow"): they are plain
    // names joined by '.', allowed in the top graph only.
    static const std::regex kDotted("[A-Za-z_][A-Za-z0-9_]*(\\.[A-Za-z_][A-Za-z0-9_]*)*");
    const bool ok = std::regex_match(id, s_->prefix.empty() && !n["include"] ? kDotted : kId);
    if (!ok) {
      error(at(n["id"]), "node id '" + id +
                             "' must start with a letter or '_' and hold only letters, digits, '_'");
      return "";
    }
    if (!s_->prefix.empty() && id == "inputs") {
      error(at(n["id"]), "'inputs' names the subgraph's inputs ('from: inputs.NAME'); choose "
                         "another node id");
      return "";
    }
    const std::string full = s_->prefix + id;
    // A map, not a scan of the nodes so far: validation stays n log n (40 000-node graphs).
    if (const auto [it, inserted] = ids_.emplace(full, at(n["id"])); !inserted) {
      error(at(n["id"]), "duplicate node id '" + id + "' (first defined at " + it->second.str() + ")");
    }
    return full;
  }

  void parse_node(const YAML::Node& n, GraphSpec& g) {
    if (!n.IsMap()) {
      error(at(n), "a node entry must be a mapping with 'id' and 'type' (or 'include')");
      return;
    }
    if (n["include"]) {
      parse_include(n, g);
      return;
    }
    static const std::set<std::string> kKeys = {"id", "type", "params", "inputs", "input_policy",
                                                "doc"};
    for (const auto& kv : n) {
      const std::string name = key(kv.first);
      if (!kKeys.count(name)) {
        error(at(kv.first), "unknown key '" + name +
                                "' in node entry (expected: id, type, params, inputs, "
                                "input_policy, doc; or id, include, vars, inputs, params, doc)");
      }
    }
    NodeSpec spec;
    spec.where = at(n);
    if (!n["id"]) {
      error(at(n), "node entry without 'id'");
      return;
    }
    spec.where = at(n["id"]);
    spec.id = parse_id(n);
    if (spec.id.empty()) spec.id = s_->prefix + (n["id"].IsScalar() ? n["id"].Scalar() : "");
    if (!n["type"]) {
      error(at(n), "node '" + spec.id + "' has no 'type'");
    } else {
      spec.type = scalar(n["type"], "type");
      spec.type_where = at(n["type"]);
    }
    if (const YAML::Node p = n["input_policy"]) {
      const std::string v = scalar(p, "input_policy");
      if (v == "merge") spec.input_policy = InputPolicy::kMerge;
      else if (v == "sync") spec.input_policy = InputPolicy::kSync;
      else if (v == "latest") spec.input_policy = InputPolicy::kLatest;
      else error(at(p), "input_policy '" + v + "' is not one of: merge, sync, latest");
    }
    if (const YAML::Node params = n["params"]) {
      if (params.IsNull()) {
      } else if (!params.IsMap()) {
        error(at(params), "'params' of node '" + spec.id + "' must be a mapping name: value");
      } else {
        for (const auto& kv : params) {
          ParamSetting st = setting(kv.second);
          st.where = at(kv.first);  // the key's line: where a user looks for the parameter
          spec.params[key(kv.first)] = std::move(st);
        }
      }
    }
    if (const YAML::Node inputs = n["inputs"]) {
      if (inputs.IsNull()) {
      } else if (!inputs.IsMap()) {
        error(at(inputs), "'inputs' of node '" + spec.id + "' must be a mapping port: node.port");
      } else {
        for (const auto& kv : inputs) parse_edge(spec.id, kv.first, kv.second, g);
      }
    }
    node_index_[spec.id] = g.nodes.size();
    g.nodes.push_back(std::move(spec));
  }

  // `- id: down` `include: chains/camera.yaml` `vars: {...}` `inputs: {...}` `params: {...}`:
  // the subgraph's nodes join the graph as down.<id>, its outputs are down.<output>.
  void parse_include(const YAML::Node& n, GraphSpec& g) {
    static const std::set<std::string> kKeys = {"id", "include", "vars", "inputs", "params", "doc"};
    for (const auto& kv : n) {
      const std::string name = key(kv.first);
      if (!kKeys.count(name)) {
        error(at(kv.first), "unknown key '" + name + "' in an include entry (expected: id, "
                                "include, vars, inputs, params, doc)" +
                                (name == "type" ? "; a node entry has either 'type' or 'include'"
                                                : ""));
      }
    }
    if (!n["id"]) {
      error(at(n), "include entry without 'id' (its nodes are named ID.node)");
      return;
    }
    const std::string id = parse_id(n);
    if (id.empty()) return;
    const SourceLocation here = at(n["include"]);
    const std::string given = scalar(n["include"], "include");
    // Relative to the including file, as a C #include or a ROS 2 launch include.
    std::filesystem::path path(given);
    if (path.is_relative() && !s_->file.empty() && std::filesystem::exists(s_->file)) {
      path = std::filesystem::path(s_->file).parent_path() / path;
    }
    path = path.lexically_normal();
    std::error_code ec;
    const std::string canonical = std::filesystem::weakly_canonical(path, ec).string();
    if (std::find(stack_.begin(), stack_.end(), canonical) != stack_.end() ||
        (s_->prefix.empty() && !file_.empty() &&
         std::filesystem::weakly_canonical(file_, ec).string() == canonical)) {
      std::string chain;
      for (const auto& f : stack_) chain += f + " -> ";
      error(here, "include cycle: " + chain + canonical + " (a subgraph may not include itself)");
      return;
    }
    if (stack_.size() >= 16) {
      error(here, "includes nested more than 16 deep");
      return;
    }
    std::ifstream in(path);
    if (!in) {
      error(here, "cannot open subgraph file " + path.string() + " (a relative path is taken "
                  "from the including file's folder)");
      return;
    }
    std::stringstream text;
    text << in.rdbuf();
    Scope child;
    child.file = path.string();
    child.prefix = id + ".";
    child.included_from = here.str() + (s_->included_from.empty() ? "" : " <- " + s_->included_from);
    YAML::Node root;
    try {
      root = YAML::Load(text.str());
    } catch (const YAML::ParserException& ex) {
      error({child.file, ex.mark.line + 1, ex.mark.column + 1, child.included_from},
            "YAML syntax error: " + ex.msg);
      return;
    }
    // The include entry's own keys are read in the including scope.
    std::map<std::string, std::pair<std::string, SourceLocation>> bindings, values;
    read_mapping(n["inputs"], "inputs", bindings);
    read_mapping(n["vars"], "vars", values);
    // `vars: {camera.height: ...}` reaches a subgraph that this one includes, as --var does.
    for (const auto& [k, v] : values) {
      const Override o{v.first, "set at " + v.second.str()};
      if (k.find('.') == std::string::npos) {
        child.overrides[k] = o;
      } else {
        nested_vars_[child.prefix + k] = {o, v.second, false};
      }
    }
    for (auto& [k, nv] : nested_vars_) {
      if (k.size() > child.prefix.size() && k.compare(0, child.prefix.size(), child.prefix) == 0 &&
          k.find('.', child.prefix.size()) == std::string::npos) {
        child.overrides[k.substr(child.prefix.size())] = nv.value;
        nv.taken = true;
      }
    }
    for (const auto& [k, v] : options_.vars) {
      if (k.size() > child.prefix.size() && k.compare(0, child.prefix.size(), child.prefix) == 0 &&
          k.find('.', child.prefix.size()) == std::string::npos) {
        child.overrides[k.substr(child.prefix.size())] = {v, "--var"};
      }
    }
    std::map<std::string, ParamSetting> params;
    if (const YAML::Node p = n["params"]; p && !p.IsNull()) {
      if (!p.IsMap()) {
        error(at(p), "'params' of include '" + id + "' must be a mapping node.param: value");
      } else {
        for (const auto& kv : p) {
          ParamSetting st = setting(kv.second);
          st.where = at(kv.first);
          params[key(kv.first)] = std::move(st);
        }
      }
    }
    const std::string parent_prefix = s_->prefix;
    instances_[id].file = child.file;
    g.subgraphs[id] = child.file;
    Scope* parent = s_;
    s_ = &child;
    stack_.push_back(canonical);
    collect_duplicate_keys(root, child.file, diags_);
    for (std::size_t i = diags_.size(); i-- > 0 && diags_[i].where.file == child.file;) {
      diags_[i].where.included_from = child.included_from;
    }
    if (!root.IsMap()) {
      error(at(root), "a subgraph file must be a mapping with 'nodes', and 'inputs', 'outputs', "
                      "'vars' as needed");
    } else {
      parse_body(root, g);
    }
    stack_.pop_back();
    s_ = parent;
    const Instance& inst = instances_[id];
    const std::string what = "subgraph '" + id + "' (" + child.file + ")";
    for (const auto& [k, v] : values) {
      if (k.find('.') != std::string::npos) {
        const auto nv = nested_vars_.find(child.prefix + k);
        if (nv != nested_vars_.end() && !(nv->second.taken && declared_full_.count(nv->first))) {
          std::string known;
          for (const auto& name : all_vars_) {
            if (name.compare(0, child.prefix.size(), child.prefix) == 0 &&
                name.find('.', child.prefix.size()) != std::string::npos) {
              known += (known.empty() ? "" : ", ") + name.substr(child.prefix.size());
            }
          }
          error(v.second, "'" + k + "' is not a variable of a subgraph included by " + what +
                              (known.empty() ? "" : " (variables: " + known + ")"));
        }
        continue;
      }
      if (!child.declared.count(k)) {
        std::string known;
        for (const auto& [name, d] : child.declared) known += (known.empty() ? "" : ", ") + name;
        error(v.second, what + " has no variable '" + k + "'" +
                            (known.empty() ? " (it has none)" : " (variables: " + known + ")"));
      }
    }
    for (const auto& [k, v] : bindings) {
      if (std::find(inst.inputs.begin(), inst.inputs.end(), k) == inst.inputs.end()) {
        error(v.second, what + " has no input '" + k + "' (inputs: " + join(inst.inputs) + ")");
        continue;
      }
      aliases_[child.prefix + "inputs." + k] = parent_prefix + v.first;
    }
    for (const auto& name : inst.inputs) {
      if (!bindings.count(name) && !inst.optional.count(name)) {
        error(at(n["id"]), "input '" + name + "' of " + what + " is not connected: give it "
                           "under 'inputs:' of the include");
      }
    }
    for (auto& [k, st] : params) {
      const std::size_t dot = k.rfind('.');
      const auto it = dot == std::string::npos ? node_index_.end()
                                               : node_index_.find(child.prefix + k.substr(0, dot));
      if (it == node_index_.end()) {
        error(st.where, "'" + k + "' is not node.param of a node in " + what);
        continue;
      }
      g.nodes[it->second].params[k.substr(dot + 1)] = std::move(st);
    }
  }

  void read_mapping(const YAML::Node& m, const std::string& what,
                    std::map<std::string, std::pair<std::string, SourceLocation>>& out) {
    if (!m || m.IsNull()) return;
    if (!m.IsMap()) {
      error(at(m), "'" + what + "' of an include must be a mapping name: value");
      return;
    }
    for (const auto& kv : m) out[key(kv.first)] = {scalar(kv.second, what + "." + key(kv.first)), at(kv.second)};
  }

  static std::string join(const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
    return s.empty() ? "none" : s;
  }

  void parse_edge(const std::string& to_node, const YAML::Node& key, const YAML::Node& value,
                  GraphSpec& g) {
    EdgeSpec e;
    e.to_node = to_node;
    e.to_port = this->key(key);
    e.where = at(value);
    std::string from;
    if (value.IsScalar()) {
      from = substitute(value.Scalar(), at(value));
    } else if (value.IsMap()) {
      static const std::set<std::string> kKeys = {"from", "queue", "capacity", "feedback"};
      for (const auto& kv : value) {
        const std::string k = this->key(kv.first);
        if (!kKeys.count(k)) {
          error(at(kv.first), "unknown key '" + k + "' in input '" + e.to_port +
                                  "' (expected: from, queue, capacity, feedback)");
        }
      }
      if (!value["from"]) {
        error(at(value), "input '" + e.to_port + "' of node '" + to_node + "' needs 'from: node.port'");
        return;
      }
      from = scalar(value["from"], "from");
      if (const YAML::Node q = value["queue"]) {
        const std::string v = scalar(q, "queue");
        if (v == "fifo") e.queue = QueuePolicy::kFifo;
        else if (v == "latest") {
          e.queue = QueuePolicy::kLatest;
          e.capacity = 1;
        } else error(at(q), "queue '" + v + "' is not one of: fifo, latest");
      }
      if (const YAML::Node c = value["capacity"]) {
        const std::string v = scalar(c, "capacity");
        char* end = nullptr;
        const long long cap = std::strtoll(v.c_str(), &end, 10);
        if (v.empty() || *end != '\0' || cap < 1 || cap > 1'000'000) {
          error(at(c), "capacity must be an integer in [1, 1000000], got '" + v + "'");
        } else {
          e.capacity = static_cast<std::size_t>(cap);
        }
      }
      if (const YAML::Node f = value["feedback"]) {
        const std::string v = scalar(f, "feedback");
        if (v == "true") e.feedback = true;
        else if (v == "false") e.feedback = false;
        else error(at(f), "feedback must be true or false, got '" + v + "'");
      }
    } else {
      error(at(value), "input '" + e.to_port + "' must be 'node.port' or a mapping with 'from'");
      return;
    }
    const std::size_t dot = from.rfind('.');
    if (dot == std::string::npos || dot == 0 || dot + 1 == from.size() || from.front() == '.') {
      error(at(value), "input '" + e.to_port + "' of node '" + to_node + "': expected 'node.port', got '" +
                           from + "'");
      return;
    }
    // Split once every include is known (an output may be used before its include is listed).
    e.from_node = s_->prefix + from;
    g.edges.push_back(std::move(e));
  }

  // Follows subgraph outputs and inputs to the node port they stand for, then splits node.port.
  void resolve_edges(GraphSpec& g) {
    std::vector<EdgeSpec> edges;
    edges.reserve(g.edges.size());
    for (EdgeSpec& e : g.edges) {
      std::string from = std::move(e.from_node);
      bool dropped = false;
      for (int hops = 0; hops < 64; ++hops) {
        const auto it = aliases_.find(from);
        if (it == aliases_.end()) break;
        from = it->second;
      }
      const std::size_t dot = from.rfind('.');
      e.from_node = from.substr(0, dot);
      e.from_port = from.substr(dot + 1);
      if (const auto inst = instances_.find(e.from_node); inst != instances_.end()) {
        error(e.where, "subgraph '" + e.from_node + "' (" + inst->second.file + ") has no output '" +
                           e.from_port + "' (outputs: " + join(inst->second.outputs) + ")");
        dropped = true;
      } else if (e.from_node.size() > 7 &&
                 e.from_node.compare(e.from_node.size() - 7, 7, ".inputs") == 0) {
        const auto in = instances_.find(e.from_node.substr(0, e.from_node.size() - 7));
        if (in != instances_.end()) {
          // Declared but unbound inputs were reported at the include.
          if (std::find(in->second.inputs.begin(), in->second.inputs.end(), e.from_port) ==
              in->second.inputs.end()) {
            error(e.where, "this subgraph has no input '" + e.from_port + "' (declared under "
                           "'inputs:': " + join(in->second.inputs) + ")");
          }
          dropped = true;
        }
      }
      if (!dropped) edges.push_back(std::move(e));
    }
    g.edges = std::move(edges);
  }

  void apply_sets(GraphSpec& g) {
    for (const std::string& s : options_.sets) {
      const SourceLocation where{"--set " + s, 0, 0};
      const std::size_t eq = s.find('=');
      const std::size_t dot = eq == std::string::npos ? std::string::npos : s.rfind('.', eq);
      if (eq == std::string::npos || dot == std::string::npos || dot == 0 || dot + 1 == eq) {
        error(where, "expected --set node.param=value");
        continue;
      }
      const std::string node = s.substr(0, dot);
      const std::string param = s.substr(dot + 1, eq - dot - 1);
      const std::string value = s.substr(eq + 1);
      auto it = node_index_.find(node);
      if (it == node_index_.end()) {
        const auto inst = instances_.find(node);
        error(where, inst == instances_.end()
                         ? "no node '" + node + "' in this graph"
                         : "'" + node + "' is a subgraph (" + inst->second.file +
                               "): name one of its nodes, --set " + node + ".NODE." + param + "=...");
        continue;
      }
      YAML::Node parsed;
      try {
        parsed = YAML::Load(value);
      } catch (const YAML::Exception& ex) {
        error(where, std::string("value is not valid YAML: ") + ex.msg);
        continue;
      }
      ParamSetting st;
      if (parsed.IsSequence()) {
        st.is_list = true;
        for (const auto& e : parsed) st.items.push_back(e.IsScalar() ? e.Scalar() : "");
      } else {
        st.raw = value;
      }
      st.where = where;
      g.nodes[it->second].params[param] = st;
    }
  }

  std::string file_;
  const GraphOptions& options_;
  Scope* s_ = nullptr;
  std::vector<Diagnostic> diags_;
  std::set<std::string> consumed_vars_;
  std::vector<std::string> all_vars_;
  std::map<std::string, SourceLocation> ids_;
  std::map<std::string, std::size_t> node_index_;
  std::map<std::string, Instance> instances_;
  std::map<std::string, std::string> aliases_;  // "down.flow" -> "down.project.flow"
  std::vector<std::string> stack_;  // canonical paths of the files being included
  std::vector<std::string> expanding_;  // variables being substituted into each other
  struct NestedVar {
    Override value;
    SourceLocation where;
    bool taken = false;  // a subgraph of that name was included
  };
  std::map<std::string, NestedVar> nested_vars_;  // "down.camera.height" from an include's vars:
  std::set<std::string> declared_full_;
};

GraphSpec parse_root(const std::string& text, const std::string& file, const GraphOptions& options) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& ex) {
    throw error_at(file, ex.mark.line + 1, ex.mark.column + 1, "YAML syntax error: " + ex.msg);
  } catch (const YAML::Exception& ex) {
    throw error_at(file, 0, 0, std::string("YAML error: ") + ex.what());
  }
  try {
    return Parser(file, options).parse(root);
  } catch (const YAML::Exception& ex) {  // backstop: a node shape the parser did not expect
    throw error_at(file, ex.mark.line + 1, ex.mark.column + 1, std::string("YAML error: ") + ex.msg);
  }
}

// ---- parameter conversion -------------------------------------------------------------------

bool parse_int(const std::string& s, std::int64_t& out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(s.c_str(), &end, 0);
  if (errno != 0 || *end != '\0') return false;
  out = v;
  return true;
}
bool parse_double(const std::string& s, double& out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (errno != 0 || *end != '\0' || !std::isfinite(v)) return false;
  out = v;
  return true;
}

std::optional<ParamValue> convert(const ParamInfo& info, const ParamSetting& s, std::string& err) {
  auto scalar_expected = [&]() -> std::optional<ParamValue> {
    err = std::string("expected ") + to_string(info.type) + ", got a list";
    return std::nullopt;
  };
  auto list_expected = [&]() -> std::optional<ParamValue> {
    err = std::string("expected ") + to_string(info.type) + " written as [a, b, ...], got '" +
          s.raw + "'";
    return std::nullopt;
  };
  switch (info.type) {
    case ParamType::kBool:
      if (s.is_list) return scalar_expected();
      if (s.raw == "true" || s.raw == "True" || s.raw == "TRUE") return ParamValue(true);
      if (s.raw == "false" || s.raw == "False" || s.raw == "FALSE") return ParamValue(false);
      err = "expected bool (true or false), got '" + s.raw + "'";
      return std::nullopt;
    case ParamType::kInt: {
      if (s.is_list) return scalar_expected();
      std::int64_t v;
      if (!parse_int(s.raw, v)) {
        err = "expected int, got '" + s.raw + "'";
        return std::nullopt;
      }
      return ParamValue(v);
    }
    case ParamType::kDouble: {
      if (s.is_list) return scalar_expected();
      double v;
      if (!parse_double(s.raw, v)) {
        err = "expected double (a finite number), got '" + s.raw + "'";
        return std::nullopt;
      }
      return ParamValue(v);
    }
    case ParamType::kString:
      if (s.is_list) return scalar_expected();
      return ParamValue(s.raw);
    case ParamType::kDoubleList: {
      if (!s.is_list) return list_expected();
      std::vector<double> v;
      for (const auto& item : s.items) {
        double d;
        if (!parse_double(item, d)) {
          err = "expected a list of numbers, element '" + item + "' is not one";
          return std::nullopt;
        }
        v.push_back(d);
      }
      return ParamValue(v);
    }
    case ParamType::kIntList: {
      if (!s.is_list) return list_expected();
      std::vector<std::int64_t> v;
      for (const auto& item : s.items) {
        std::int64_t i;
        if (!parse_int(item, i)) {
          err = "expected a list of integers, element '" + item + "' is not one";
          return std::nullopt;
        }
        v.push_back(i);
      }
      return ParamValue(v);
    }
    case ParamType::kStringList:
      if (!s.is_list) return list_expected();
      return ParamValue(s.items);
  }
  return std::nullopt;
}

std::string known_params(const ContractInfo& c) {
  std::string s;
  for (const auto& p : c.params) s += (s.empty() ? "" : ", ") + p.name;
  return s.empty() ? "(none)" : s;
}

// Fills a Params object from settings; appends diagnostics for every bad key.
std::shared_ptr<void> fill_params(const NodeTypeInfo& type, const std::string& node_id,
                                  const std::map<std::string, ParamSetting>& settings,
                                  const SourceLocation& node_where, std::vector<Diagnostic>& diags,
                                  std::map<std::string, ParamValue>& values) {
  const ContractInfo& c = type.contract;
  std::shared_ptr<void> params = type.make_params();
  const std::string who = "node '" + node_id + "' (" + c.type_name + ")";
  for (const auto& [name, s] : settings) {
    const ParamInfo* info = c.param(name);
    if (!info) {
      std::string msg = "unknown parameter '" + name + "' for " + who;
      std::string best;
      std::size_t best_d = 3;
      for (const auto& p : c.params) {
        const std::size_t d = edit_distance(name, p.name);
        if (d < best_d) {
          best_d = d;
          best = p.name;
        }
      }
      if (!best.empty()) msg += "; did you mean '" + best + "'?";
      msg += " (known parameters: " + known_params(c) + ")";
      diags.push_back({s.where, msg});
      continue;
    }
    std::string err;
    auto v = convert(*info, s, err);
    if (!v) {
      diags.push_back({s.where, "parameter '" + name + "' of " + who + ": " + err});
      continue;
    }
    err = check_param_value(*info, *v);
    if (!err.empty()) {
      diags.push_back({s.where, "parameter '" + name + "' of " + who + ": " + err});
      continue;
    }
    info->assign(params.get(), *v);
    values[name] = *v;
  }
  for (const auto& p : c.params) {
    if (settings.count(p.name)) continue;
    if (p.required) {
      diags.push_back({node_where, "missing required parameter '" + p.name + "' for " + who +
                                       " (" + p.doc + ")"});
    }
    values[p.name] = p.default_value;
  }
  return params;
}

// The message type of each output of a node: the contract's, or for a port declared with
// Contract::output_typed_by the value of its string parameter. Appends a diagnostic when that
// value cannot be a type; an already reported bad or missing value yields "" silently.
std::vector<std::string> resolve_output_types(const ContractInfo& c, const NodeSpec& n,
                                              const std::map<std::string, ParamValue>& values,
                                              std::vector<Diagnostic>& diags) {
  std::vector<std::string> types;
  for (const PortInfo& port : c.outputs) {
    if (port.type_param.empty()) {
      types.push_back(port.type);
      continue;
    }
    types.emplace_back();
    const std::string who = "output '" + port.name + "' of node '" + n.id + "' (" + c.type_name + ")";
    const ParamInfo* info = c.param(port.type_param);
    if (!info || info->type != ParamType::kString) {
      diags.push_back({n.type_where, who + " takes its message type from parameter '" +
                                         port.type_param + "', which is not a string parameter "
                                         "of the type (a bug in the node's contract)"});
      continue;
    }
    const auto given = n.params.find(port.type_param);
    const SourceLocation where = given != n.params.end() ? given->second.where : n.where;
    const auto v = values.find(port.type_param);
    if (v == values.end()) continue;  // an invalid value, already reported
    const std::string& name = std::get<std::string>(v->second);
    if (name.empty()) {
      if (!(info->required && given == n.params.end())) {  // a missing required one is reported
        diags.push_back({where, "parameter '" + port.type_param + "' must name the message type of " + who});
      }
      continue;
    }
    if (name == message_type_name<AnyMessage>()) {
      diags.push_back({where, "parameter '" + port.type_param + "' of node '" + n.id +
                                  "' must name a concrete message type, not 'Any'"});
      continue;
    }
    types.back() = name;
  }
  return types;
}

// For a type with NodeTypeInfo::specialize: fills the parameters its own contract declares (the
// others belong to the specialized type), then asks it for the node's type. nullptr after a
// diagnostic.
std::shared_ptr<const RegisteredType> specialize_type(const std::shared_ptr<const RegisteredType>& t,
                                                      const NodeSpec& n, const GraphSpec& spec,
                                                      std::vector<Diagnostic>& diags) {
  const ContractInfo& c = t->info->contract;
  std::map<std::string, ParamSetting> own;
  for (const auto& [name, s] : n.params) {
    if (c.param(name)) own.emplace(name, s);
  }
  const std::size_t before = diags.size();
  std::map<std::string, ParamValue> values;
  fill_params(*t->info, n.id, own, n.where, diags, values);
  if (diags.size() != before) return nullptr;
  std::shared_ptr<const NodeTypeInfo> info;
  try {
    const std::filesystem::path dir = spec.file.empty()
                                          ? std::filesystem::current_path()
                                          : std::filesystem::absolute(spec.file).parent_path();
    info = t->info->specialize(values, dir);
  } catch (const std::exception& e) {
    diags.push_back({n.type_where, "node '" + n.id + "' (" + c.type_name + "): " + e.what()});
    return nullptr;
  }
  if (!info) {
    diags.push_back({n.type_where, "node '" + n.id + "' (" + c.type_name + "): no type"});
    return nullptr;
  }
  auto r = std::make_shared<RegisteredType>();
  r->info = info.get();
  r->owned = info;
  r->plugin_path = t->plugin_path;
  r->plugin_name = t->plugin_name;
  r->library = t->library;  // the specialized type's code lives in the same library
  return r;
}

}  // namespace

GraphSpec parse_graph_file(const std::filesystem::path& file, const GraphOptions& options) {
  std::ifstream in(file);
  if (!in) throw error_at(file.string(), 0, 0, "cannot open graph file");
  std::stringstream ss;
  ss << in.rdbuf();
  GraphSpec g = parse_root(ss.str(), file.string(), options);
  g.file = file;
  return g;
}

GraphSpec parse_graph_string(const std::string& yaml, const std::string& name,
                             const GraphOptions& options) {
  return parse_root(yaml, name, options);
}

std::shared_ptr<void> make_params_from_yaml(const NodeTypeInfo& type, const std::string& yaml,
                                            const std::string& origin,
                                            std::map<std::string, ParamValue>* values) {
  std::map<std::string, ParamSetting> settings;
  std::vector<Diagnostic> diags;
  if (!yaml.empty()) {
    YAML::Node root;
    try {
      root = YAML::Load(yaml);
    } catch (const YAML::ParserException& ex) {
      throw error_at(origin, ex.mark.line + 1, ex.mark.column + 1, "YAML syntax error: " + ex.msg);
    }
    if (!root.IsNull()) {
      if (!root.IsMap()) throw error_at(origin, 1, 1, "params must be a mapping");
      // Reuse the graph parser's handling of values by wrapping the snippet in a one-node graph.
      YAML::Node graph;
      YAML::Node node;
      node["id"] = "harness";
      node["type"] = type.contract.type_name;
      node["params"] = root;
      graph["nodes"].push_back(node);
      try {
        GraphSpec g = Parser(origin, GraphOptions{}).parse(graph);
        settings = g.nodes.at(0).params;
      } catch (const YAML::Exception& ex) {
        throw error_at(origin, ex.mark.line + 1, ex.mark.column + 1, std::string("YAML error: ") + ex.msg);
      }
    }
  }
  std::map<std::string, ParamValue> local;
  auto params = fill_params(type, "harness", settings, {origin, 0, 0}, diags, values ? *values : local);
  if (!diags.empty()) throw GraphError(diags);
  return params;
}

ValidatedGraph validate_graph(const GraphSpec& spec, const NodeRegistry& registry) {
  std::vector<Diagnostic> diags;
  ValidatedGraph vg;
  vg.spec = spec;
  std::map<std::string, int> index;
  for (const NodeSpec& n : spec.nodes) {
    ValidatedNode vn;
    vn.id = n.id;
    vn.where = n.where;
    index[n.id] = static_cast<int>(vg.nodes.size());
    std::shared_ptr<const RegisteredType> t = registry.find_shared(n.type);
    if (!t) {
      std::string msg = "unknown node type '" + n.type + "' for node '" + n.id + "'";
      auto near = registry.near_matches(n.type);
      if (!near.empty()) {
        msg += "; did you mean: ";
        for (std::size_t i = 0; i < near.size(); ++i) msg += (i ? ", " : "") + near[i];
      }
      msg += " ('furrow nodes' lists every type found";
      if (!registry.errors().empty()) {
        msg += "; " + std::to_string(registry.errors().size()) + " plugin file(s) failed to load";
      }
      msg += ")";
      diags.push_back({n.type_where, msg});
    } else if (!t->also_found_in.empty()) {
      std::string msg = "node type '" + n.type + "' is registered by more than one plugin: " +
                        t->plugin_path;
      for (const auto& p : t->also_found_in) msg += ", " + p;
      diags.push_back({n.type_where, msg + "; remove one from the plugin path"});
    } else {
      if (t->info->specialize) t = specialize_type(t, n, spec, diags);
      if (!t) {
        vg.nodes.push_back(std::move(vn));
        continue;
      }
      vn.type = t;
      vn.input_policy = n.input_policy.value_or(t->info->contract.input_policy);
      vn.params = fill_params(*t->info, n.id, n.params, n.where, diags, vn.values);
      vn.output_types = resolve_output_types(t->info->contract, n, vn.values, diags);
    }
    vg.nodes.push_back(std::move(vn));
  }

  // How often each input is wired (counted once, not per edge: linear in the edges).
  std::map<std::pair<std::string, std::string>, int> wirings;
  for (const EdgeSpec& e : spec.edges) ++wirings[{e.to_node, e.to_port}];
  std::vector<std::vector<bool>> wired(vg.nodes.size());
  for (std::size_t i = 0; i < vg.nodes.size(); ++i) {
    if (vg.nodes[i].type) wired[i].assign(vg.nodes[i].type->info->contract.inputs.size(), false);
  }
  for (const EdgeSpec& e : spec.edges) {
    const int to = index.at(e.to_node);
    auto from_it = index.find(e.from_node);
    const ValidatedNode& dst = vg.nodes[to];
    if (from_it == index.end()) {
      diags.push_back({e.where, "input '" + e.to_port + "' of node '" + e.to_node +
                                    "' is wired to missing node '" + e.from_node + "'"});
      continue;
    }
    const int from = from_it->second;
    const ValidatedNode& src = vg.nodes[from];
    if (!dst.type) continue;  // already reported
    if (!src.type) {
      // Unknown source type, already reported: count the input as wired so the error does not
      // cascade into a "missing required input".
      const int p = dst.type->info->contract.input_index(std::string_view(e.to_port));
      if (p >= 0) wired[to][p] = true;
      continue;
    }
    const ContractInfo& dc = dst.type->info->contract;
    const ContractInfo& sc = src.type->info->contract;
    const int to_port = dc.input_index(std::string_view(e.to_port));
    if (to_port < 0) {
      std::string names;
      for (const auto& p : dc.inputs) names += (names.empty() ? "" : ", ") + p.name;
      diags.push_back({e.where, "node '" + e.to_node + "' (" + dc.type_name + ") has no input '" +
                                    e.to_port + "'; inputs: " + (names.empty() ? "(none)" : names)});
      continue;
    }
    const int from_port = sc.output_index(std::string_view(e.from_port));
    wired[to][to_port] = true;  // even if the rest is wrong: no cascading "missing input"
    if (from_port < 0) {
      std::string names;
      for (const auto& p : sc.outputs) names += (names.empty() ? "" : ", ") + p.name;
      diags.push_back({e.where, "node '" + e.from_node + "' (" + sc.type_name + ") has no output '" +
                                    e.from_port + "'; outputs: " + (names.empty() ? "(none)" : names)});
      continue;
    }
    const std::string& out_type = src.output_types[from_port];
    const std::string& in_type = dc.inputs[to_port].type;
    // out_type "" is a parameter-typed output whose parameter was already reported as invalid.
    if (in_type != "Any" && !out_type.empty() && out_type != in_type) {
      // The one pair of types that differ only in unit: say which node converts.
      const bool px_to_m = out_type == "FlowField" && in_type == "GroundFlow";
      const bool m_to_px = out_type == "GroundFlow" && in_type == "FlowField";
      diags.push_back({e.where, "port type mismatch: " + e.from_node + "." + e.from_port + " is " +
                                    out_type + " but " + e.to_node + "." + e.to_port + " expects " +
                                    in_type +
                                    (px_to_m   ? " (pixels, not metres: vo.ground_projection "
                                                 "converts them)"
                                     : m_to_px ? " (metres, not pixels: take the flow from before "
                                                 "vo.ground_projection)"
                                               : "")});
      continue;
    }
    if (wirings[{e.to_node, e.to_port}] > 1) {
      diags.push_back({e.where, "input '" + e.to_port + "' of node '" + e.to_node +
                                    "' is wired twice"});
      continue;
    }
    if (dc.kind == NodeKind::kSource && !e.feedback) {
      diags.push_back({e.where, "input '" + e.to_port + "' of source node '" + e.to_node +
                                    "' must be a feedback edge ({from: ..., feedback: true}): "
                                    "sources are driven by time, not by their inputs"});
      continue;
    }
    wired[to][to_port] = true;
    ValidatedEdge ve;
    ve.from = from;
    ve.from_port = from_port;
    ve.to = to;
    ve.to_port = to_port;
    ve.feedback = e.feedback;
    ve.queue = e.queue;
    ve.capacity = e.capacity;
    vg.edges.push_back(ve);
  }
  for (std::size_t i = 0; i < vg.nodes.size(); ++i) {
    const ValidatedNode& n = vg.nodes[i];
    if (!n.type) continue;
    const ContractInfo& c = n.type->info->contract;
    bool any = false;
    for (std::size_t p = 0; p < c.inputs.size(); ++p) {
      any = any || wired[i][p];
      if (!wired[i][p] && !c.inputs[p].optional && c.kind != NodeKind::kSource) {
        diags.push_back({n.where, "missing required input '" + c.inputs[p].name + "' (" +
                                      c.inputs[p].type + ") of node '" + n.id + "' (" +
                                      c.type_name + ")"});
      }
    }
    if (c.kind != NodeKind::kSource && !c.inputs.empty() && !any &&
        std::all_of(c.inputs.begin(), c.inputs.end(), [](const PortInfo& p) { return p.optional; })) {
      diags.push_back({n.where, "node '" + n.id + "' has none of its inputs connected and would never run"});
    }
    if (c.kind != NodeKind::kSource && c.inputs.empty()) {
      diags.push_back({n.where, "node type '" + c.type_name + "' has no inputs and is not a source"});
    }
  }

  // Topological order over forward edges; what is left is on a cycle.
  const std::size_t n = vg.nodes.size();
  std::vector<int> indeg(n, 0);
  std::vector<std::vector<int>> succ(n);
  for (const auto& e : vg.edges) {
    if (e.feedback) continue;
    succ[e.from].push_back(e.to);
    ++indeg[e.to];
  }
  std::vector<int> ready;
  for (std::size_t i = 0; i < n; ++i) {
    if (indeg[i] == 0) ready.push_back(static_cast<int>(i));
  }
  std::size_t head = 0;
  while (head < ready.size()) {
    const int u = ready[head++];
    vg.topo_order.push_back(u);
    for (int v : succ[u]) {
      if (--indeg[v] == 0) ready.push_back(v);
    }
  }
  if (vg.topo_order.size() != n) {
    // Walk one cycle to name it. Every node left with in-degree > 0 has a predecessor that is
    // left too, so walking predecessors always closes a cycle (successors may lead out of it).
    std::vector<std::vector<int>> pred(n);
    for (const auto& e : vg.edges) {
      if (!e.feedback) pred[e.to].push_back(e.from);
    }
    int start = -1;
    for (std::size_t i = 0; i < n; ++i) {
      if (indeg[i] > 0) {
        start = static_cast<int>(i);
        break;
      }
    }
    std::vector<int> path;
    std::vector<int> seen(n, -1);
    int u = start;
    while (seen[u] < 0) {
      seen[u] = static_cast<int>(path.size());
      path.push_back(u);
      int prev = -1;
      for (int v : pred[u]) {
        if (indeg[v] > 0) {
          prev = v;
          break;
        }
      }
      u = prev;
    }
    // path holds u ... back to u in predecessor order: print it forwards.
    std::vector<int> cycle(path.begin() + seen[u], path.end());
    std::reverse(cycle.begin(), cycle.end());
    std::string cyc;
    for (int k : cycle) cyc += vg.nodes[k].id + " -> ";
    cyc += vg.nodes[cycle.front()].id;
    diags.push_back({vg.nodes[cycle.front()].where, "cycle without a declared feedback edge: " + cyc +
                                            "; mark one of its inputs with 'feedback: true'"});
  }
  if (!diags.empty()) throw GraphError(diags);
  return vg;
}

std::string to_dot(const ValidatedGraph& g) {
  auto esc = [](const std::string& s) {
    std::string o;
    for (char c : s) {
      if (c == '"' || c == '\\') o += '\\';
      o += c;
    }
    return o;
  };
  std::ostringstream os;
  os << "digraph \"" << esc(g.spec.name.empty() ? "furrow" : g.spec.name) << "\" {\n";
  os << "  rankdir=LR;\n  node [shape=box, style=rounded, fontname=\"Helvetica\"];\n";
  // One cluster per subgraph, nested as the includes are; a node belongs to the include its id
  // is prefixed with.
  const auto owner = [&](const std::string& id) {
    const std::size_t dot = id.rfind('.');
    const std::string p = dot == std::string::npos ? "" : id.substr(0, dot);
    return g.spec.subgraphs.count(p) ? p : std::string();
  };
  std::map<std::string, std::vector<std::string>> children;  // include -> includes inside it
  for (const auto& [id, file] : g.spec.subgraphs) children[owner(id)].push_back(id);
  std::map<std::string, std::vector<const ValidatedNode*>> members;
  for (const auto& n : g.nodes) members[owner(n.id)].push_back(&n);
  const std::function<void(const std::string&, const std::string&)> emit =
      [&](const std::string& scope, const std::string& indent) {
        for (const ValidatedNode* n : members[scope]) {
          const ContractInfo& c = n->type->info->contract;
          os << indent << "\"" << esc(n->id) << "\" [label=\""
             << esc(scope.empty() ? n->id : n->id.substr(scope.size() + 1)) << "\\n"
             << esc(c.type_name) << "\"";
          if (c.kind == NodeKind::kSource) os << ", shape=cds";
          os << "];\n";
        }
        for (const std::string& sub : children[scope]) {
          os << indent << "subgraph \"cluster_" << esc(sub) << "\" {\n"
             << indent << "  label=\"" << esc(sub) << " ("
             << esc(std::filesystem::path(g.spec.subgraphs.at(sub)).filename().string())
             << ")\"; style=dashed;\n";
          emit(sub, indent + "  ");
          os << indent << "}\n";
        }
      };
  emit("", "  ");
  for (const auto& e : g.edges) {
    const ContractInfo& sc = g.nodes[e.from].type->info->contract;
    const ContractInfo& dc = g.nodes[e.to].type->info->contract;
    os << "  \"" << esc(g.nodes[e.from].id) << "\" -> \"" << esc(g.nodes[e.to].id) << "\" [label=\""
       << esc(sc.outputs[e.from_port].name) << " -> " << esc(dc.inputs[e.to_port].name) << "\\n"
       << esc(g.nodes[e.from].output_types[e.from_port]) << "\"";
    if (e.feedback) os << ", style=dashed, constraint=false";
    if (e.queue == QueuePolicy::kLatest) os << ", arrowhead=onormal";
    os << "];\n";
  }
  os << "}\n";
  return os.str();
}

}  // namespace furrow
