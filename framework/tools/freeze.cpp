// SPDX-License-Identifier: Apache-2.0
#include "freeze.hpp"

#include <yaml-cpp/yaml.h>

#include <ctime>
#include <filesystem>
#include <sstream>

#include "furrow/version.hpp"

namespace furrow::cli {
namespace {

namespace fs = std::filesystem;

// The rule of Context::resolve_path, applied at freeze time: a relative path that does not exist
// from the working directory (nor has an existing parent there) but does from the graph's folder
// is made absolute, so the frozen file no longer depends on where it is stored.
std::string pin_path(const std::string& value, const fs::path& graph_dir) {
  if (value.empty() || graph_dir.empty()) return value;
  const fs::path p(value);
  if (p.is_absolute()) return value;
  std::error_code ec;
  if (fs::exists(p, ec)) return value;
  if (p.has_parent_path() && fs::is_directory(p.parent_path(), ec)) return value;
  const fs::path in_graph_dir = graph_dir / p;
  if (fs::exists(in_graph_dir, ec) ||
      (p.has_parent_path() && fs::is_directory(in_graph_dir.parent_path(), ec))) {
    return fs::absolute(in_graph_dir, ec).lexically_normal().string();
  }
  return value;
}

void emit_value(YAML::Emitter& out, const ParamValue& v, const fs::path& graph_dir) {
  if (const auto* b = std::get_if<bool>(&v)) {
    out << (*b ? "true" : "false");
  } else if (const auto* i = std::get_if<std::int64_t>(&v)) {
    out << *i;
  } else if (const auto* d = std::get_if<double>(&v)) {
    out << *d;
  } else if (const auto* s = std::get_if<std::string>(&v)) {
    out << YAML::DoubleQuoted << pin_path(*s, graph_dir);
  } else if (const auto* dl = std::get_if<std::vector<double>>(&v)) {
    out << YAML::Flow << YAML::BeginSeq;
    for (double x : *dl) out << x;
    out << YAML::EndSeq;
  } else if (const auto* il = std::get_if<std::vector<std::int64_t>>(&v)) {
    out << YAML::Flow << YAML::BeginSeq;
    for (auto x : *il) out << x;
    out << YAML::EndSeq;
  } else if (const auto* sl = std::get_if<std::vector<std::string>>(&v)) {
    out << YAML::Flow << YAML::BeginSeq;
    for (const auto& x : *sl) out << YAML::DoubleQuoted << pin_path(x, graph_dir);
    out << YAML::EndSeq;
  }
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace

std::string freeze_graph(const ValidatedGraph& graph, const FreezeInfo& info) {
  const GraphSpec& spec = graph.spec;
  const fs::path graph_dir = spec.file.empty() ? fs::path() : spec.file.parent_path();

  std::ostringstream header;
  header << "# Frozen by furrow " << kVersion << " (plugin ABI " << kAbiMajor << "." << kAbiMinor
         << ") on " << utc_now() << "\n";
  header << "# from: " << info.source;
  for (const auto& a : info.command_line) header << " " << a;
  header << "\n# Every parameter is explicit (defaults included); variables and --set overrides are folded in.\n";
  header << "# Node types and the plugin files they came from:\n";
  std::map<std::string, std::string> types;
  for (const auto& n : graph.nodes) {
    types[n.type->info->contract.type_name] =
        n.type->plugin_path.empty() ? std::string("(built in)") : n.type->plugin_path;
  }
  for (const auto& [t, path] : types) header << "#   " << t << ": " << path << "\n";
  if (!spec.subgraphs.empty()) {
    header << "# Subgraphs expanded (their nodes are ID.node):\n";
    for (const auto& [id, file] : spec.subgraphs) header << "#   " << id << ": " << file << "\n";
  }

  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap;
  out << YAML::Key << "name" << YAML::Value << YAML::DoubleQuoted << spec.name;
  if (!spec.description.empty()) {
    out << YAML::Key << "description" << YAML::Value << YAML::DoubleQuoted << spec.description;
  }
  if (spec.max_degraded) out << YAML::Key << "max_degraded" << YAML::Value << *spec.max_degraded;
  out << YAML::Key << "nodes" << YAML::Value << YAML::BeginSeq;
  for (std::size_t k = 0; k < graph.nodes.size(); ++k) {
    const ValidatedNode& n = graph.nodes[k];
    const NodeSpec& ns = spec.nodes[k];
    const ContractInfo& c = n.type->info->contract;
    out << YAML::BeginMap;
    out << YAML::Key << "id" << YAML::Value << n.id;
    out << YAML::Key << "type" << YAML::Value << c.type_name;
    if (!c.params.empty()) {
      out << YAML::Key << "params" << YAML::Value << YAML::BeginMap;
      for (const ParamInfo& p : c.params) {  // declared order, every one
        const auto it = n.values.find(p.name);
        out << YAML::Key << p.name << YAML::Value;
        emit_value(out, it != n.values.end() ? it->second : p.default_value, graph_dir);
      }
      out << YAML::EndMap;
    }
    if (ns.input_policy) {
      out << YAML::Key << "input_policy" << YAML::Value << to_string(*ns.input_policy);
    }
    bool any_input = false;
    for (const EdgeSpec& e : spec.edges) {
      if (e.to_node != n.id) continue;
      if (!any_input) {
        out << YAML::Key << "inputs" << YAML::Value << YAML::BeginMap;
        any_input = true;
      }
      const std::string from = e.from_node + "." + e.from_port;
      out << YAML::Key << e.to_port << YAML::Value;
      const bool plain = !e.feedback && e.queue == QueuePolicy::kFifo && e.capacity == 16;
      if (plain) {
        out << from;
      } else {
        out << YAML::Flow << YAML::BeginMap << YAML::Key << "from" << YAML::Value << from;
        if (e.feedback) out << YAML::Key << "feedback" << YAML::Value << "true";
        if (e.queue != QueuePolicy::kFifo) {
          out << YAML::Key << "queue" << YAML::Value << to_string(e.queue);
        }
        out << YAML::Key << "capacity" << YAML::Value << e.capacity;
        out << YAML::EndMap;
      }
    }
    if (any_input) out << YAML::EndMap;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  return header.str() + out.c_str() + "\n";
}

}  // namespace furrow::cli
