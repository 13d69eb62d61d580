// SPDX-License-Identifier: Apache-2.0
#include "furrow/ab/report.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "furrow/eval/report.hpp"

namespace furrow::ab {

using Json = nlohmann::ordered_json;
// runner.cpp: a cell record as JSON and back.
Json record_json(const CellRecord& r, const std::filesystem::path& relative_to);
CellRecord record_from_json(const Json& n, const std::filesystem::path& base_dir);

namespace {

namespace fs = std::filesystem;

constexpr const char* kFormat = "furrow.ab/1";

std::string fmt(double v, const char* f = "%.4g") {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string html(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '&':
        o += "&amp;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
  f.flush();
  if (!f) throw std::runtime_error(p.string() + ": cannot write");
}

// values[metric][variant][dataset] over the ok repeats.
using Values = std::map<std::string, std::vector<std::vector<std::vector<double>>>>;

Values collect(const ReportInput& in) {
  const Experiment& e = in.experiment;
  Values vals;
  for (const std::string& m : e.metrics) {
    vals[m].assign(e.variants.size(), std::vector<std::vector<double>>(e.datasets.size()));
  }
  for (const CellRecord& r : in.records) {
    if (!r.ok()) continue;
    for (const std::string& m : e.metrics) {
      auto it = r.metrics.find(m);
      if (it != r.metrics.end() && std::isfinite(it->second)) {
        vals[m][r.cell.variant][r.cell.dataset].push_back(it->second);
      }
    }
  }
  return vals;
}

struct Comparison {
  Summary a, b;
  double diff = 0;     // mean a - mean b
  double se = 0;       // standard error of diff from the run-to-run spread
  bool known = false;  // both have >= 2 repeats
  bool exceeds = false;
};

Comparison compare(const std::vector<double>& a, const std::vector<double>& b) {
  Comparison c;
  c.a = summarize(a);
  c.b = summarize(b);
  if (c.a.n == 0 || c.b.n == 0) return c;
  c.diff = c.a.mean - c.b.mean;
  c.known = c.a.n >= 2 && c.b.n >= 2;
  if (c.known) {
    c.se = std::sqrt(c.a.std * c.a.std / c.a.n + c.b.std * c.b.std / c.b.n);
    // Twice the standard error: about a 95 % level for the difference of two means. Identical
    // repeats (deterministic replays) have no spread, so any difference exceeds it.
    c.exceeds = std::fabs(c.diff) > 2.0 * c.se && c.diff != 0.0;
  }
  return c;
}

int variant_index(const Experiment& e, const std::string& name) {
  for (std::size_t i = 0; i < e.variants.size(); ++i) {
    if (e.variants[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

// Plots of the first ok repeat of each variant on each dataset, copied to plots/<d>/<v>/.
std::map<std::pair<int, int>, std::vector<std::string>> copy_plots(const ReportInput& in,
                                                                   const fs::path& out) {
  std::map<std::pair<int, int>, std::vector<std::string>> result;
  std::map<std::pair<int, int>, const CellRecord*> chosen;
  for (const CellRecord& r : in.records) {
    if (!r.ok() || r.plots.empty()) continue;
    auto key = std::make_pair(r.cell.dataset, r.cell.variant);
    auto it = chosen.find(key);
    if (it == chosen.end() || r.cell.repeat < it->second->cell.repeat) chosen[key] = &r;
  }
  for (const auto& [key, r] : chosen) {
    const fs::path rel = fs::path("plots") / in.experiment.datasets[key.first].name /
                         in.experiment.variants[key.second].name;
    std::error_code ec;
    fs::create_directories(out / rel, ec);
    for (const std::string& p : r->plots) {
      const fs::path src = r->dir / p;
      const fs::path dst = out / rel / fs::path(p).filename();
      if (fs::exists(src, ec)) {
        fs::copy_file(src, dst, fs::copy_options::overwrite_existing, ec);
        if (!ec) result[key].push_back((rel / fs::path(p).filename()).string());
      }
    }
  }
  return result;
}

Json experiment_json(const ReportInput& in) {
  const Experiment& e = in.experiment;
  Json variants = Json::array(), datasets = Json::array();
  for (const Variant& v : e.variants) {
    variants.push_back({{"name", v.name},
                        {"graph", v.graph.string()},
                        {"trajectory", v.trajectory},
                        {"set", v.sets},
                        {"var", Json(v.vars)}});
  }
  for (const Dataset& d : e.datasets) {
    datasets.push_back({{"name", d.name},
                        {"path", d.folder.string()},
                        {"scenario", d.scenario.string()},
                        {"seed", d.seed},
                        {"seed_per_repeat", d.seed_per_repeat},
                        {"set", d.sets},
                        {"var", Json(d.vars)}});
  }
  Json compare = Json::array();
  if (!e.compare.first.empty()) compare = {e.compare.first, e.compare.second};
  return {{"name", e.name},
          {"file", e.file.string()},
          {"description", e.description},
          {"reference", e.reference},
          {"repeats", e.repeats},
          {"metrics", e.metrics},
          {"compare", compare},
          {"variants", variants},
          {"datasets", datasets}};
}

// A statistic of no values is NaN, written as null.
Json summary_json(const ReportInput& in, const Values& vals) {
  const Experiment& e = in.experiment;
  Json out = Json::object();
  for (const std::string& metric : e.metrics) {
    Json& per_variant = out[metric];
    per_variant = Json::object();
    for (std::size_t v = 0; v < e.variants.size(); ++v) {
      Json& per_dataset = per_variant[e.variants[v].name];
      per_dataset = Json::object();
      for (std::size_t d = 0; d < e.datasets.size(); ++d) {
        const Summary s = summarize(vals.at(metric)[v][d]);
        per_dataset[e.datasets[d].name] = {{"n", s.n},
                                           {"mean", s.n ? s.mean : NAN},
                                           {"std", s.n ? s.std : NAN},
                                           {"min", s.n ? s.min : NAN},
                                           {"max", s.n ? s.max : NAN}};
      }
    }
  }
  return out;
}

Json comparison_json(const ReportInput& in, const Values& vals) {
  const Experiment& e = in.experiment;
  const int a = variant_index(e, e.compare.first), b = variant_index(e, e.compare.second);
  if (a < 0 || b < 0) return nullptr;
  Json metrics = Json::object();
  for (const std::string& metric : e.metrics) {
    Json& per_dataset = metrics[metric];
    per_dataset = Json::object();
    for (std::size_t d = 0; d < e.datasets.size(); ++d) {
      const Comparison c = compare(vals.at(metric)[a][d], vals.at(metric)[b][d]);
      per_dataset[e.datasets[d].name] = {{"diff", c.a.n && c.b.n ? c.diff : NAN},
                                         {"se", c.known ? c.se : NAN},
                                         {"exceeds_spread", c.known ? Json(c.exceeds) : Json()}};
    }
  }
  return {{"a", e.compare.first}, {"b", e.compare.second}, {"metrics", metrics}};
}

const char* kCss = R"(body{font-family:system-ui,sans-serif;margin:2em;max-width:1200px;color:#222}
h1{margin-bottom:.2em} h2{margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.6em 0} th,td{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f2f2f2} td.l,th.l{text-align:left} td.best{background:#d9f2d9;font-weight:bold}
td.fail{background:#f8d7d7} .muted{color:#777} pre{background:#f6f6f6;padding:.5em;overflow-x:auto;font-size:85%}
figure{display:inline-block;margin:.3em;text-align:center} figure img{width:360px;border:1px solid #ddd}
.ok{color:#070} .bad{color:#b00})";

std::string html_report(const ReportInput& in, const Values& vals,
                        const std::map<std::pair<int, int>, std::vector<std::string>>& plots) {
  const Experiment& e = in.experiment;
  std::size_t ok = 0, failed = 0, missing = 0;
  for (const CellRecord& r : in.records) {
    if (r.ok())
      ++ok;
    else if (r.status == "failed")
      ++failed;
    else
      ++missing;
  }
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>furrow ab: " << html(e.name)
    << "</title>\n<style>" << kCss << "</style></head><body>\n";
  h << "<h1>Experiment " << html(e.name) << "</h1>\n";
  if (!e.description.empty()) h << "<p>" << html(e.description) << "</p>\n";
  h << "<p>" << e.variants.size() << " variants &times; " << e.datasets.size()
    << " datasets &times; " << e.repeats << " repeats = " << in.records.size()
    << " cells: <span class=\"ok\">" << ok << " ok</span>";
  if (failed) h << ", <span class=\"bad\">" << failed << " failed</span>";
  if (missing) {
    h << ", " << missing << (in.shard_n > 1 ? " in other shards" : " missing (not run)");
  }
  h << ".";
  if (in.shard_n > 1)
    h << " This is shard " << in.shard_k << "/" << in.shard_n
      << "; join the shards with <code>furrow ab merge</code>.";
  h << "</p>\n";
  if (!e.reference.empty()) h << "<p><b>Reference:</b> " << html(e.reference) << "</p>\n";
  h << "<p class=\"muted\">Fingerprint " << in.fingerprint << ". " << html(in.command)
    << ". Cells are in <code>runs/&lt;variant&gt;/&lt;dataset&gt;/&lt;repeat&gt;/</code>; every "
       "number is in "
       "<a href=\"results.csv\">results.csv</a> and <a "
       "href=\"results.json\">results.json</a>.</p>\n";

  // Variants.
  h << "<h2>Variants</h2>\n<table><tr><th class=\"l\">variant</th><th class=\"l\">graph</th><th "
       "class=\"l\">--set / --var</th></tr>\n";
  for (const Variant& v : e.variants) {
    h << "<tr><td class=\"l\">" << html(v.name) << "</td><td class=\"l\">"
      << html(v.graph.filename().string()) << "</td><td class=\"l\">";
    for (const auto& s : v.sets) h << html(s) << "<br>";
    for (const auto& [k, val] : v.vars) h << html(k) << "=" << html(val) << "<br>";
    if (v.trajectory != "trajectory.tum") h << "<i>evaluates " << html(v.trajectory) << "</i><br>";
    h << "</td></tr>\n";
  }
  h << "</table>\n";

  h << "<h2>Datasets</h2>\n<table><tr><th class=\"l\">dataset</th><th class=\"l\">source</th><th "
       "class=\"l\">--set / --var</th></tr>\n";
  for (const Dataset& d : e.datasets) {
    h << "<tr><td class=\"l\">" << html(d.name) << "</td><td class=\"l\">";
    if (d.simulated()) {
      h << "simulated: " << html(d.scenario.filename().string()) << ", seed " << d.seed
        << (d.seed_per_repeat ? " + repeat" : "");
    } else {
      h << html(d.folder.string());
    }
    h << "</td><td class=\"l\">";
    for (const auto& s : d.sets) h << html(s) << "<br>";
    for (const auto& [k, val] : d.vars) h << html(k) << "=" << html(val) << "<br>";
    h << "</td></tr>\n";
  }
  h << "</table>\n";

  // One table per metric.
  for (const std::string& m : e.metrics) {
    const MetricDef* def = find_metric(m);
    h << "<h2>" << html(def->label) << (def->unit.empty() ? "" : " [" + def->unit + "]")
      << " <span class=\"muted\">(" << html(m) << ")</span></h2>\n";
    h << "<p class=\"muted\">mean &plusmn; sample std over repeats (n); "
      << (def->lower_is_better ? "the best (lowest mean) variant per column is marked."
                               : "no best: not an error measure.")
      << "</p>\n<table><tr><th class=\"l\">variant</th>";
    for (const Dataset& d : e.datasets) h << "<th>" << html(d.name) << "</th>";
    h << "<th>mean over datasets</th></tr>\n";
    const auto& per = vals.at(m);
    const std::size_t nv = e.variants.size(), nd = e.datasets.size();
    std::vector<std::vector<Summary>> s(nv, std::vector<Summary>(nd));
    std::vector<double> overall(nv, NAN);
    for (std::size_t v = 0; v < nv; ++v) {
      double sum = 0;
      bool all = true;
      for (std::size_t d = 0; d < nd; ++d) {
        s[v][d] = summarize(per[v][d]);
        if (s[v][d].n == 0) all = false;
        sum += s[v][d].mean;
      }
      if (all) overall[v] = sum / static_cast<double>(nd);
    }
    // The lowest value, or NaN unless at least two variants have one (nothing to compare).
    auto best_of = [&](auto value) {
      double best = INFINITY;
      int candidates = 0;
      for (std::size_t v = 0; v < nv; ++v) {
        const double x = value(v);
        if (std::isfinite(x)) {
          best = std::min(best, x);
          ++candidates;
        }
      }
      return candidates >= 2 ? best : NAN;
    };
    std::vector<double> best_col(nd);
    for (std::size_t d = 0; d < nd; ++d) {
      best_col[d] = best_of([&](std::size_t v) { return s[v][d].n ? s[v][d].mean : NAN; });
    }
    const double best_all = best_of([&](std::size_t v) { return overall[v]; });
    for (std::size_t v = 0; v < nv; ++v) {
      h << "<tr><td class=\"l\">" << html(e.variants[v].name) << "</td>";
      for (std::size_t d = 0; d < nd; ++d) {
        const Summary& x = s[v][d];
        const bool best = def->lower_is_better && x.n > 0 && nv > 1 && x.mean == best_col[d];
        h << "<td" << (best ? " class=\"best\"" : "") << ">";
        if (x.n == 0) {
          h << "<span class=\"muted\">&mdash;</span>";
        } else {
          h << (best ? "&#9733; " : "") << fmt(x.mean);
          if (x.n > 1) h << " &plusmn; " << fmt(x.std, "%.2g");
          h << " <span class=\"muted\">(" << x.n << ")</span>";
        }
        h << "</td>";
      }
      const bool best =
          def->lower_is_better && nv > 1 && std::isfinite(overall[v]) && overall[v] == best_all;
      h << "<td" << (best ? " class=\"best\"" : "") << ">" << (best ? "&#9733; " : "")
        << (std::isfinite(overall[v]) ? fmt(overall[v]) : "<span class=\"muted\">&mdash;</span>")
        << "</td></tr>\n";
    }
    h << "</table>\n";
  }

  // Paired comparison.
  const int a = variant_index(e, e.compare.first), b = variant_index(e, e.compare.second);
  if (a >= 0 && b >= 0) {
    h << "<h2>Paired comparison: " << html(e.compare.first) << " &minus; " << html(e.compare.second)
      << "</h2>\n";
    h << "<p class=\"muted\">&Delta; = mean(" << html(e.compare.first) << ") &minus; mean("
      << html(e.compare.second)
      << ") on each dataset. It <b>exceeds the run-to-run spread</b> when |&Delta;| &gt; 2 SE, SE "
         "= sqrt(s<sub>a</sub>&sup2;/n<sub>a</sub> + "
         "s<sub>b</sub>&sup2;/n<sub>b</sub>) from the repeats' sample std; with fewer than 2 "
         "repeats the spread is unknown.</p>\n";
    for (const std::string& m : e.metrics) {
      const MetricDef* def = find_metric(m);
      h << "<h3>" << html(m) << (def->unit.empty() ? "" : " [" + def->unit + "]")
        << "</h3>\n<table><tr><th class=\"l\">dataset</th><th>" << html(e.compare.first)
        << "</th><th>" << html(e.compare.second)
        << "</th><th>&Delta;</th><th>2 SE</th><th>exceeds spread</th></tr>\n";
      int a_better = 0, counted = 0, significant = 0;
      for (std::size_t d = 0; d < e.datasets.size(); ++d) {
        const Comparison c = compare(vals.at(m)[a][d], vals.at(m)[b][d]);
        h << "<tr><td class=\"l\">" << html(e.datasets[d].name) << "</td>";
        if (c.a.n == 0 || c.b.n == 0) {
          h << "<td colspan=\"5\" class=\"muted\">no result for both</td></tr>\n";
          continue;
        }
        ++counted;
        if (def->lower_is_better ? c.diff < 0 : c.diff > 0) ++a_better;
        if (c.exceeds) ++significant;
        h << "<td>" << fmt(c.a.mean) << " &plusmn; " << fmt(c.a.std, "%.2g") << "</td><td>"
          << fmt(c.b.mean) << " &plusmn; " << fmt(c.b.std, "%.2g") << "</td><td>"
          << fmt(c.diff, "%+.4g") << "</td><td>" << (c.known ? fmt(2 * c.se, "%.2g") : "n/a")
          << "</td><td>"
          << (c.known ? (c.exceeds ? "<b>yes</b>" : "no") : "<span class=\"muted\">unknown</span>")
          << "</td></tr>\n";
      }
      h << "</table>\n";
      if (counted > 0 && def->lower_is_better) {
        h << "<p>" << html(e.compare.first) << " is better on " << a_better << " of " << counted
          << " datasets; the difference exceeds the spread on " << significant << ".</p>\n";
      }
    }
  }

  // Per-node timing.
  h << "<h2>Per-node timing</h2>\n<p class=\"muted\">From <code>furrow run --stats</code>, mean "
       "over the ok cells of each variant "
       "(all datasets and repeats). Wall time is the whole <code>furrow run</code> process.</p>\n";
  h << "<table><tr><th class=\"l\">variant</th><th class=\"l\">node</th><th "
       "class=\"l\">type</th><th>calls</th><th>p50 &micro;s</th>"
       "<th>p99 &micro;s</th><th>cells</th></tr>\n";
  for (std::size_t v = 0; v < e.variants.size(); ++v) {
    struct Acc {
      std::string type;
      double calls = 0, p50 = 0, p99 = 0;
      int n = 0;
    };
    std::vector<std::string> order;
    std::map<std::string, Acc> acc;
    double wall = 0;
    int cells = 0;
    for (const CellRecord& r : in.records) {
      if (!r.ok() || r.cell.variant != static_cast<int>(v)) continue;
      ++cells;
      wall += r.wall_s;
      for (const NodeTiming& t : r.timing) {
        if (!acc.count(t.id)) order.push_back(t.id);
        Acc& x = acc[t.id];
        x.type = t.type;
        x.calls += t.calls;
        x.p50 += t.p50_us;
        x.p99 += t.p99_us;
        ++x.n;
      }
    }
    if (cells == 0) continue;
    for (const std::string& id : order) {
      const Acc& x = acc[id];
      h << "<tr><td class=\"l\">" << html(e.variants[v].name) << "</td><td class=\"l\">" << html(id)
        << "</td><td class=\"l\">" << html(x.type) << "</td><td>" << fmt(x.calls / x.n, "%.0f")
        << "</td><td>" << fmt(x.p50 / x.n, "%.1f") << "</td><td>" << fmt(x.p99 / x.n, "%.1f")
        << "</td><td>" << x.n << "</td></tr>\n";
    }
    h << "<tr><td class=\"l\">" << html(e.variants[v].name)
      << "</td><td class=\"l\" colspan=\"2\"><i>wall time per cell</i></td><td colspan=\"3\">"
      << fmt(wall / cells, "%.3f") << " s</td><td>" << cells << "</td></tr>\n";
  }
  h << "</table>\n";

  // Failed cells.
  if (failed) {
    h << "<h2 class=\"bad\">Failed cells</h2>\n";
    for (const CellRecord& r : in.records) {
      if (r.status != "failed") continue;
      h << "<h3>cell " << r.cell.index << ": " << html(r.variant) << " / " << html(r.dataset)
        << " / repeat " << r.cell.repeat << "</h3>\n<p>" << html(r.message)
        << " &mdash; log: <code>" << html((r.dir / "run.log").string()) << "</code></p>\n<pre>"
        << html(r.log_tail) << "</pre>\n";
    }
  }

  // Plots.
  if (!plots.empty()) {
    h << "<h2>Plots per dataset</h2>\n<p class=\"muted\">First repeat of each variant, from "
         "<code>furrow eval --plots</code> "
         "(headline alignment: "
      << eval::to_string(e.eval.align) << ").</p>\n";
    for (std::size_t d = 0; d < e.datasets.size(); ++d) {
      bool any = false;
      for (std::size_t v = 0; v < e.variants.size(); ++v)
        any = any || plots.count({static_cast<int>(d), static_cast<int>(v)});
      if (!any) continue;
      h << "<h3>" << html(e.datasets[d].name) << "</h3>\n";
      for (std::size_t v = 0; v < e.variants.size(); ++v) {
        auto it = plots.find({static_cast<int>(d), static_cast<int>(v)});
        if (it == plots.end()) continue;
        h << "<div><b>" << html(e.variants[v].name) << "</b><br>";
        for (const std::string& p : it->second) {
          h << "<figure><a href=\"" << html(p) << "\"><img src=\"" << html(p) << "\" alt=\""
            << html(p) << "\"></a><figcaption>" << html(fs::path(p).stem().string())
            << "</figcaption></figure>";
        }
        h << "</div>\n";
      }
    }
  }
  h << "</body></html>\n";
  return h.str();
}

}  // namespace

Summary summarize(const std::vector<double>& values) {
  Summary s;
  s.n = static_cast<int>(values.size());
  if (s.n == 0) return s;
  double sum = 0;
  s.min = values[0];
  s.max = values[0];
  for (double v : values) {
    sum += v;
    s.min = std::min(s.min, v);
    s.max = std::max(s.max, v);
  }
  s.mean = sum / s.n;
  if (s.n > 1) {
    double ss = 0;
    for (double v : values) ss += (v - s.mean) * (v - s.mean);
    s.std = std::sqrt(ss / (s.n - 1));
  }
  return s;
}

std::string results_csv(const ReportInput& in) {
  std::ostringstream os;
  os << "index,variant,dataset,repeat,status";
  for (const std::string& m : in.experiment.metrics) os << "," << m;
  os << "\n";
  for (const CellRecord& r : in.records) {
    if (r.status != "ok" && r.status != "failed") continue;
    os << r.cell.index << "," << csv_field(r.variant) << "," << csv_field(r.dataset) << ","
       << r.cell.repeat << "," << r.status;
    for (const std::string& m : in.experiment.metrics) {
      os << ",";
      auto it = r.metrics.find(m);
      if (r.ok() && it != r.metrics.end() && std::isfinite(it->second))
        os << fmt(it->second, "%.10g");
    }
    os << "\n";
  }
  return os.str();
}

void write_report(const ReportInput& in, const fs::path& out) {
  std::error_code ec;
  fs::create_directories(out, ec);
  const Values vals = collect(in);
  const auto plots = copy_plots(in, out);
  write_text(out / "results.csv", results_csv(in));
  Json cells = Json::array();
  for (const CellRecord& r : in.records) {
    if (r.status != "missing") cells.push_back(record_json(r, fs::absolute(out)));
  }
  const Json results = {
      {"format", kFormat},
      {"fingerprint", in.fingerprint},
      {"shard", std::to_string(in.shard_k) + "/" + std::to_string(in.shard_n)},
      {"command", in.command},
      {"experiment", experiment_json(in)},
      {"cells", cells},
      {"summary", summary_json(in, vals)},
      {"comparison", comparison_json(in, vals)}};
  write_text(out / "results.json", results.dump(1) + "\n");
  write_text(out / "report.html", html_report(in, vals, plots));
}

ReportInput read_results_json(const fs::path& dir) {
  const fs::path file = dir / "results.json";
  std::ifstream f(file);
  if (!f) {
    throw std::runtime_error(file.string() +
                             ": cannot open (is this a `furrow ab` output folder?)");
  }
  Json root;
  try {
    root = Json::parse(f);
  } catch (const Json::parse_error& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  }
  try {
    if (root.value("format", "") != kFormat) {
      throw std::runtime_error(file.string() + ": not a " + std::string(kFormat) + " document");
    }
    ReportInput in;
    in.fingerprint = root.at("fingerprint").get<std::string>();
    in.command = root.value("command", "");
    const Json& x = root.at("experiment");
    Experiment& e = in.experiment;
    e.name = x.at("name").get<std::string>();
    e.file = x.value("file", "");
    e.description = x.value("description", "");
    e.reference = x.value("reference", "");
    e.repeats = x.at("repeats").get<int>();
    for (const std::string& name : x.at("metrics").get<std::vector<std::string>>()) {
      if (!find_metric(name))
        throw std::runtime_error(file.string() + ": unknown metric '" + name + "'");
      e.metrics.push_back(name);
    }
    if (x.value("compare", Json::array()).size() == 2) {
      e.compare = {x["compare"][0].get<std::string>(), x["compare"][1].get<std::string>()};
    }
    for (const Json& v : x.at("variants")) {
      Variant var;
      var.name = v.at("name").get<std::string>();
      var.graph = v.at("graph").get<std::string>();
      var.trajectory = v.value("trajectory", "trajectory.tum");
      var.sets = v.value("set", std::vector<std::string>{});
      var.vars = v.value("var", std::map<std::string, std::string>{});
      e.variants.push_back(var);
    }
    for (const Json& d : x.at("datasets")) {
      Dataset ds;
      ds.name = d.at("name").get<std::string>();
      ds.folder = d.value("path", "");
      ds.scenario = d.value("scenario", "");
      ds.seed = d.at("seed").get<std::int64_t>();
      ds.seed_per_repeat = d.value("seed_per_repeat", false);
      ds.sets = d.value("set", std::vector<std::string>{});
      ds.vars = d.value("var", std::map<std::string, std::string>{});
      e.datasets.push_back(ds);
    }
    const std::vector<Cell> cells = make_cells(e);
    in.records.resize(cells.size());
    for (std::size_t i = 0; i < cells.size(); ++i) {
      in.records[i].cell = cells[i];
      in.records[i].variant = e.variants[cells[i].variant].name;
      in.records[i].dataset = e.datasets[cells[i].dataset].name;
    }
    for (const Json& c : root.value("cells", Json::array())) {
      CellRecord r = record_from_json(c, fs::absolute(dir));
      if (r.cell.index < 0 || r.cell.index >= static_cast<int>(cells.size())) {
        throw std::runtime_error(file.string() + ": cell index " + std::to_string(r.cell.index) +
                                 " out of range");
      }
      in.records[r.cell.index] = r;
    }
    return in;
  } catch (const Json::exception& e) {
    throw std::runtime_error(file.string() + ": malformed results: " + e.what());
  }
}

}  // namespace furrow::ab
