// SPDX-License-Identifier: Apache-2.0
#include "furrow/ab/experiment.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "furrow/graph.hpp"

namespace furrow::ab {
namespace {

namespace fs = std::filesystem;

// ---- metrics ---------------------------------------------------------------------------------

std::vector<MetricDef> build_catalog() {
  using R = eval::EvalResult;
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  std::vector<MetricDef> m;
  auto add = [&](const char* name, const char* label, const char* unit, bool lower,
                 std::function<double(const R&)> get) {
    m.push_back(MetricDef{name, label, unit, lower, std::move(get)});
  };
  add("ate_rmse_m", "ATE RMSE, SE(2)-aligned", "m", true,
      [](const R& r) { return r.aligned.ate.rmse; });
  add("ate_mean_m", "ATE mean, SE(2)-aligned", "m", true,
      [](const R& r) { return r.aligned.ate.mean; });
  add("ate_std_m", "ATE std, SE(2)-aligned", "m", true,
      [](const R& r) { return r.aligned.ate.stddev; });
  add("ate_max_m", "ATE max, SE(2)-aligned", "m", true,
      [](const R& r) { return r.aligned.ate.max; });
  add("ate_unaligned_rmse_m", "ATE RMSE, unaligned", "m", true,
      [](const R& r) { return r.unaligned.ate.rmse; });
  add("ate_unaligned_mean_m", "ATE mean, unaligned (Table 7.1 mean)", "m", true,
      [](const R& r) { return r.unaligned.ate.mean; });
  add("ate_unaligned_std_m", "ATE std, unaligned (Table 7.1 std)", "m", true,
      [](const R& r) { return r.unaligned.ate.stddev; });
  add("ate_unaligned_max_m", "ATE max, unaligned (Table 7.1 max)", "m", true,
      [](const R& r) { return r.unaligned.ate.max; });
  add("final_error_m", "final-position error, unaligned", "m", true,
      [](const R& r) { return r.unaligned.final.error_m; });
  add("final_percent", "final-position (loop-closing) error, unaligned, % of distance", "%", true,
      [](const R& r) { return r.unaligned.final.percent_of_distance; });
  add("final_aligned_percent", "final-position error, SE(2)-aligned, % of distance", "%", true,
      [](const R& r) { return r.aligned.final.percent_of_distance; });
  add("rpe_percent", "relative translation error, mean over segments", "%", true,
      [](const R& r) { return r.relative.translation_percent_mean; });
  add("rpe_deg_per_m", "relative rotation error, mean over segments", "deg/m", true,
      [](const R& r) { return r.relative.rotation_deg_per_m_mean; });
  add("heading_rmse_deg", "|heading error| RMSE, SE(2)-aligned", "deg", true,
      [=](const R& r) { return r.aligned.heading.rmse * kDeg; });
  add("heading_unaligned_rmse_deg", "|heading error| RMSE, unaligned", "deg", true,
      [=](const R& r) { return r.unaligned.heading.rmse * kDeg; });
  add("heading_increment_1s_rms_deg", "RMS error of the heading change over 1 s (alignment-free)",
      "deg", true, [=](const R& r) {
        for (const auto& h : r.heading_increments) {
          if (h.interval_s == 1.0 && h.count > 0) return h.rms_rad * kDeg;
        }
        return std::numeric_limits<double>::quiet_NaN();
      });
  add("turn_abs_error_deg", "|total turn read - true total turn| (alignment-free)", "deg", true,
      [=](const R& r) { return std::fabs(r.turn.error_rad) * kDeg; });
  add("turn_error_percent", "total turn read against the true one, signed (< 0: reads short)", "%",
      false, [](const R& r) { return r.turn.percent; });
  add("p70_m", "70 % of the error is below (SE(2)-aligned CDF)", "m", true,
      [](const R& r) { return r.aligned.cdf.quantile(0.7); });
  add("p70_unaligned_m", "70 % of the error is below (unaligned CDF, Fig. 7.8)", "m", true,
      [](const R& r) { return r.unaligned.cdf.quantile(0.7); });
  add("distance_m", "ground-truth distance travelled", "m", false,
      [](const R& r) { return r.distance_m; });
  add("matched", "estimate poses matched to ground truth", "", false,
      [](const R& r) { return static_cast<double>(r.matched); });
  return m;
}

// ---- parsing ---------------------------------------------------------------------------------

bool safe_name(const std::string& s) {
  if (s.empty() || s == "." || s == "..") return false;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.' || c == '+' || c == '=';
    if (!ok) return false;
  }
  return true;
}

std::string sanitize(const std::string& s) {
  std::string out;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.' || c == '+' || c == '=';
    out += ok ? c : '_';
  }
  return out;
}

class Parser {
 public:
  Parser(fs::path file, fs::path base_dir) : file_(std::move(file)), base_(std::move(base_dir)) {}

  Experiment parse(const std::string& text) {
    Experiment e;
    e.file = file_;
    e.metrics = {"ate_rmse_m", "ate_unaligned_mean_m", "final_percent"};
    YAML::Node loaded;
    try {
      loaded = YAML::Load(text);
    } catch (const YAML::Exception& ex) {
      error(ex.mark, "YAML syntax: " + ex.msg);
      finish();
    }
    for (const furrow::Diagnostic& d : furrow::duplicate_yaml_keys(text, file_.string())) {
      errors_.push_back(d.str());
    }
    const YAML::Node root = loaded;
    if (!root.IsMap()) {
      error(root.Mark(), "an experiment is a mapping with 'variants' and 'datasets'");
      finish();
    }
    static const std::set<std::string> kTop = {
        "name", "description", "reference", "graph",     "set",     "var",
        "vars", "variants",    "datasets",  "repeats",   "metrics", "compare",
        "eval", "jobs",        "threads",   "timeout_s", "plots",   "plugin_path"};
    check_keys(root, kTop, "experiment");
    e.name = scalar(root["name"], "name", file_.stem().string());
    if (!safe_name(e.name))
      error(root["name"] ? root["name"].Mark() : root.Mark(),
            "name '" + e.name + "' must be [A-Za-z0-9._-]");
    e.description = scalar(root["description"], "description", "");
    e.reference = scalar(root["reference"], "reference", "");
    const fs::path default_graph = root["graph"] ? path(root["graph"], "graph") : fs::path();
    const auto common_sets = sets(root["set"]);
    auto common_vars = vars(root["var"] ? root["var"] : root["vars"]);

    if (const YAML::Node r = root["repeats"]) e.repeats = integer(r, "repeats", 1, 1000);
    if (const YAML::Node j = root["jobs"]) e.jobs = integer(j, "jobs", 0, 256);
    if (const YAML::Node t = root["threads"]) e.threads = integer(t, "threads", 0, 256);
    if (const YAML::Node t = root["timeout_s"]) e.timeout_s = number(t, "timeout_s", 0, 1e7);
    if (const YAML::Node p = root["plots"]) e.plots = boolean(p, "plots");
    if (const YAML::Node p = root["plugin_path"]) {
      for (const YAML::Node& item : list(p, "plugin_path"))
        e.plugin_path.push_back(path(item, "plugin_path").string());
    }

    // Variants.
    const YAML::Node vs = root["variants"];
    if (!vs) {
      error(root.Mark(), "missing 'variants' (a list of {name, graph, set, var, sweep})");
    } else if (!vs.IsSequence() || vs.size() == 0) {
      error(vs.Mark(), "'variants' must be a non-empty list");
    } else {
      for (const YAML::Node& v : vs) parse_variant(v, default_graph, common_sets, common_vars, e);
    }
    std::map<std::string, int> seen;
    for (const Variant& v : e.variants) {
      if (!seen.emplace(v.name, v.line).second) {
        error_at(v.line, "variant name '" + v.name + "' is used twice (first at line " +
                             std::to_string(seen[v.name]) + ")");
      }
    }

    // Datasets.
    const YAML::Node ds = root["datasets"];
    if (!ds) {
      error(root.Mark(), "missing 'datasets' (a list of {name, path} or {name, scenario, seeds})");
    } else if (!ds.IsSequence() || ds.size() == 0) {
      error(ds.Mark(), "'datasets' must be a non-empty list");
    } else {
      for (const YAML::Node& d : ds) parse_dataset(d, e);
    }
    seen.clear();
    for (const Dataset& d : e.datasets) {
      if (!seen.emplace(d.name, d.line).second) {
        error_at(d.line, "dataset name '" + d.name + "' is used twice (first at line " +
                             std::to_string(seen[d.name]) + ")");
      }
    }

    // Metrics.
    if (const YAML::Node m = root["metrics"]) {
      e.metrics.clear();
      for (const YAML::Node& item : list(m, "metrics")) {
        const std::string name = scalar(item, "metric", "");
        if (!find_metric(name)) {
          std::string known;
          for (const MetricDef& d : metric_catalog()) known += (known.empty() ? "" : ", ") + d.name;
          error(item.Mark(), "unknown metric '" + name + "' (known: " + known + ")");
        } else {
          e.metrics.push_back(name);
        }
      }
      if (e.metrics.empty() && m.IsSequence())
        error(m.Mark(), "'metrics' must name at least one metric");
    }

    // Paired comparison.
    if (const YAML::Node c = root["compare"]) {
      const auto items = list(c, "compare");
      if (items.size() != 2) {
        error(c.Mark(), "'compare' takes two variant names, e.g. compare: [fft, klt]");
      } else {
        e.compare = {scalar(items[0], "compare", ""), scalar(items[1], "compare", "")};
        for (int k = 0; k < 2; ++k) {
          const std::string& n = k == 0 ? e.compare.first : e.compare.second;
          bool found = false;
          for (const Variant& v : e.variants) found = found || v.name == n;
          if (!found) error(items[k].Mark(), "'compare': no variant named '" + n + "'");
        }
      }
    } else if (e.variants.size() >= 2) {
      e.compare = {e.variants[0].name, e.variants[1].name};
    }

    if (const YAML::Node ev = root["eval"]) parse_eval(ev, e.eval);
    finish();
    return e;
  }

 private:
  void parse_variant(const YAML::Node& v, const fs::path& default_graph,
                     const std::vector<std::string>& common_sets,
                     const std::map<std::string, std::string>& common_vars, Experiment& e) {
    if (!v.IsMap()) {
      error(v.Mark(), "a variant is a mapping {name, graph, set, var, sweep}");
      return;
    }
    static const std::set<std::string> kKeys = {"name", "graph", "set",         "var",
                                                "vars", "sweep", "description", "trajectory"};
    check_keys(v, kKeys, "variant");
    Variant base;
    base.line = v.Mark().line + 1;
    if (!v["name"]) error(v.Mark(), "variant without 'name'");
    base.name = scalar(v["name"], "name", "");
    base.graph = v["graph"] ? path(v["graph"], "graph") : default_graph;
    if (base.graph.empty())
      error(v.Mark(),
            "variant '" + base.name + "' has no 'graph' (and there is no top-level 'graph')");
    base.sets = common_sets;
    for (const std::string& s : sets(v["set"])) base.sets.push_back(s);
    base.vars = common_vars;
    for (const auto& [k, val] : vars(v["var"] ? v["var"] : v["vars"])) base.vars[k] = val;
    if (const YAML::Node t = v["trajectory"]) {
      base.trajectory = scalar(t, "trajectory", "trajectory.tum");
      const fs::path tp(base.trajectory);
      if (base.trajectory.empty() || tp.is_absolute() ||
          base.trajectory.find("..") != std::string::npos) {
        error(t.Mark(), "'trajectory' is a file name under ${out}, e.g. vo_trajectory.tum");
      }
    }

    const YAML::Node sw = v["sweep"];
    if (!sw) {
      if (!base.name.empty() && !safe_name(base.name)) {
        error(v["name"].Mark(),
              "variant name '" + base.name + "' must be [A-Za-z0-9._+=-] (it names a folder)");
      }
      e.variants.push_back(std::move(base));
      return;
    }
    if (!sw.IsMap() || sw.size() == 0) {
      error(sw.Mark(), "'sweep' is a mapping of node.param: [values...]");
      return;
    }
    // Cartesian product, first key varying slowest.
    std::vector<std::pair<std::string, std::vector<std::string>>> axes;
    for (const auto& kv : sw) {
      const std::string key = kv.first.Scalar();
      if (key.find('.') == std::string::npos || key.front() == '.' || key.back() == '.') {
        error(kv.first.Mark(), "sweep key '" + key + "' must be node.param");
        continue;
      }
      std::vector<std::string> values;
      if (kv.second.IsSequence()) {
        for (const YAML::Node& x : kv.second) values.push_back(value_text(x));
      } else {
        values.push_back(value_text(kv.second));
      }
      if (values.empty()) error(kv.second.Mark(), "sweep '" + key + "' has no values");
      axes.emplace_back(key, values);
    }
    if (axes.empty()) return;
    std::vector<std::size_t> idx(axes.size(), 0);
    while (true) {
      Variant x = base;
      std::string suffix;
      std::string name = base.name;
      const bool templated = base.name.find('{') != std::string::npos;
      for (std::size_t a = 0; a < axes.size(); ++a) {
        const std::string& key = axes[a].first;
        const std::string& val = axes[a].second[idx[a]];
        x.sets.push_back(key + "=" + val);
        const std::string token = "{" + key + "}";
        if (templated) {
          for (std::size_t p = name.find(token); p != std::string::npos; p = name.find(token)) {
            name.replace(p, token.size(), val);
          }
        } else {
          suffix += "_" + key.substr(key.rfind('.') + 1) + "=" + val;
        }
      }
      x.name = sanitize(templated ? name : base.name + suffix);
      e.variants.push_back(std::move(x));
      std::size_t a = axes.size();
      while (a > 0) {
        --a;
        if (++idx[a] < axes[a].second.size()) break;
        idx[a] = 0;
        if (a == 0) return;
      }
    }
  }

  void parse_dataset(const YAML::Node& d, Experiment& e) {
    if (!d.IsMap()) {
      error(d.Mark(), "a dataset is a mapping {name, path} or {name, scenario, seed | seeds}");
      return;
    }
    static const std::set<std::string> kKeys = {
        "name", "path", "scenario", "seed", "seeds", "seed_per_repeat", "var", "vars", "set"};
    check_keys(d, kKeys, "dataset");
    Dataset base;
    base.line = d.Mark().line + 1;
    if (!d["name"]) error(d.Mark(), "dataset without 'name'");
    base.name = scalar(d["name"], "name", "");
    if (!base.name.empty() && !safe_name(base.name)) {
      error(d["name"].Mark(),
            "dataset name '" + base.name + "' must be [A-Za-z0-9._+=-] (it names a folder)");
    }
    base.vars = vars(d["var"] ? d["var"] : d["vars"]);
    base.sets = sets(d["set"]);
    const bool has_path = static_cast<bool>(d["path"]);
    const bool has_scenario = static_cast<bool>(d["scenario"]);
    if (has_path == has_scenario) {
      error(d.Mark(), "dataset '" + base.name +
                          "' needs exactly one of 'path' (a folder) or 'scenario' (simulated)");
      return;
    }
    if (has_path) {
      if (d["seed"] || d["seeds"] || d["seed_per_repeat"]) {
        error(d.Mark(), "'seed', 'seeds' and 'seed_per_repeat' only go with 'scenario'");
      }
      base.folder = path(d["path"], "path");
      e.datasets.push_back(std::move(base));
      return;
    }
    base.scenario = path(d["scenario"], "scenario");
    if (d["seed"] && d["seeds"]) error(d.Mark(), "give 'seed' or 'seeds', not both");
    if (const YAML::Node s = d["seed_per_repeat"])
      base.seed_per_repeat = boolean(s, "seed_per_repeat");
    if (const YAML::Node s = d["seeds"]) {
      for (const YAML::Node& item : list(s, "seeds")) {
        Dataset x = base;
        x.seed = integer(item, "seeds", 0, std::numeric_limits<int>::max());
        x.name = base.name + "_s" + std::to_string(x.seed);
        e.datasets.push_back(std::move(x));
      }
      return;
    }
    if (const YAML::Node s = d["seed"])
      base.seed = integer(s, "seed", 0, std::numeric_limits<int>::max());
    e.datasets.push_back(std::move(base));
  }

  void parse_eval(const YAML::Node& ev, eval::EvalOptions& o) {
    if (!ev.IsMap()) {
      error(ev.Mark(), "'eval' is a mapping {align, tolerance_s, max_gap_s, segments}");
      return;
    }
    check_keys(ev, {"align", "tolerance_s", "max_gap_s", "segments"}, "eval");
    if (const YAML::Node a = ev["align"]) {
      const std::string t = scalar(a, "align", "se2");
      if (!eval::parse_align_mode(t, &o.align))
        error(a.Mark(), "'align' is none or se2, got '" + t + "'");
    }
    if (const YAML::Node t = ev["tolerance_s"])
      o.association.tolerance_s = number(t, "tolerance_s", 0, 1e6);
    if (const YAML::Node t = ev["max_gap_s"])
      o.association.max_gap_s = number(t, "max_gap_s", 0, 1e6);
    if (const YAML::Node s = ev["segments"]) {
      o.segments.lengths_m.clear();
      for (const YAML::Node& item : list(s, "segments")) {
        o.segments.lengths_m.push_back(number(item, "segments", 1e-9, 1e9));
      }
    }
  }

  // ---- typed scalars, with errors at their mark ----

  std::string scalar(const YAML::Node& n, const std::string& what, const std::string& fallback) {
    if (!n) return fallback;
    if (!n.IsScalar()) {
      error(n.Mark(), "'" + what + "' must be a single value");
      return fallback;
    }
    return n.Scalar();
  }
  int integer(const YAML::Node& n, const std::string& what, long lo, long hi) {
    const std::string t = scalar(n, what, "");
    char* end = nullptr;
    const long v = std::strtol(t.c_str(), &end, 10);
    if (t.empty() || *end != '\0' || v < lo || v > hi) {
      error(n.Mark(), "'" + what + "' must be an integer from " + std::to_string(lo) + " to " +
                          std::to_string(hi) + ", got '" + t + "'");
      return static_cast<int>(lo);
    }
    return static_cast<int>(v);
  }
  double number(const YAML::Node& n, const std::string& what, double lo, double hi) {
    const std::string t = scalar(n, what, "");
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (t.empty() || *end != '\0' || !std::isfinite(v) || v < lo || v > hi) {
      std::ostringstream os;
      os << "'" << what << "' must be a number from " << lo << " to " << hi << ", got '" << t
         << "'";
      error(n.Mark(), os.str());
      return lo;
    }
    return v;
  }
  bool boolean(const YAML::Node& n, const std::string& what) {
    const std::string t = scalar(n, what, "");
    if (t == "true" || t == "yes" || t == "on") return true;
    if (t == "false" || t == "no" || t == "off") return false;
    error(n.Mark(), "'" + what + "' must be true or false, got '" + t + "'");
    return false;
  }
  fs::path path(const YAML::Node& n, const std::string& what) {
    const std::string t = scalar(n, what, "");
    if (t.empty()) {
      error(n.Mark(), "'" + what + "' must be a path");
      return {};
    }
    const fs::path p(t);
    return (p.is_absolute() ? p : base_ / p).lexically_normal();
  }
  std::vector<YAML::Node> list(const YAML::Node& n, const std::string& what) {
    std::vector<YAML::Node> out;
    if (n.IsSequence()) {
      for (const YAML::Node& x : n) out.push_back(x);
    } else if (n.IsScalar()) {
      out.push_back(n);
    } else {
      error(n.Mark(), "'" + what + "' must be a list");
    }
    return out;
  }
  // A parameter value as `furrow run --set` takes it: scalars as written, lists in flow style.
  std::string value_text(const YAML::Node& n) {
    if (n.IsScalar()) return n.Scalar();
    if (n.IsSequence()) {
      std::string s = "[";
      for (std::size_t i = 0; i < n.size(); ++i) {
        if (i) s += ", ";
        s += value_text(n[i]);
      }
      return s + "]";
    }
    error(n.Mark(), "expected a value or a list of values");
    return "";
  }
  // `set:` as a mapping {node.param: value} or a list of "node.param=value".
  std::vector<std::string> sets(const YAML::Node& n) {
    std::vector<std::string> out;
    if (!n) return out;
    if (n.IsMap()) {
      for (const auto& kv : n) {
        const std::string key = kv.first.Scalar();
        if (key.find('.') == std::string::npos) {
          error(kv.first.Mark(), "'set' key '" + key + "' must be node.param");
          continue;
        }
        out.push_back(key + "=" + value_text(kv.second));
      }
    } else if (n.IsSequence()) {
      for (const YAML::Node& x : n) {
        const std::string s = scalar(x, "set", "");
        const auto eq = s.find('=');
        if (eq == std::string::npos || s.find('.') > eq) {
          error(x.Mark(), "'set' entry '" + s + "' must be node.param=value");
          continue;
        }
        out.push_back(s);
      }
    } else {
      error(n.Mark(), "'set' is a mapping {node.param: value} or a list of node.param=value");
    }
    return out;
  }
  std::map<std::string, std::string> vars(const YAML::Node& n) {
    std::map<std::string, std::string> out;
    if (!n) return out;
    if (!n.IsMap()) {
      error(n.Mark(), "'var' is a mapping {name: value}");
      return out;
    }
    for (const auto& kv : n) {
      const std::string key = kv.first.Scalar();
      if (key == "dataset" || key == "out") {
        error(kv.first.Mark(), "'" + key + "' is set by furrow ab for every cell");
        continue;
      }
      out[key] = value_text(kv.second);
    }
    return out;
  }
  void check_keys(const YAML::Node& map, const std::set<std::string>& known,
                  const std::string& what) {
    for (const auto& kv : map) {
      const std::string key = kv.first.Scalar();
      if (!known.count(key)) {
        std::string list;
        for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
        error(kv.first.Mark(),
              "unknown " + what + " key '" + key + "' (expected one of: " + list + ")");
      }
    }
  }

  void error(const YAML::Mark& m, const std::string& message) {
    std::ostringstream os;
    os << file_.string() << ":" << (m.line >= 0 ? m.line + 1 : 0) << ":"
       << (m.column >= 0 ? m.column + 1 : 0) << ": error: " << message;
    errors_.push_back(os.str());
  }
  void error_at(int line, const std::string& message) {
    errors_.push_back(file_.string() + ":" + std::to_string(line) + ":1: error: " + message);
  }
  void finish() {
    if (errors_.empty()) return;
    std::string all;
    for (const std::string& e : errors_) all += (all.empty() ? "" : "\n") + e;
    throw ExperimentError(all);
  }

  fs::path file_;
  fs::path base_;
  std::vector<std::string> errors_;
};

void replace_all(std::string& s, const std::string& from, const std::string& to) {
  for (std::size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size())) {
    s.replace(p, from.size(), to);
  }
}

}  // namespace

const std::vector<MetricDef>& metric_catalog() {
  static const std::vector<MetricDef> catalog = build_catalog();
  return catalog;
}

const MetricDef* find_metric(const std::string& name) {
  for (const MetricDef& m : metric_catalog()) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

Experiment parse_experiment_file(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw ExperimentError(file.string() + ": cannot open the experiment file");
  std::stringstream s;
  s << in.rdbuf();
  std::error_code ec;
  fs::path abs = fs::absolute(file, ec);
  if (ec) abs = file;
  return Parser(file, abs.parent_path()).parse(s.str());
}

Experiment parse_experiment_string(const std::string& yaml, const fs::path& name) {
  std::error_code ec;
  fs::path abs = fs::absolute(name, ec);
  if (ec) abs = name;
  return Parser(name, abs.parent_path()).parse(yaml);
}

std::vector<std::string> missing_inputs(const Experiment& e) {
  std::vector<std::string> out;
  std::set<std::string> seen;
  auto check = [&](const fs::path& p, const std::string& what) {
    std::error_code ec;
    if (!p.empty() && !fs::exists(p, ec) && seen.insert(p.string()).second) {
      out.push_back(what + " " + p.string());
    }
  };
  for (const Variant& v : e.variants) check(v.graph, "graph");
  for (const Dataset& d : e.datasets) {
    if (d.simulated())
      check(d.scenario, "scenario");
    else
      check(d.folder, "dataset folder");
  }
  return out;
}

std::vector<Cell> make_cells(const Experiment& e) {
  std::vector<Cell> cells;
  const int d_count = static_cast<int>(e.datasets.size());
  for (int v = 0; v < static_cast<int>(e.variants.size()); ++v) {
    for (int d = 0; d < d_count; ++d) {
      for (int r = 0; r < e.repeats; ++r) {
        cells.push_back(Cell{(v * d_count + d) * e.repeats + r, v, d, r});
      }
    }
  }
  return cells;
}

std::string expand_placeholders(const std::string& text, const Cell& cell, const Experiment& e) {
  std::string s = text;
  replace_all(s, "{repeat}", std::to_string(cell.repeat));
  replace_all(s, "{variant}", e.variants[cell.variant].name);
  replace_all(s, "{dataset}", e.datasets[cell.dataset].name);
  return s;
}

std::string fingerprint(const Experiment& e) {
  std::ostringstream os;
  os << "repeats=" << e.repeats << ";metrics=";
  for (const auto& m : e.metrics) os << m << ",";
  os << ";align=" << eval::to_string(e.eval.align) << ";tol=" << e.eval.association.tolerance_s
     << ";gap=" << e.eval.association.max_gap_s << ";segments=";
  for (double l : e.eval.segments.lengths_m) os << l << ",";
  for (const Variant& v : e.variants) {
    os << ";variant=" << v.name << "|" << v.graph.filename().string() << "|" << v.trajectory;
    for (const auto& s : v.sets) os << "|" << s;
    for (const auto& [k, val] : v.vars) os << "|" << k << "=" << val;
  }
  for (const Dataset& d : e.datasets) {
    os << ";dataset=" << d.name << "|"
       << (d.simulated() ? d.scenario.filename().string() + "#" + std::to_string(d.seed) +
                               (d.seed_per_repeat ? "+r" : "")
                         : d.folder.filename().string());
    for (const auto& [k, val] : d.vars) os << "|" << k << "=" << val;
    for (const auto& x : d.sets) os << "|set " << x;
  }
  // FNV-1a, 64 bit: short enough to print, and only compared for equality.
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : os.str()) {
    h ^= c;
    h *= 1099511628211ull;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace furrow::ab
