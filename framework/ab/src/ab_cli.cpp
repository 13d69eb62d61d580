// SPDX-License-Identifier: Apache-2.0
#include "ab_cli.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <thread>

#include "furrow/ab/experiment.hpp"
#include "furrow/cli_parse.hpp"
#include "furrow/ab/report.hpp"
#include "furrow/ab/runner.hpp"

namespace furrow::ab {
namespace {

namespace fs = std::filesystem;
namespace cli = furrow::cli;

constexpr int kExitOk = 0;
constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;

struct CliArgs {
  bool merge = false;
  std::vector<std::string> positional;
  std::string out;
  int jobs = 0;
  int shard_k = 1, shard_n = 1;
  bool dry_run = false;
  bool no_plots = false;
  bool quiet = false;
  std::string furrow;
};

// "K/N" with 1 <= K <= N.
bool parse_shard(const std::string& s, int* k, int* n) {
  const auto slash = s.find('/');
  if (slash == std::string::npos) return false;
  char* end = nullptr;
  const long kk = std::strtol(s.c_str(), &end, 10);
  if (end != s.c_str() + slash || slash == 0) return false;
  const long nn = std::strtol(s.c_str() + slash + 1, &end, 10);
  if (*end != '\0' || slash + 1 == s.size() || nn < 1 || nn > 1000000 || kk < 1 || kk > nn) {
    return false;
  }
  *k = static_cast<int>(kk);
  *n = static_cast<int>(nn);
  return true;
}

// Fills `a`; nullopt: run, else the exit status (after --help or a usage error).
std::optional<int> parse_args(std::vector<std::string> args, CliArgs& a, std::ostream& out,
                              std::ostream& err) {
  if (!args.empty() && args[0] == "merge") {
    a.merge = true;
    args.erase(args.begin());
  }
  cli::App app(a.merge ? "furrow ab merge" : "furrow ab", ab_usage());
  app.add_option(a.merge ? "DIR" : "EXPERIMENT", a.positional,
                 a.merge ? "the shard folders to merge" : "the experiment file (YAML)")
      ->default_str("");
  app.add_option("-o,--out", a.out,
                 "output folder (runs/<variant>/<dataset>/<repeat>/, datasets/, report)")
      ->type_name("DIR");
  app.add_option("-j,--jobs", a.jobs,
                 "cells run in parallel (default: the experiment's 'jobs', else cores)")
      ->check(CLI::Range(1, 256))
      ->type_name("N")
      ->default_str("");
  app.add_option_function<std::string>(
         "--shard", [&a](const std::string& s) { parse_shard(s, &a.shard_k, &a.shard_n); },
         "run only the cells with index % N == K-1 (then `furrow ab merge`)")
      ->type_name("K/N")
      ->check(cli::check([](const std::string& s) -> std::string {
        int k = 0, n = 0;
        return parse_shard(s, &k, &n) ? "" : "expects K/N with 1 <= K <= N (e.g. 2/8), got '" + s + "'";
      }));
  app.add_flag("-n,--dry-run", a.dry_run, "list the cells and their commands, run nothing");
  app.add_flag("--no-plots", a.no_plots, "skip the per-dataset eval plots (python3 + matplotlib)");
  app.add_option("--furrow", a.furrow,
                 "the furrow binary to run cells with (default: this executable)")
      ->type_name("PATH");
  app.add_flag("-q,--quiet", a.quiet, "no progress bar");
  app.footer(
      "exit status: 0 every cell ok, 1 a cell failed (or is missing after merge),\n"
      "2 usage error or bad experiment file. See docs/experiments.md.");
  if (auto done = cli::parse(app, args, out, err)) return done;
  auto refuse = [&](const std::string& m) { return cli::usage_error(app, m, err); };
  if (a.merge) {
    if (a.positional.empty())
      return refuse("merge needs the shard folders: furrow ab merge DIR1 DIR2 ... --out DIR");
    if (a.out.empty()) return refuse("merge needs --out DIR");
    if (a.dry_run || a.shard_n != 1) return refuse("--dry-run and --shard do not apply to merge");
  } else {
    if (a.positional.size() != 1) return refuse("expected one experiment file");
    if (a.out.empty() && !a.dry_run) return refuse("--out DIR is required");
  }
  return std::nullopt;
}

std::string command_text(const std::vector<std::string>& args) {
  std::string s = "furrow ab";
  for (const std::string& a : args) s += " " + a;
  return s;
}

// The running furrow binary. Its resolved path reads better in logs; when the file was replaced
// since start (a rebuild: the link then ends in " (deleted)"), /proc/self/exe still runs it.
fs::path self_exe() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && fs::is_regular_file(p, ec)) return p;
  return "/proc/self/exe";
}

void print_header(const Experiment& e, std::size_t cells, std::ostream& out) {
  out << "experiment " << e.name << " (" << e.file.string() << "): " << e.variants.size()
      << " variants x " << e.datasets.size() << " datasets x " << e.repeats
      << " repeats = " << cells << " cells\n";
}

int dry_run(const Experiment& e, const CliArgs& a, std::ostream& out, std::ostream& err) {
  const std::vector<Cell> cells = make_cells(e);
  print_header(e, cells.size(), out);
  for (const std::string& m : missing_inputs(e)) out << "  note: " << m << " does not exist yet\n";
  const int width = 18;
  out << std::left << std::setw(6) << "cell" << std::setw(7) << "shard" << std::setw(width)
      << "variant" << std::setw(width) << "dataset" << std::setw(7) << "repeat" << std::setw(6)
      << "state"
      << "command\n";
  int in_shard = 0;
  for (const Cell& c : cells) {
    const Variant& v = e.variants[c.variant];
    const Dataset& d = e.datasets[c.dataset];
    const bool mine = c.index % a.shard_n == a.shard_k - 1;
    in_shard += mine ? 1 : 0;
    std::string state = "todo";
    if (!a.out.empty()) {
      std::error_code ec;
      if (fs::exists(cell_dir(a.out, e, c) / "cell.json", ec)) state = "done";
    }
    std::ostringstream cmd;
    cmd << "furrow run " << v.graph.string() << " --var dataset="
        << (d.simulated() ? dataset_dir("<out>", d, c.repeat).string() + " (sim " +
                                d.scenario.filename().string() + " --seed " +
                                std::to_string(d.seed_for(c.repeat)) + ")"
                          : d.folder.string());
    for (const std::string& s : v.sets) cmd << " --set " << expand_placeholders(s, c, e);
    for (const std::string& s : d.sets) cmd << " --set " << expand_placeholders(s, c, e);
    if (v.trajectory != "trajectory.tum") cmd << "  [evaluates " << v.trajectory << "]";
    std::map<std::string, std::string> vars = v.vars;
    for (const auto& [k, val] : d.vars) vars[k] = val;
    for (const auto& [k, val] : vars)
      cmd << " --var " << k << "=" << expand_placeholders(val, c, e);
    out << std::left << std::setw(6) << c.index << std::setw(7)
        << (mine ? std::to_string(a.shard_k) + "/" + std::to_string(a.shard_n) : "-")
        << std::setw(width) << v.name << std::setw(width) << d.name << std::setw(7) << c.repeat
        << std::setw(6) << state << cmd.str() << "\n";
  }
  out << in_shard << " of " << cells.size() << " cells in shard " << a.shard_k << "/" << a.shard_n
      << "; metrics: ";
  for (std::size_t i = 0; i < e.metrics.size(); ++i) out << (i ? ", " : "") << e.metrics[i];
  out << "\n";
  return kExitOk;
}

int run_experiment(const CliArgs& a, const std::vector<std::string>& args, std::ostream& out,
                   std::ostream& err) {
  Experiment e;
  try {
    e = parse_experiment_file(a.positional[0]);
  } catch (const ExperimentError& ex) {
    err << ex.what() << "\n";
    return kExitUsage;
  }
  if (a.dry_run) return dry_run(e, a, out, err);

  const fs::path dir = fs::absolute(a.out);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) {
    err << "furrow ab: cannot create " << dir.string() << ": " << ec.message() << "\n";
    return kExitFailed;
  }
  fs::copy_file(a.positional[0], dir / "experiment.yaml", fs::copy_options::overwrite_existing, ec);

  RunSettings s;
  s.out = dir;
  s.furrow = a.furrow.empty() ? self_exe() : fs::absolute(a.furrow);
  s.jobs = a.jobs > 0 ? a.jobs
                      : (e.jobs > 0 ? e.jobs : std::max(1u, std::thread::hardware_concurrency()));
  s.shard_k = a.shard_k;
  s.shard_n = a.shard_n;
  s.plots = !a.no_plots;
  s.progress = !a.quiet;

  const std::vector<Cell> all = make_cells(e);
  const std::vector<Cell> mine = shard_cells(all, a.shard_k, a.shard_n);
  print_header(e, all.size(), err);
  if (a.shard_n > 1)
    err << "shard " << a.shard_k << "/" << a.shard_n << ": " << mine.size() << " cells\n";
  for (const std::string& m : missing_inputs(e))
    err << "furrow ab: warning: " << m << " does not exist\n";

  std::vector<CellRecord> done = run_cells(e, mine, s, err);

  ReportInput in;
  in.experiment = e;
  in.fingerprint = fingerprint(e);
  in.command = command_text(args);
  in.shard_k = a.shard_k;
  in.shard_n = a.shard_n;
  in.records.resize(all.size());
  for (const Cell& c : all) {
    in.records[c.index].cell = c;
    in.records[c.index].variant = e.variants[c.variant].name;
    in.records[c.index].dataset = e.datasets[c.dataset].name;
  }
  int failed = 0, reused = 0;
  for (CellRecord& r : done) {
    if (!r.ok()) ++failed;
    if (r.reused) ++reused;
    in.records[r.cell.index] = std::move(r);
  }
  try {
    write_report(in, dir);
  } catch (const std::exception& ex) {
    err << "furrow ab: " << ex.what() << "\n";
    return kExitFailed;
  }
  out << mine.size() - failed << " of " << mine.size() << " cells ok";
  if (reused) out << " (" << reused << " already done, not rerun)";
  if (failed) out << ", " << failed << " failed";
  out << "\nreport: " << (dir / "report.html").string() << "\n";
  for (const CellRecord& r : in.records) {
    if (r.status == "failed") {
      err << "furrow ab: cell " << r.cell.index << " (" << r.variant << " / " << r.dataset << " / "
          << r.cell.repeat << ") failed: " << r.message << "; log " << (r.dir / "run.log").string()
          << "\n";
    }
  }
  return failed ? kExitFailed : kExitOk;
}

int merge(const CliArgs& a, const std::vector<std::string>& args, std::ostream& out,
          std::ostream& err) {
  ReportInput merged;
  bool first = true;
  for (const std::string& d : a.positional) {
    ReportInput part;
    try {
      part = read_results_json(d);
    } catch (const std::exception& ex) {
      err << "furrow ab merge: " << ex.what() << "\n";
      return kExitUsage;
    }
    if (first) {
      merged = part;
      first = false;
      continue;
    }
    if (part.fingerprint != merged.fingerprint) {
      err << "furrow ab merge: " << d << " holds a different experiment (fingerprint "
          << part.fingerprint << ", expected " << merged.fingerprint << " from " << a.positional[0]
          << "): variants, datasets, repeats or metrics differ\n";
      return kExitUsage;
    }
    for (std::size_t i = 0; i < part.records.size(); ++i) {
      CellRecord& have = merged.records[i];
      const CellRecord& add = part.records[i];
      // An ok result wins over a failed one, a failed one over none.
      if (add.ok() && !have.ok())
        have = add;
      else if (add.status == "failed" && have.status == "missing")
        have = add;
    }
  }
  merged.shard_k = 1;
  merged.shard_n = 1;
  merged.command = command_text(args);
  const fs::path dir = fs::absolute(a.out);
  try {
    write_report(merged, dir);
  } catch (const std::exception& ex) {
    err << "furrow ab merge: " << ex.what() << "\n";
    return kExitFailed;
  }
  int ok = 0, failed = 0, missing = 0;
  for (const CellRecord& r : merged.records) {
    if (r.ok())
      ++ok;
    else if (r.status == "failed")
      ++failed;
    else
      ++missing;
  }
  out << "merged " << a.positional.size() << " folders: " << ok << " of " << merged.records.size()
      << " cells ok";
  if (failed) out << ", " << failed << " failed";
  if (missing) out << ", " << missing << " missing (run their shards)";
  out << "\nreport: " << (dir / "report.html").string() << "\n";
  return failed || missing ? kExitFailed : kExitOk;
}

}  // namespace

std::string ab_usage() {
  return "usage: furrow ab EXPERIMENT.yaml --out DIR [--jobs N] [--shard K/N] [--dry-run]\n"
         "       furrow ab merge DIR1 DIR2 ... --out DIR\n"
         "\n"
         "Runs every variant of an experiment on every dataset (and repeat) as a `furrow run`\n"
         "subprocess, evaluates each trajectory.tum against the dataset's groundtruth.tum and\n"
         "writes DIR/report.html, DIR/results.csv and DIR/results.json. Cells already done in\n"
         "DIR are not rerun.\n";
}

int run_ab_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  CliArgs a;
  if (const auto done = parse_args(args, a, out, err)) return *done;
  try {
    return a.merge ? merge(a, args, out, err) : run_experiment(a, args, out, err);
  } catch (const std::exception& ex) {
    err << "furrow ab: " << ex.what() << "\n";
    return kExitFailed;
  }
}

}  // namespace furrow::ab
