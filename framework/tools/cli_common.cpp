// SPDX-License-Identifier: Apache-2.0
#include "cli_common.hpp"

#include <algorithm>
#include <sstream>

namespace furrow::cli {

namespace {
std::string pad(const std::string& s, std::size_t w) {
  return s.size() >= w ? s + " " : s + std::string(w - s.size(), ' ');
}
std::string range_text(const ParamInfo& p) {
  if (!p.choices.empty()) {
    std::string s = "{";
    for (std::size_t i = 0; i < p.choices.size(); ++i) s += (i ? "|" : "") + p.choices[i];
    return s + "}";
  }
  if (!p.min && !p.max) return "-";
  auto num = [](double v) {
    std::ostringstream os;
    os << v;
    return os.str();
  };
  return "[" + (p.min ? num(*p.min) : std::string("-inf")) + ", " +
         (p.max ? num(*p.max) : std::string("inf")) + "]";
}
// A table cell: one line, no column break.
std::string cell(std::string s) {
  std::string out;
  for (char ch : s) {
    if (ch == '|')
      out += "\\|";
    else if (ch == '\n')
      out += ' ';
    else
      out += ch;
  }
  return out;
}
}  // namespace

std::string markdown_params(const ContractInfo& c) {
  if (c.params.empty()) return "No parameters.\n";
  std::ostringstream os;
  os << "| parameter | type | default | range | unit | meaning |\n"
     << "| --- | --- | --- | --- | --- | --- |\n";
  for (const auto& p : c.params) {
    std::string range;
    if (!p.choices.empty()) {
      for (std::size_t i = 0; i < p.choices.size(); ++i)
        range += (i ? ", `" : "`") + p.choices[i] + "`";
    } else if (range_text(p) != "-") {
      range = range_text(p);
    }
    if (p.list_size)
      range += (range.empty() ? "" : ", ") + std::to_string(*p.list_size) + " elements";
    const std::string def =
        p.required ? "(required)" : "`" + format_param_value(p.default_value) + "`";
    os << "| `" << p.name << "` | " << to_string(p.type) << " | " << cell(def) << " | "
       << cell(range) << " | " << cell(p.unit) << " | " << cell(p.doc) << " |\n";
  }
  return os.str();
}

std::string example_yaml(const ContractInfo& c) {
  if (!c.example.empty()) return c.example;
  std::ostringstream os;
  std::string id = c.type_name;
  std::replace(id.begin(), id.end(), '.', '_');
  os << "- id: " << id << "\n  type: " << c.type_name << "\n";
  if (!c.params.empty()) {
    os << "  params:\n";
    for (const auto& p : c.params) {
      os << "    " << p.name << ": " << format_param_value(p.default_value);
      if (!p.unit.empty()) os << "  # " << p.unit;
      os << "\n";
    }
  }
  if (!c.inputs.empty()) {
    os << "  inputs:\n";
    for (const auto& p : c.inputs) os << "    " << p.name << ": <node>.<port>  # " << p.type << "\n";
  }
  return os.str();
}

std::string describe_types(const NodeRegistry& registry) {
  std::ostringstream os;
  const auto types = registry.types();
  std::size_t w = 6;
  for (const auto* t : types) w = std::max(w, t->info->contract.type_name.size() + 2);
  for (const auto* t : types) {
    const auto& c = t->info->contract;
    os << pad(c.type_name, w) << pad(c.kind == NodeKind::kSource ? "source" : "", 7) << c.summary
       << "\n" << std::string(w + 7, ' ') << "(" << (t->plugin_path.empty() ? "built in" : t->plugin_path)
       << ")\n";
  }
  os << types.size() << " node type(s)";
  if (!registry.searched_dirs().empty()) {
    os << " found in:";
    for (const auto& d : registry.searched_dirs()) os << " " << d;
  }
  os << "\n";
  return os.str();
}

std::string describe_type(const RegisteredType& t) {
  const ContractInfo& c = t.info->contract;
  std::ostringstream os;
  os << c.type_name << ": " << c.summary << "\n";
  os << "  plugin:  " << (t.plugin_path.empty() ? "built in" : t.plugin_path);
  if (!t.plugin_name.empty()) os << " (" << t.plugin_name << ")";
  os << "\n";
  if (!c.thesis.empty()) os << "  thesis:  " << c.thesis << "\n";
  os << "  kind:    " << (c.kind == NodeKind::kSource ? "source" : "transform") << ", "
     << to_string(c.concurrency) << ", input policy " << to_string(c.input_policy) << "\n";
  if (!c.description.empty()) os << "\n" << c.description << "\n";
  auto ports = [&](const char* title, const std::vector<PortInfo>& list) {
    os << "\n" << title << ":\n";
    if (list.empty()) os << "  (none)\n";
    // A port typed by a parameter (Contract::output_typed_by) shows it as <param>.
    auto type_of = [](const PortInfo& p) { return p.type_param.empty() ? p.type : "<" + p.type_param + ">"; };
    std::size_t wn = 4, wt = 4;
    for (const auto& p : list) {
      wn = std::max(wn, p.name.size());
      wt = std::max(wt, type_of(p).size());
    }
    for (const auto& p : list) {
      os << "  " << pad(p.name, wn + 2) << pad(type_of(p), wt + 2) << p.doc
         << (p.optional ? " (optional)" : "") << "\n";
    }
  };
  ports("Inputs", c.inputs);
  ports("Outputs", c.outputs);
  os << "\nParameters:\n";
  if (c.params.empty()) os << "  (none)\n";
  // Column widths from the longest entry, so long names and defaults stay aligned.
  std::size_t wn = 4, wt = 4, wd = 7, wr = 5, wu = 4;
  auto default_text = [](const ParamInfo& p) {
    return p.required ? std::string("(required)") : format_param_value(p.default_value);
  };
  for (const auto& p : c.params) {
    wn = std::max(wn, p.name.size());
    wt = std::max(wt, std::string(to_string(p.type)).size());
    wd = std::max(wd, std::min<std::size_t>(default_text(p).size(), 24));
    wr = std::max(wr, range_text(p).size());
    wu = std::max(wu, p.unit.size());
  }
  if (!c.params.empty()) {
    os << "  " << pad("name", wn + 1) << pad("type", wt + 1) << pad("default", wd + 1)
       << pad("range", wr + 1) << pad("unit", wu + 1) << "doc\n";
  }
  for (const auto& p : c.params) {
    os << "  " << pad(p.name, wn + 1) << pad(to_string(p.type), wt + 1)
       << pad(default_text(p), wd + 1) << pad(range_text(p), wr + 1)
       << pad(p.unit.empty() ? "-" : p.unit, wu + 1) << p.doc << "\n";
  }
  os << "\nExample:\n";
  std::istringstream ex(example_yaml(c));
  std::string line;
  while (std::getline(ex, line)) os << "  " << line << "\n";
  return os.str();
}

}  // namespace furrow::cli
