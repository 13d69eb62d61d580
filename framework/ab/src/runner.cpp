// SPDX-License-Identifier: Apache-2.0
#include "furrow/ab/runner.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "furrow/eval/eval_cli.hpp"
#include "furrow/eval/report.hpp"
#include "furrow/eval/trajectory.hpp"

extern char** environ;

namespace furrow::ab {

using Json = nlohmann::ordered_json;

namespace {

namespace fs = std::filesystem;

constexpr const char* kDoneMarker = "cell.json";
constexpr const char* kSimDoneMarker = ".furrow_ab_sim_done";
constexpr std::size_t kLogTailChars = 3000;

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_file(const fs::path& p, const std::string& text) {
  const fs::path tmp = p.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    f << text;
    f.flush();
    if (!f) throw std::runtime_error(p.string() + ": write failed");
  }
  fs::rename(tmp, p);  // the marker appears complete or not at all
}

// The last `max_chars` of a log, as printable ASCII (the report and JSON stay valid).
std::string log_tail(const fs::path& p, std::size_t max_chars = kLogTailChars) {
  std::string text = read_file(p);
  if (text.size() > max_chars) {
    text = text.substr(text.size() - max_chars);
    const auto nl = text.find('\n');
    if (nl != std::string::npos && nl + 1 < text.size()) text = "...\n" + text.substr(nl + 1);
  }
  for (char& c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (u == '\r')
      c = '\n';
    else if ((u < 32 && c != '\n' && c != '\t') || u >= 127)
      c = '?';
  }
  return text;
}

struct ProcessResult {
  bool started = false;
  bool timed_out = false;
  int exit_code = -1;  // -1: killed by a signal or not started
  int signal = 0;
  double wall_s = 0;
};

// Runs argv[0] (a path, no shell, no PATH lookup) with stdin from /dev/null and stdout + stderr
// appended to `log`. Polls so that a timeout can kill it.
ProcessResult run_process(const std::vector<std::string>& argv, const fs::path& log,
                          double timeout_s) {
  ProcessResult r;
  std::vector<char*> cargv;
  for (const std::string& s : argv) cargv.push_back(const_cast<char*>(s.c_str()));
  cargv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  const auto t0 = std::chrono::steady_clock::now();
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, cargv[0], &actions, nullptr, cargv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    std::ofstream(log, std::ios::app)
        << "furrow ab: cannot start " << argv[0] << ": " << std::strerror(rc) << "\n";
    return r;
  }
  r.started = true;
  int status = 0;
  if (timeout_s <= 0) {
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
  } else {
    while (true) {
      const pid_t w = waitpid(pid, &status, WNOHANG);
      if (w == pid || (w < 0 && errno != EINTR)) break;
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (elapsed > timeout_s && !r.timed_out) {
        r.timed_out = true;
        kill(pid, SIGTERM);
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
        kill(pid, SIGKILL);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  return r;
}

// "3/8 cells [#####.....] 1 failed" on one line, redrawn in place.
class Progress {
 public:
  Progress(std::ostream& err, std::size_t total, std::string what, bool enabled)
      : err_(err), total_(total), what_(std::move(what)), enabled_(enabled) {}
  void tick(bool failed) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++done_;
    if (failed) ++failed_;
    draw();
  }
  void start() {
    std::lock_guard<std::mutex> lock(mutex_);
    draw();
  }
  void finish() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (enabled_ && total_ > 0) err_ << "\n";
    err_.flush();
  }

 private:
  void draw() {
    if (!enabled_ || total_ == 0) return;
    constexpr std::size_t kWidth = 30;
    const std::size_t fill = done_ * kWidth / total_;
    err_ << "\r" << what_ << " [" << std::string(fill, '#') << std::string(kWidth - fill, '.')
         << "] " << done_ << "/" << total_;
    if (failed_ > 0) err_ << " (" << failed_ << " failed)";
    err_ << std::flush;
  }
  std::ostream& err_;
  std::mutex mutex_;
  std::size_t total_, done_ = 0, failed_ = 0;
  std::string what_;
  bool enabled_;
};

// Runs task(i) for i in [0, n) on at most `jobs` threads.
template <class F>
void parallel_for(std::size_t n, int jobs, F task) {
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t i = next++; i < n; i = next++) task(i);
  };
  const std::size_t threads = std::min<std::size_t>(n, static_cast<std::size_t>(std::max(1, jobs)));
  std::vector<std::thread> pool;
  for (std::size_t t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
}

std::string describe_failure(const ProcessResult& p, const std::string& what) {
  if (!p.started) return what + " could not be started";
  if (p.timed_out) return what + " timed out";
  if (p.signal != 0) return what + " was killed by signal " + std::to_string(p.signal);
  return what + " exited with status " + std::to_string(p.exit_code);
}

// A number of a record: null (a non-finite value, JSON has none) or absent reads as NaN.
double num(const Json& j, const char* key) {
  const auto it = j.find(key);
  return it == j.end() || !it->is_number() ? std::numeric_limits<double>::quiet_NaN()
                                            : it->get<double>();
}

}  // namespace

std::vector<Cell> shard_cells(const std::vector<Cell>& cells, int k, int n) {
  std::vector<Cell> out;
  for (const Cell& c : cells) {
    if (c.index % n == k - 1) out.push_back(c);
  }
  return out;
}

fs::path cell_dir(const fs::path& out, const Experiment& e, const Cell& c) {
  return out / "runs" / e.variants[c.variant].name / e.datasets[c.dataset].name /
         std::to_string(c.repeat);
}

fs::path dataset_dir(const fs::path& out, const Dataset& d, int repeat) {
  if (!d.simulated()) return d.folder;
  if (!d.seed_per_repeat) return out / "datasets" / d.name;
  return out / "datasets" / (d.name + "_s" + std::to_string(d.seed_for(repeat)));
}

std::vector<NodeTiming> parse_stats_table(const std::string& log) {
  std::vector<NodeTiming> rows;
  std::istringstream in(log);
  std::string line;
  bool inside = false;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::vector<std::string> w;
    for (std::string x; words >> x;) w.push_back(x);
    if (w.size() >= 5 && w[0] == "node" && w[1] == "type" && w[2] == "calls") {
      inside = true;
      rows.clear();  // keep the last table
      continue;
    }
    if (!inside) continue;
    if (w.empty() || (w.size() >= 2 && w[0] == "wall" && w[1] == "time")) {
      inside = false;
      continue;
    }
    if (line[0] == ' ' || w.size() < 8) continue;  // a counter line "   name = value"
    NodeTiming t;
    t.id = w[0];
    t.type = w[1];
    t.calls = std::strtod(w[2].c_str(), nullptr);
    t.p50_us = std::strtod(w[4].c_str(), nullptr);
    t.p99_us = std::strtod(w[5].c_str(), nullptr);
    rows.push_back(t);
  }
  return rows;
}

Json record_json(const CellRecord& r, const fs::path& relative_to) {
  Json timing = Json::array();
  for (const NodeTiming& t : r.timing) {
    timing.push_back({{"node", t.id},
                      {"type", t.type},
                      {"calls", t.calls},
                      {"p50_us", t.p50_us},
                      {"p99_us", t.p99_us}});
  }
  return {{"index", r.cell.index},
          {"variant", r.variant},
          {"dataset", r.dataset},
          {"repeat", r.cell.repeat},
          {"variant_index", r.cell.variant},
          {"dataset_index", r.cell.dataset},
          {"status", r.status},
          {"exit_code", r.exit_code},
          {"wall_s", r.wall_s},
          {"message", r.message},
          {"dir", r.dir.empty() ? "" : r.dir.lexically_relative(relative_to).string()},
          {"metrics", Json(r.metrics)},
          {"timing", timing},
          {"plots", r.plots},
          {"log_tail", r.log_tail}};
}

std::string record_to_json(const CellRecord& r, const fs::path& relative_to) {
  return record_json(r, relative_to).dump(2);
}

CellRecord record_from_json(const Json& n, const fs::path& base_dir) {
  CellRecord r;
  r.cell.index = n.at("index").get<int>();
  r.cell.repeat = n.at("repeat").get<int>();
  r.cell.variant = n.at("variant_index").get<int>();
  r.cell.dataset = n.at("dataset_index").get<int>();
  r.variant = n.at("variant").get<std::string>();
  r.dataset = n.at("dataset").get<std::string>();
  r.status = n.at("status").get<std::string>();
  r.exit_code = n.at("exit_code").get<int>();
  r.wall_s = num(n, "wall_s");
  r.message = n.value("message", "");
  const std::string dir = n.value("dir", "");
  if (!dir.empty()) r.dir = (base_dir / dir).lexically_normal();
  const Json metrics = n.value("metrics", Json::object());  // items() refers to it
  for (const auto& [k, v] : metrics.items()) {
    r.metrics[k] = v.is_number() ? v.get<double>() : std::numeric_limits<double>::quiet_NaN();
  }
  for (const Json& t : n.value("timing", Json::array())) {
    r.timing.push_back(NodeTiming{t.at("node").get<std::string>(), t.at("type").get<std::string>(),
                                  num(t, "calls"), num(t, "p50_us"), num(t, "p99_us")});
  }
  for (const Json& p : n.value("plots", Json::array())) r.plots.push_back(p.get<std::string>());
  r.log_tail = n.value("log_tail", "");
  return r;
}

CellRecord record_from_json_text(const std::string& json, const fs::path& base_dir) {
  try {
    return record_from_json(Json::parse(json), base_dir);
  } catch (const Json::exception& e) {
    throw std::runtime_error(std::string("malformed cell record: ") + e.what());
  }
}

std::vector<CellRecord> run_cells(const Experiment& e, const std::vector<Cell>& cells,
                                  const RunSettings& s, std::ostream& err) {
  std::vector<CellRecord> records(cells.size());
  for (std::size_t i = 0; i < cells.size(); ++i) {
    records[i].cell = cells[i];
    records[i].variant = e.variants[cells[i].variant].name;
    records[i].dataset = e.datasets[cells[i].dataset].name;
    records[i].dir = fs::absolute(cell_dir(s.out, e, cells[i]));
  }

  // 1. Resume: a cell with its done marker and eval JSON is not rerun.
  std::vector<std::size_t> todo;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const fs::path dir = records[i].dir;
    std::error_code ec;
    if (fs::is_regular_file(dir / kDoneMarker, ec) && fs::is_regular_file(dir / "eval.json", ec)) {
      try {
        CellRecord r = record_from_json_text(read_file(dir / kDoneMarker), dir);
        if (r.ok() && r.cell.index == cells[i].index && r.variant == records[i].variant &&
            r.dataset == records[i].dataset) {
          r.dir = dir;
          r.reused = true;
          bool complete = true;
          for (const std::string& m : e.metrics) complete = complete && r.metrics.count(m) > 0;
          if (!complete) {
            // The experiment asks for a metric the record lacks: evaluate again, do not rerun.
            const fs::path gt = dataset_dir(s.out, e.datasets[cells[i].dataset], cells[i].repeat) /
                                "groundtruth.tum";
            const eval::EvalResult result =
                eval::evaluate(eval::read_tum(dir / e.variants[cells[i].variant].trajectory),
                               eval::read_tum(gt), e.eval);
            r.metrics.clear();
            for (const std::string& m : e.metrics) r.metrics[m] = find_metric(m)->get(result);
            write_file(dir / kDoneMarker, record_to_json(r, dir));
          }
          records[i] = std::move(r);
          continue;
        }
      } catch (const std::exception&) {
        // unreadable marker: run the cell again
      }
    }
    todo.push_back(i);
  }

  // 2. Simulate the datasets the remaining cells need (once per scenario and seed, cached).
  // Keyed by (dataset, seed): a dataset simulated per repeat has one folder per seed.
  using SimKey = std::pair<int, std::int64_t>;
  std::map<SimKey, int> need;  // -> a repeat that uses it
  for (std::size_t i : todo) {
    const Dataset& d = e.datasets[cells[i].dataset];
    if (d.simulated())
      need.emplace(SimKey{cells[i].dataset, d.seed_for(cells[i].repeat)}, cells[i].repeat);
  }
  std::map<SimKey, std::string> sim_failed;  // -> message
  std::vector<std::pair<SimKey, int>> sims;
  for (const auto& [key, repeat] : need) {
    std::error_code ec;
    if (!fs::exists(dataset_dir(s.out, e.datasets[key.first], repeat) / kSimDoneMarker, ec)) {
      sims.emplace_back(key, repeat);
    }
  }
  if (!sims.empty()) {
    std::mutex m;
    Progress progress(err, sims.size(), "simulating datasets", s.progress);
    progress.start();
    parallel_for(sims.size(), s.jobs, [&](std::size_t i) {
      const Dataset& d = e.datasets[sims[i].first.first];
      const std::int64_t seed = sims[i].first.second;
      const fs::path dir = dataset_dir(s.out, d, sims[i].second);
      const fs::path log = dir.string() + ".log";
      std::error_code ec;
      fs::remove_all(dir, ec);
      fs::create_directories(dir.parent_path(), ec);
      fs::remove(log, ec);
      const ProcessResult p = run_process({s.furrow.string(), "sim", d.scenario.string(), "--out",
                                           dir.string(), "--seed", std::to_string(seed), "--quiet"},
                                          log, 0);
      bool ok = p.started && p.exit_code == 0 && !p.timed_out;
      if (ok && !fs::is_regular_file(dir / "groundtruth.tum", ec)) {
        std::ofstream(log, std::ios::app) << "furrow ab: furrow sim wrote no groundtruth.tum\n";
        ok = false;
      }
      if (ok) {
        std::ofstream(dir / kSimDoneMarker) << d.scenario.string() << " seed " << seed << "\n";
      } else {
        std::lock_guard<std::mutex> lock(m);
        sim_failed[sims[i].first] = describe_failure(p, "furrow sim of " + d.scenario.string()) +
                                    " (log " + log.string() + ")\n" + log_tail(log);
      }
      progress.tick(!ok);
    });
    progress.finish();
  }

  // 3. Run the cells.
  Progress progress(err, cells.size(), "cells", s.progress);
  for (std::size_t i = 0; i < cells.size() - todo.size(); ++i) progress.tick(false);
  progress.start();
  parallel_for(todo.size(), s.jobs, [&](std::size_t t) {
    CellRecord& r = records[todo[t]];
    const Cell& c = r.cell;
    const Variant& v = e.variants[c.variant];
    const Dataset& d = e.datasets[c.dataset];
    const fs::path dir = r.dir;
    const fs::path log = dir / "run.log";
    auto fail = [&](const std::string& message, int exit_code) {
      r.status = "failed";
      r.message = message;
      r.exit_code = exit_code;
      std::error_code ec;
      if (fs::exists(log, ec)) r.log_tail = log_tail(log);
      try {
        write_file(dir / "failed.json", record_to_json(r, dir));
      } catch (const std::exception&) {
      }
      progress.tick(true);
    };
    std::error_code ec;
    fs::remove_all(dir, ec);
    fs::create_directories(dir, ec);
    if (ec) {
      r.status = "failed";
      r.message = "cannot create " + dir.string() + ": " + ec.message();
      progress.tick(true);
      return;
    }
    if (auto it = sim_failed.find(SimKey{c.dataset, d.seed_for(c.repeat)});
        it != sim_failed.end()) {
      r.log_tail = it->second;
      fail("dataset '" + d.name + "' could not be simulated", -1);
      return;
    }
    const fs::path data = dataset_dir(s.out, d, c.repeat);
    std::vector<std::string> argv = {s.furrow.string(),
                                     "run",
                                     v.graph.string(),
                                     "--var",
                                     "dataset=" + fs::absolute(data).string(),
                                     "--var",
                                     "out=" + dir.string(),
                                     "--stats"};
    if (e.threads > 0) {
      argv.push_back("--threads");
      argv.push_back(std::to_string(e.threads));
    }
    for (const std::string& p : e.plugin_path) {
      argv.push_back("--plugin-path");
      argv.push_back(p);
    }
    for (const auto* list : {&v.sets, &d.sets}) {
      for (const std::string& set : *list) {
        argv.push_back("--set");
        argv.push_back(expand_placeholders(set, c, e));
      }
    }
    std::map<std::string, std::string> vars = v.vars;
    for (const auto& [k, val] : d.vars) vars[k] = val;
    for (const auto& [k, val] : vars) {
      argv.push_back("--var");
      argv.push_back(k + "=" + expand_placeholders(val, c, e));
    }
    {
      std::ofstream l(log);
      l << "# furrow ab cell " << c.index << ": variant " << v.name << ", dataset " << d.name
        << ", repeat " << c.repeat << "\n#";
      for (const std::string& a : argv) l << " " << a;
      l << "\n";
    }
    const ProcessResult p = run_process(argv, log, e.timeout_s);
    r.wall_s = p.wall_s;
    const std::string log_text = read_file(log);
    r.timing = parse_stats_table(log_text);
    if (!p.started || p.timed_out || p.exit_code != 0) {
      // The run's own diagnostics (file:line:col of an invalid variant graph, the failing node)
      // belong in the cell's message, not only in its log.
      std::string why;
      std::istringstream lines(log_text);
      std::string line;
      int shown = 0;
      while (std::getline(lines, line) && shown < 5) {
        if (line.find(": error: ") != std::string::npos ||
            line.rfind("furrow: run failed: ", 0) == 0 || line.rfind("furrow: fatal: ", 0) == 0) {
          why += (shown++ ? "\n  " : ": ") + line;
        }
      }
      fail(describe_failure(p, "furrow run of " + v.graph.string()) + why, p.exit_code);
      return;
    }
    const fs::path est = dir / v.trajectory;
    const fs::path gt = data / "groundtruth.tum";
    try {
      if (!fs::is_regular_file(est, ec)) {
        throw eval::EvalError(est.string() + ": the graph wrote no " + v.trajectory +
                              " into ${out}");
      }
      const eval::Trajectory est_t = eval::read_tum(est);
      const eval::Trajectory gt_t = eval::read_tum(gt);
      const eval::EvalResult result =
          eval::evaluate(est_t, gt_t, e.eval, est.string(), gt.string());
      for (const std::string& m : e.metrics) r.metrics[m] = find_metric(m)->get(result);
      write_file(dir / "eval.json", eval::to_json(result));
    } catch (const std::exception& ex) {
      std::ofstream(log, std::ios::app) << "furrow ab: evaluation failed: " << ex.what() << "\n";
      fail(std::string("evaluation failed: ") + ex.what(), p.exit_code);
      return;
    }
    if (s.plots && e.plots && c.repeat == 0) {
      // Plots of the first repeat: a failure here is a warning in the log, not a failed cell.
      std::ostringstream plot_out, plot_err;
      const int rc =
          eval::run_eval_cli({"--est", est.string(), "--gt", gt.string(), "--plots",
                              (dir / "plots").string(), "--align", eval::to_string(e.eval.align)},
                             plot_out, plot_err);
      if (rc != 0 || !plot_err.str().empty()) {
        std::ofstream(log, std::ios::app) << "furrow ab: plots: " << plot_err.str();
      }
      for (const char* png :
           {"trajectory.png", "error_vs_distance.png", "error_cdf.png", "error_path.png"}) {
        if (fs::is_regular_file(dir / "plots" / png, ec))
          r.plots.push_back(std::string("plots/") + png);
      }
    }
    r.status = "ok";
    r.exit_code = 0;
    try {
      write_file(dir / kDoneMarker, record_to_json(r, dir));
    } catch (const std::exception& ex) {
      r.message = ex.what();  // the result stands; only resuming would rerun it
    }
    progress.tick(false);
  });
  progress.finish();
  return records;
}

}  // namespace furrow::ab
