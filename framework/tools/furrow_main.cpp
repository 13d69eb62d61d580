// SPDX-License-Identifier: Apache-2.0
// furrow: the command-line front end. `furrow --help` lists the verbs.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli_common.hpp"
#include "freeze.hpp"
#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/memory.hpp"
#include "furrow/registry.hpp"
#include "furrow/version.hpp"
#ifdef FURROW_HAVE_EVAL_CLI
#include "furrow/eval/eval_cli.hpp"
#endif
#ifdef FURROW_HAVE_SIM_CLI
#include "sim_cli.hpp"
#endif
#ifdef FURROW_HAVE_CALIBRATE_CLI
#include "calibrate_cli.hpp"
#endif
#ifdef FURROW_HAVE_AB_CLI
#include "ab_cli.hpp"
#endif
#ifdef FURROW_HAVE_VIEW_CLI
#include "furrow/view/view.hpp"
#endif
#ifdef FURROW_HAVE_IMPORT_CLI
#include "import_cli.hpp"
#endif

namespace {

std::atomic<bool> g_stop{false};
std::atomic<bool> g_force{false};

// First Ctrl-C / SIGTERM / SIGHUP: stop the sources and drain. Second: stop draining at once
// (outputs are still closed and kept). Third: the default action, the process ends now (output
// files still hold every line up to a fraction of a second before, in their .partial names).
extern "C" void on_signal(int sig) {
  if (!g_stop.exchange(true)) return;
  if (!g_force.exchange(true)) return;
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

constexpr const char* kUsage = R"(usage: furrow <verb> [options]

Verbs:
  run GRAPH      run a graph (replay a dataset, or live onboard)
  check GRAPH    validate a graph without running it
  dot GRAPH      print the graph as Graphviz DOT
  freeze GRAPH   write the graph with every ${var}, --set and default pinned (-o FILE, or stdout),
                 for deployment (docs/deploy.md)
  nodes [TYPE]   list node types found on the plugin path, or describe one (a type whose ports
                 come from its parameters, python.node, with them: --set module=F.py --set class=C);
                 --markdown [TYPE..]: the parameter tables of docs/ (all types without TYPE)
  eval           compare an estimated trajectory with ground truth (furrow eval --help)
  sim            simulate a scenario into a dataset (furrow sim --help)
  calibrate      chessboard camera / stereo calibration (furrow calibrate --help)
  ab             run an A/B experiment: variants x datasets -> report (furrow ab --help)
  view OUT       replay a finished run's output folder in the browser (furrow view --help)
  import         turn an outside recording into a dataset (furrow import --help)

Graph options (run, check, dot, freeze):
  --var NAME=VALUE        set ${NAME} in the graph file (repeatable)
  --set NODE.PARAM=VALUE  override a node parameter (repeatable)
  --plugin-path DIR       also load plugins from DIR (before FURROW_PLUGIN_PATH)
Run options:
  --mode replay|live      replay: every packet, deterministic (default); live: sensor-paced
  --threads N             worker threads (default: one per core)
  --realtime F            live mode: replay recorded sources at F x recorded speed (default 1)
  --stats                 print per-node calls, latency p50/p99, queue depth, drops
  --trace FILE            write a Chrome trace-event JSON (open it in Perfetto)
  --view PORT             serve the live view at http://127.0.0.1:PORT/ (0: any free port);
                          writes ${out}/view.json at the end for `furrow view` (docs/view.md)
  --view-bind ADDR        address the view listens on (default 127.0.0.1, loopback only)
  --view-wait             start the run once a browser has connected to the view
  --drain-timeout S       after Ctrl-C or a failure, wait at most S seconds (default 5) for
                          queued work; a node still stuck then is named and the run exits 1
  --allow-insecure-plugins  load plugin folders/files that every user may write (refused by
                          default; also FURROW_ALLOW_INSECURE_PLUGINS=1)
  --max-degraded F        fail (exit 1) when a node had no usable output on more than this share
                          of its calls, e.g. 0.05 (overrides the graph's `max_degraded`). Every
                          run warns once per node above 5 % and ends with a summary of them.

Plugins are searched in FURROW_PLUGIN_PATH (colon-separated) and next to this binary.
Ctrl-C (SIGINT), SIGTERM or SIGHUP drains and stops (exit 130); a second one stops without
draining.
Output files are written as <file>.partial while running and renamed when the run ends well;
a failed run keeps its .partial and leaves an earlier result alone (docs/graph_yaml.md).
Exit status: 0 success, 1 the run failed (a node error, a crash, a stuck node), 2 bad usage or
an invalid graph, 130 stopped by a signal.
)";

struct Args {
  std::string verb;
  std::vector<std::string> positional;
  furrow::GraphOptions graph;
  furrow::RunOptions run;
  std::vector<std::string> plugin_dirs;
  std::string output;  // freeze -o
  std::vector<std::string> graph_args;  // the --var/--set given, as typed (freeze header)
  bool help = false;
  int view_port = -1;  // --view: -1 = no view
  bool view_wait = false;
  std::string view_bind = "127.0.0.1";
  bool allow_insecure_plugins = false;
  bool markdown = false;  // nodes --markdown
};

int usage_error(const std::string& msg) {
  std::cerr << "furrow: " << msg << "\n(see furrow --help)\n";
  return 2;
}

std::optional<Args> parse_args(int argc, char** argv, int& status) {
  Args a;
  std::vector<std::string> v(argv + 1, argv + argc);
  if (v.empty()) {
    std::cerr << kUsage;
    status = 2;
    return std::nullopt;
  }
  a.verb = v[0];
  for (std::size_t i = 1; i < v.size(); ++i) {
    const std::string& s = v[i];
    auto value = [&](const char* name) -> std::optional<std::string> {
      if (i + 1 >= v.size()) {
        status = usage_error(std::string(name) + " needs a value");
        return std::nullopt;
      }
      return v[++i];
    };
    if (s == "--help" || s == "-h") {
      a.help = true;
    } else if (s == "--var") {
      auto x = value("--var");
      if (!x) return std::nullopt;
      const auto eq = x->find('=');
      if (eq == std::string::npos || eq == 0) {
        status = usage_error("--var expects NAME=VALUE, got '" + *x + "'");
        return std::nullopt;
      }
      a.graph.vars[x->substr(0, eq)] = x->substr(eq + 1);
      a.graph_args.push_back("--var " + *x);
    } else if (s == "--set") {
      auto x = value("--set");
      if (!x) return std::nullopt;
      a.graph.sets.push_back(*x);
      a.graph_args.push_back("--set " + *x);
    } else if (s == "-o" || s == "--output") {
      auto x = value("-o");
      if (!x) return std::nullopt;
      a.output = *x;
    } else if (s == "--plugin-path") {
      auto x = value("--plugin-path");
      if (!x) return std::nullopt;
      a.plugin_dirs.push_back(*x);
    } else if (s == "--threads") {
      auto x = value("--threads");
      if (!x) return std::nullopt;
      char* end = nullptr;
      const long n = std::strtol(x->c_str(), &end, 10);
      if (*end != '\0' || n < 1 || n > 256) {
        status = usage_error("--threads expects a number from 1 to 256, got '" + *x + "'");
        return std::nullopt;
      }
      a.run.threads = static_cast<int>(n);
    } else if (s == "--realtime") {
      auto x = value("--realtime");
      if (!x) return std::nullopt;
      char* end = nullptr;
      const double f = std::strtod(x->c_str(), &end);
      if (*end != '\0' || f < 0) {
        status = usage_error("--realtime expects a factor >= 0, got '" + *x + "'");
        return std::nullopt;
      }
      a.run.realtime_factor = f;
    } else if (s == "--view-wait") {
      a.view_wait = true;
    } else if (s == "--view" || s == "--view-bind") {
      auto x = value(s.c_str());
      if (!x) return std::nullopt;
      if (s == "--view-bind") {
        a.view_bind = *x;
      } else {
        char* end = nullptr;
        const long p = std::strtol(x->c_str(), &end, 10);
        if (*end != '\0' || p < 0 || p > 65535) {
          status = usage_error("--view expects a port 0..65535, got '" + *x + "'");
          return std::nullopt;
        }
        a.view_port = static_cast<int>(p);
      }
    } else if (s == "--drain-timeout") {
      auto x = value("--drain-timeout");
      if (!x) return std::nullopt;
      char* end = nullptr;
      const double t = std::strtod(x->c_str(), &end);
      if (*end != '\0' || !(t >= 0) || t > 3600) {
        status = usage_error("--drain-timeout expects seconds in [0, 3600], got '" + *x + "'");
        return std::nullopt;
      }
      a.run.drain_timeout_s = t;
    } else if (s == "--markdown" && a.verb == "nodes") {
      a.markdown = true;
    } else if (s == "--allow-insecure-plugins") {
      a.allow_insecure_plugins = true;
    } else if (s == "--stats") {
      a.run.collect_stats = true;
    } else if (s == "--max-degraded") {
      auto x = value("--max-degraded");
      if (!x) return std::nullopt;
      char* end = nullptr;
      const double f = std::strtod(x->c_str(), &end);
      if (x->empty() || *end != '\0' || !(f >= 0.0 && f <= 1.0)) {
        status = usage_error("--max-degraded expects a share from 0 to 1 (e.g. 0.05), got '" + *x +
                             "'");
        return std::nullopt;
      }
      a.run.max_degraded = f;
    } else if (s == "--trace") {
      auto x = value("--trace");
      if (!x) return std::nullopt;
      a.run.trace_file = *x;
    } else if (s == "--mode") {
      auto x = value("--mode");
      if (!x) return std::nullopt;
      if (*x == "replay") a.run.mode = furrow::RunMode::kReplay;
      else if (*x == "live") a.run.mode = furrow::RunMode::kLive;
      else {
        status = usage_error("--mode expects replay or live, got '" + *x + "'");
        return std::nullopt;
      }
    } else if (!s.empty() && s[0] == '-') {
      status = usage_error("unknown option '" + s + "'");
      return std::nullopt;
    } else {
      a.positional.push_back(s);
    }
  }
  return a;
}

void load_plugins(furrow::NodeRegistry& registry, const Args& a) {
  registry.set_allow_insecure(a.allow_insecure_plugins);
  for (const auto& d : a.plugin_dirs) registry.load_directory(d);
  registry.load_default_path();
}

void print_plugin_errors(const furrow::NodeRegistry& registry) {
  for (const auto& e : registry.errors()) {
    std::cerr << "furrow: warning: plugin " << e.path << ": " << e.message << "\n";
  }
}

std::optional<furrow::ValidatedGraph> load_graph(const Args& a, const furrow::NodeRegistry& registry,
                                                 int& status) {
  if (a.positional.size() != 1) {
    status = usage_error("'" + a.verb + "' expects one graph file");
    return std::nullopt;
  }
  try {
    furrow::GraphSpec spec = furrow::parse_graph_file(a.positional[0], a.graph);
    for (const auto& note : spec.notes) std::cerr << note << "\n";
    return furrow::validate_graph(spec, registry);
  } catch (const furrow::GraphError& e) {
    std::cerr << e.what() << "\n";
    if (!registry.errors().empty()) print_plugin_errors(registry);
    status = 2;
    return std::nullopt;
  }
}

int cmd_nodes(const Args& a) {
  furrow::NodeRegistry registry;
  load_plugins(registry, a);
  if (a.markdown && a.positional.empty()) {
    // Every type: a heading and its table, the reference docs/ embeds (tests/docs/param_tables.py).
    for (const auto* t : registry.types()) {
      std::cout << "### `" << t->info->contract.type_name << "`\n\n"
                << furrow::cli::markdown_params(t->info->contract) << "\n";
    }
    print_plugin_errors(registry);
    return registry.errors().empty() ? 0 : 1;
  }
  if (a.positional.empty()) {
    std::cout << furrow::cli::describe_types(registry);
    print_plugin_errors(registry);
    return registry.errors().empty() ? 0 : 1;
  }
  int rc = 0;
  for (const auto& name : a.positional) {
    const furrow::RegisteredType* t = registry.find(name);
    if (!t) {
      std::cerr << "furrow: unknown node type '" << name << "'";
      const auto near = registry.near_matches(name);
      if (!near.empty()) {
        std::cerr << "; did you mean:";
        for (const auto& n : near) std::cerr << " " << n;
      }
      std::cerr << "\n";
      rc = 2;
      continue;
    }
    if (a.markdown) {
      std::cout << furrow::cli::markdown_params(t->info->contract);
      continue;
    }
    if (t->info->specialize && !a.graph.sets.empty()) {
      // A type whose ports come from its parameters (python.node): describe it with those given
      // as --set PARAM=VALUE, as a graph would make it.
      std::string yaml;
      for (const auto& s : a.graph.sets) {
        const auto eq = s.find('=');
        if (eq == std::string::npos) return usage_error("--set expects PARAM=VALUE, got '" + s + "'");
        yaml += s.substr(0, eq) + ": " + s.substr(eq + 1) + "\n";
      }
      try {
        std::map<std::string, furrow::ParamValue> values;
        furrow::make_params_from_yaml(*t->info, yaml, "--set", &values);
        furrow::RegisteredType special = *t;
        const auto info = t->info->specialize(values, std::filesystem::current_path());
        special.info = info.get();
        std::cout << furrow::cli::describe_type(special) << "\n";
      } catch (const std::exception& e) {
        std::cerr << "furrow: " << name << ": " << e.what() << "\n";
        rc = 2;
      }
      continue;
    }
    std::cout << furrow::cli::describe_type(*t) << "\n";
  }
  return rc;
}

int cmd_graph(const Args& a) {
  furrow::NodeRegistry registry;
  load_plugins(registry, a);
  int status = 0;
  auto graph = load_graph(a, registry, status);
  if (!graph) return status;
  // The graph does not need them, but a library that failed to load is worth a word.
  print_plugin_errors(registry);
  if (a.verb == "check") {
    std::cout << a.positional[0] << ": ok (" << graph->nodes.size() << " nodes, "
              << graph->edges.size() << " edges)\n";
    return 0;
  }
  if (a.verb == "dot") {
    std::cout << furrow::to_dot(*graph);
    return 0;
  }
  if (a.verb == "freeze") {
    const std::string text =
        furrow::cli::freeze_graph(*graph, furrow::cli::FreezeInfo{a.positional[0], a.graph_args});
    if (a.output.empty()) {
      std::cout << text;
      return 0;
    }
    // Written whole to a temporary sibling and renamed: a deployed graph is never half written.
    const std::string tmp = a.output + ".partial";
    {
      std::ofstream f(tmp, std::ios::trunc);
      f << text;
      f.close();
      if (!f) {
        std::cerr << "furrow: cannot write '" << tmp << "'\n";
        return 1;
      }
    }
    std::error_code ec;
    std::filesystem::rename(tmp, a.output, ec);
    if (ec) {
      std::cerr << "furrow: cannot rename '" << tmp << "' to '" << a.output << "': " << ec.message()
                << "\n";
      return 1;
    }
    std::cerr << "furrow: froze " << a.positional[0] << " into " << a.output << "\n";
    return 0;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  // SIGHUP (the ssh session or terminal of a run went away) stops the same way: by default it
  // killed the run and left only <file>.partial. Left ignored under nohup, which asks for that.
  if (std::signal(SIGHUP, on_signal) == SIG_IGN) std::signal(SIGHUP, SIG_IGN);
  furrow::RunOptions options = a.run;
  options.stop_flag = &g_stop;
#ifdef FURROW_HAVE_VIEW_CLI
  std::unique_ptr<furrow::view::ViewServer> view;
  if (a.view_port >= 0) {
    // The view taps the graph with one more sink (view.tap), wired to what the page shows.
    try {
      furrow::view::ViewOptions vo;
      vo.bind = a.view_bind;
      vo.port = a.view_port;
      view = std::make_unique<furrow::view::ViewServer>(vo);
      registry.add(view->tap_type(), "furrow --view");
      std::vector<std::string> taps;
      const furrow::GraphSpec spec = furrow::view::add_taps(*graph, &taps);
      graph = furrow::validate_graph(spec, registry);
      view->set_info(graph->spec.name, a.positional[0], furrow::to_string(options.mode));
      std::cerr << "furrow: view at " << view->url() << " (" << (taps.empty() ? "stats only" : "");
      for (std::size_t i = 0; i < taps.size(); ++i) std::cerr << (i ? ", " : "") << taps[i];
      std::cerr << ")" << std::endl;
      if (a.view_wait) {
        std::cerr << "furrow: waiting for a browser at " << view->url() << std::endl;
        while (view->clients() == 0 && !g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(20));
        std::cerr << "furrow: a browser is connected, running" << std::endl;
      }
    } catch (const furrow::GraphError& e) {
      std::cerr << e.what() << "\n";
      return 2;
    } catch (const std::exception& e) {
      std::cerr << "furrow: " << e.what() << "\n";
      return 1;
    }
    options.collect_stats = true;  // node latencies for the page
    options.on_progress = [&view](const furrow::RunResult& r) { view->on_progress(r); };
  }
#else
  if (a.view_port >= 0) return usage_error("this furrow was built without the view (libboost-dev)");
#endif
  options.force_stop_flag = &g_force;
  options.on_stuck = [&](const furrow::RunResult& r) {
    std::cerr << "furrow: run failed: " << r.status.message() << "\n";
    std::cerr.flush();
    std::_Exit(1);
  };
  const furrow::RunResult result = furrow::run_graph(*graph, options);
  if (a.run.collect_stats) std::cerr << furrow::format_stats(result);
#ifdef FURROW_HAVE_VIEW_CLI
  if (view) {
    view->finish(result);
    // For `furrow view OUT` later: the run as the page showed it.
    const auto out = graph->spec.vars.find("out");
    if (out != graph->spec.vars.end() && std::filesystem::is_directory(out->second)) {
      const std::filesystem::path file = std::filesystem::path(out->second) / "view.json";
      std::ofstream f(file, std::ios::trunc);
      f << view->history_json() << "\n";
      if (f) std::cerr << "furrow: view history in " << file.string() << "\n";
    }
  }
#endif
  // Always, with or without --stats: a node that produced nothing usable must not go unnoticed.
  const std::string degraded = furrow::format_degraded(result);
  if (!degraded.empty()) {
    std::istringstream lines(degraded);
    for (std::string l; std::getline(lines, l);) std::cerr << "furrow: degraded: " << l << "\n";
  }
  if (result.status.is_error()) {
    std::cerr << "furrow: run failed: " << result.status.message() << "\n";
    return 1;
  }
  if (result.stopped_by_signal) {
    std::cerr << "furrow: stopped by signal; every node was closed\n";
    return 130;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  furrow::keep_freed_memory();
  // A crash or an exit() inside plugin code says where it happened and keeps the outputs.
  furrow::install_crash_handlers();
  int status = 0;
  // Verbs with their own options, implemented in their own libraries.
  if (argc >= 2) {
    const std::string verb = argv[1];
    const std::vector<std::string> rest(argv + 2, argv + argc);
#ifdef FURROW_HAVE_EVAL_CLI
    if (verb == "eval") return furrow::eval::run_eval_cli(rest, std::cout, std::cerr);
#endif
#ifdef FURROW_HAVE_SIM_CLI
    if (verb == "sim") return furrow::sim::run_sim_cli(rest, std::cout, std::cerr);
#endif
#ifdef FURROW_HAVE_CALIBRATE_CLI
    if (verb == "calibrate") return furrow::calibrate::run_calibrate_cli(rest, std::cout, std::cerr);
#endif
#ifdef FURROW_HAVE_AB_CLI
    if (verb == "ab") return furrow::ab::run_ab_cli(rest, std::cout, std::cerr);
#endif
#ifdef FURROW_HAVE_VIEW_CLI
    if (verb == "view") return furrow::view::run_view_cli(rest, std::cout, std::cerr);
#endif
#ifdef FURROW_HAVE_IMPORT_CLI
    if (verb == "import") return furrow::importer::run_import_cli(rest, std::cout, std::cerr);
#endif
  }
  auto args = parse_args(argc, argv, status);
  if (!args) return status;
  if (args->verb == "--help" || args->verb == "-h" || args->verb == "help") {
    std::cout << kUsage;
    return 0;
  }
  if (args->verb == "--version") {
    std::cout << "furrow " << furrow::kVersion << " (plugin ABI " << furrow::kAbiMajor << "."
              << furrow::kAbiMinor << ")\n";
    return 0;
  }
  if (args->help) {
    std::cout << kUsage;
    return 0;
  }
  try {
    if (args->verb == "nodes") return cmd_nodes(*args);
    if (args->verb == "run" || args->verb == "check" || args->verb == "dot" || args->verb == "freeze") {
      return cmd_graph(*args);
    }
  } catch (const std::exception& e) {
    std::cerr << "furrow: " << e.what() << "\n";
    return 1;
  }
  return usage_error("unknown verb '" + args->verb + "'");
}
