// SPDX-License-Identifier: Apache-2.0
#include "furrow/eval/eval_cli.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "furrow/cli_parse.hpp"
#include "furrow/eval/report.hpp"
#include "furrow/eval/trajectory.hpp"

extern char** environ;

#ifndef FURROW_EVAL_SOURCE_SCRIPT
#define FURROW_EVAL_SOURCE_SCRIPT ""
#endif

namespace furrow::eval {
namespace {

namespace fs = std::filesystem;

constexpr const char* kScriptName = "plot_eval.py";
constexpr int kExitOk = 0;
constexpr int kExitData = 1;

struct CliArgs {
  std::string est;
  std::string gt;
  std::string json;
  std::string plots;
  EvalOptions options;
};

bool parse_number(const std::string& text, double* v) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  *v = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size() && errno != ERANGE && std::isfinite(*v);
}

// "1,2,5" -> {1, 2, 5}; false unless every item is a positive number.
bool parse_positive_list(const std::string& text, std::vector<double>* out) {
  out->clear();
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    double v = 0;
    if (!parse_number(item, &v) || v <= 0) return false;
    out->push_back(v);
  }
  return !out->empty();
}

CLI::Validator positive_list(const std::string& what) {
  return cli::check([what](const std::string& v) -> std::string {
    std::vector<double> list;
    return parse_positive_list(v, &list) ? "" : "must be " + what + " separated by commas, got '" + v + "'";
  });
}

// Fills `a`; nullopt: evaluate, else the exit status (after --help or a usage error).
std::optional<int> parse_args(const std::vector<std::string>& args, CliArgs& a, std::ostream& out,
                              std::ostream& err) {
  cli::App app("furrow eval", eval_usage());
  app.add_option("--est", a.est, "estimated trajectory (TUM)")->type_name("FILE");
  app.add_option("--gt", a.gt, "ground truth (TUM); interpolated at the estimate's stamps")
      ->type_name("FILE");
  app.add_option_function<std::string>(
         "--align", [&a](const std::string& v) { parse_align_mode(v, &a.options.align); },
         "headline variant, used for the plots (default se2); both variants are always reported")
      ->type_name("none|se2")
      ->check(cli::check([](const std::string& v) -> std::string {
        AlignMode m;
        return parse_align_mode(v, &m) ? "" : "must be 'none' or 'se2', got '" + v + "'";
      }));
  app.add_option_function<std::string>(
         "--tolerance",
         [&a](const std::string& v) { parse_number(v, &a.options.association.tolerance_s); },
         "association tolerance at the ends and across ground-truth gaps (default 0.02)")
      ->type_name("SECONDS")
      ->check(cli::check([](const std::string& v) -> std::string {
        double t = 0;
        return parse_number(v, &t) && t >= 0
                   ? ""
                   : "must be a non-negative number of seconds, got '" + v + "'";
      }));
  app.add_option_function<std::string>(
         "--segments",
         [&a](const std::string& v) { parse_positive_list(v, &a.options.segments.lengths_m); },
         "relative-error segment lengths in metres, comma separated (default 1,2,5,10,20)")
      ->type_name("LIST")
      ->check(positive_list("positive lengths in metres"));
  app.add_option_function<std::string>(
         "--heading-intervals",
         [&a](const std::string& v) { parse_positive_list(v, &a.options.heading_intervals_s); },
         "heading-increment RMS error over these durations in seconds, comma separated (default 1)")
      ->type_name("LIST")
      ->check(positive_list("positive durations in seconds"));
  app.add_option("--json", a.json,
                 "also write the full report as JSON ('-': to stdout instead of the table)")
      ->type_name("FILE");
  app.add_option("--plots", a.plots,
                 "write associated.csv, the aligned estimate and trajectory.png, "
                 "error_vs_distance.png, error_cdf.png, error_path.png (needs python3 with "
                 "matplotlib)")
      ->type_name("DIR");
  app.footer(
      "exit status: 0 success, 1 data error (bad file, no overlap), 2 usage error\n"
      "See docs/evaluation.md for the definitions.");
  if (auto done = cli::parse(app, args, out, err, " (files are given with --est / --gt)")) {
    return done;
  }
  if (a.est.empty()) return cli::usage_error(app, "--est FILE is required", err);
  if (a.gt.empty()) return cli::usage_error(app, "--gt FILE is required", err);
  return std::nullopt;
}

// Runs argv (argv[0] looked up on PATH) with stdin from /dev/null and stdout + stderr to
// `log_path`; returns the exit status, or -1 when it could not be started.
int run_process(const std::vector<std::string>& argv, const std::string& log_path) {
  std::vector<char*> cargv;
  cargv.reserve(argv.size() + 1);
  for (const std::string& s : argv) cargv.push_back(const_cast<char*>(s.c_str()));
  cargv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, cargv[0], &actions, nullptr, cargv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return -1;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return -1;
  }
  if (WIFEXITED(status)) {
    // posix_spawnp reports a missing program as exit 127 from the child on glibc.
    return WEXITSTATUS(status) == 127 ? -1 : WEXITSTATUS(status);
  }
  return -1;
}

std::string read_tail(const std::string& path, std::size_t max_chars) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  std::string text = s.str();
  if (text.size() > max_chars) text = "..." + text.substr(text.size() - max_chars);
  return text;
}

fs::path executable_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

void write_text_file(const fs::path& path, const std::string& text) {
  std::ofstream f(path);
  if (!f) throw EvalError(path.string() + ": cannot open for writing");
  f << text;
  f.flush();
  if (!f) throw EvalError(path.string() + ": write failed");
}

// Writes the plot inputs and runs the script. Returns the exit status: 0 also when python3 or
// matplotlib is missing (warning on err), 1 when the script failed; throws EvalError on I/O.
int make_plots(const CliArgs& a, const EvalResult& result, const Trajectory& est,
               std::ostream& err) {
  const fs::path dir = a.plots;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw EvalError(dir.string() + ": cannot create the plots directory (" + ec.message() + ")");
  }
  const fs::path csv = dir / "associated.csv";
  write_text_file(csv, to_csv(result));
  const Se2& gt_T_est = result.primary().alignment.gt_T_est;
  Trajectory moved;
  moved.reserve(est.size());
  for (const StampedPose2& p : est) moved.push_back(gt_T_est.apply(p));
  write_tum(dir / (a.options.align == AlignMode::kSe2 ? "est_aligned.tum" : "est.tum"), moved,
            std::string("furrow eval: ") + a.est + " in the frame of " + a.gt + " (align " +
                to_string(a.options.align) + ")");

  std::vector<std::string> tried;
  const std::optional<std::string> python = find_plot_python(&tried);
  const std::optional<fs::path> script = find_plot_script();
  if (!python) {
    std::string list;
    for (const std::string& t : tried) list += (list.empty() ? "" : ", ") + t;
    err << "warning: plots skipped: no python3 with matplotlib found (tried " << list
        << "); install the Debian package python3-matplotlib or set FURROW_PYTHON. Metrics and "
        << csv.string() << " were written.\n";
    return kExitOk;
  }
  if (!script) {
    err << "warning: plots skipped: " << kScriptName << " not found (set FURROW_SCRIPTS_DIR to "
        << "the folder that holds it). Metrics and " << csv.string() << " were written.\n";
    return kExitOk;
  }
  const std::string log = (dir / "plot_eval.log").string();
  const int rc = run_process(
      {*python, script->string(), "--csv", csv.string(), "--out", dir.string(), "--align",
       to_string(a.options.align), "--est-name", fs::path(a.est).filename().string(), "--gt-name",
       fs::path(a.gt).filename().string()},
      log);
  if (rc != 0) {
    err << "error: the plot script failed (" << *python << ' ' << script->string() << ", exit "
        << rc << "); its output (" << log << "):\n"
        << read_tail(log, 4000) << "\nMetrics were written.\n";
    return kExitData;
  }
  std::error_code ignored;
  if (fs::file_size(log, ignored) == 0) fs::remove(log, ignored);  // keep only useful logs
  return kExitOk;
}

}  // namespace

std::string eval_usage() {
  return "usage: furrow eval --est EST.tum --gt GT.tum [options]\n"
         "\n"
         "Compares an estimated trajectory with ground truth (both TUM: t x y z qx qy qz qw,\n"
         "t in seconds) and prints ATE, relative error per segment length, final-position\n"
         "(loop-closure) error and heading error, unaligned and after SE(2) alignment, and the\n"
         "RMS error of the heading change over 1 s (alignment-free).\n";
}

std::optional<fs::path> find_plot_script() {
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("FURROW_SCRIPTS_DIR"); env != nullptr && *env != '\0') {
    candidates.push_back(fs::path(env) / kScriptName);
  }
  const fs::path exe_dir = executable_dir();
  if (!exe_dir.empty()) {
    candidates.push_back(exe_dir.parent_path() / "share" / "furrow" / "scripts" / kScriptName);
  }
  if (std::strlen(FURROW_EVAL_SOURCE_SCRIPT) > 0) candidates.push_back(FURROW_EVAL_SOURCE_SCRIPT);
  for (const fs::path& c : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(c, ec)) return c;
  }
  return std::nullopt;
}

std::optional<std::string> find_plot_python(std::vector<std::string>* tried) {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("FURROW_PYTHON"); env != nullptr && *env != '\0') {
    candidates.emplace_back(env);
  } else {
    // python3 on PATH first; the system one after it, because a pyenv or venv python3 on PATH
    // often lacks the Debian package python3-matplotlib.
    candidates = {"python3", "/usr/bin/python3"};
  }
  for (const std::string& c : candidates) {
    if (tried != nullptr) tried->push_back(c);
    if (run_process({c, "-c", "import matplotlib, numpy"}, "/dev/null") == 0) return c;
  }
  return std::nullopt;
}

int run_eval_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  CliArgs a;
  if (const auto done = parse_args(args, a, out, err)) return *done;
  try {
    const Trajectory est = read_tum(a.est);
    const Trajectory gt = read_tum(a.gt);
    const EvalResult result = evaluate(est, gt, a.options, a.est, a.gt);
    if (a.json == "-") {
      out << to_json(result);
    } else {
      out << to_text(result);
      if (!a.json.empty()) write_text_file(a.json, to_json(result));
    }
    out.flush();
    if (!a.plots.empty()) return make_plots(a, result, est, err);
    return kExitOk;
  } catch (const EvalError& e) {
    err << "furrow eval: " << e.what() << '\n';
    return kExitData;
  } catch (const std::exception& e) {
    err << "furrow eval: " << e.what() << '\n';
    return kExitData;
  }
}

}  // namespace furrow::eval
