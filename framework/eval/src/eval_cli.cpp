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
constexpr int kExitUsage = 2;

struct CliArgs {
  std::string est;
  std::string gt;
  std::string json;
  std::string plots;
  EvalOptions options;
  bool help = false;
};

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

bool parse_number(const std::string& text, double* v) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  *v = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size() && errno != ERANGE && std::isfinite(*v);
}

CliArgs parse_args(const std::vector<std::string>& args) {
  CliArgs a;
  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string opt = args[i];
    std::string value;
    bool has_inline_value = false;
    if (opt.rfind("--", 0) == 0) {
      const std::size_t eq = opt.find('=');
      if (eq != std::string::npos) {
        value = opt.substr(eq + 1);
        opt.resize(eq);
        has_inline_value = true;
      }
    }
    auto take = [&]() -> std::string {
      if (has_inline_value) return value;
      if (i + 1 >= args.size()) throw UsageError(opt + " needs a value");
      return args[++i];
    };
    if (opt == "--help" || opt == "-h") {
      a.help = true;
    } else if (opt == "--est") {
      a.est = take();
    } else if (opt == "--gt") {
      a.gt = take();
    } else if (opt == "--json") {
      a.json = take();
    } else if (opt == "--plots") {
      a.plots = take();
    } else if (opt == "--align") {
      const std::string v = take();
      if (!parse_align_mode(v, &a.options.align)) {
        throw UsageError("--align must be 'none' or 'se2', got '" + v + "'");
      }
    } else if (opt == "--tolerance") {
      const std::string v = take();
      double t = 0;
      if (!parse_number(v, &t) || t < 0) {
        throw UsageError("--tolerance must be a non-negative number of seconds, got '" + v + "'");
      }
      a.options.association.tolerance_s = t;
    } else if (opt == "--segments") {
      const std::string v = take();
      std::vector<double> lengths;
      std::stringstream in(v);
      std::string item;
      while (std::getline(in, item, ',')) {
        double l = 0;
        if (!parse_number(item, &l) || l <= 0) {
          throw UsageError(
              "--segments must be positive lengths in metres separated by commas, "
              "got '" +
              v + "'");
        }
        lengths.push_back(l);
      }
      if (lengths.empty()) throw UsageError("--segments needs at least one length");
      a.options.segments.lengths_m = lengths;
    } else if (opt == "--heading-intervals") {
      const std::string v = take();
      std::vector<double> intervals;
      std::stringstream in(v);
      std::string item;
      while (std::getline(in, item, ',')) {
        double s = 0;
        if (!parse_number(item, &s) || s <= 0) {
          throw UsageError(
              "--heading-intervals must be positive durations in seconds separated by commas, "
              "got '" +
              v + "'");
        }
        intervals.push_back(s);
      }
      if (intervals.empty()) throw UsageError("--heading-intervals needs at least one duration");
      a.options.heading_intervals_s = intervals;
    } else if (opt.rfind("-", 0) == 0) {
      throw UsageError("unknown option '" + opt + "'");
    } else {
      throw UsageError("unexpected argument '" + opt + "' (files are given with --est / --gt)");
    }
  }
  if (!a.help) {
    if (a.est.empty()) throw UsageError("--est FILE is required");
    if (a.gt.empty()) throw UsageError("--gt FILE is required");
  }
  return a;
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
         "RMS error of the heading change over 1 s (alignment-free).\n"
         "\n"
         "options:\n"
         "  --est FILE            estimated trajectory (TUM)\n"
         "  --gt FILE             ground truth (TUM); interpolated at the estimate's stamps\n"
         "  --align none|se2      headline variant, used for the plots (default se2); both\n"
         "                        variants are always reported\n"
         "  --tolerance SECONDS   association tolerance at the ends and across ground-truth\n"
         "                        gaps (default 0.02)\n"
         "  --segments LIST       relative-error segment lengths in metres, comma separated\n"
         "                        (default 1,2,5,10,20)\n"
         "  --heading-intervals LIST  heading-increment RMS error over these durations in\n"
         "                        seconds, comma separated (default 1)\n"
         "  --json FILE           also write the full report as JSON ('-': to stdout instead\n"
         "                        of the table)\n"
         "  --plots DIR           write associated.csv, the aligned estimate and trajectory.png,\n"
         "                        error_vs_distance.png, error_cdf.png, error_path.png\n"
         "                        (needs python3 with matplotlib)\n"
         "  -h, --help            this text\n"
         "\n"
         "exit status: 0 success, 1 data error (bad file, no overlap), 2 usage error\n"
         "See docs/evaluation.md for the definitions.\n";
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
  try {
    a = parse_args(args);
  } catch (const UsageError& e) {
    err << "furrow eval: " << e.what() << "\n\n" << eval_usage();
    return kExitUsage;
  }
  if (a.help) {
    out << eval_usage();
    return kExitOk;
  }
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
