// SPDX-License-Identifier: Apache-2.0
// furrow: the command-line front end. `furrow --help` lists the verbs.
#include <atomic>
#include <chrono>
#include <cmath>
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
#include "furrow/cli_parse.hpp"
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

constexpr const char* kUsage = R"(usage: furrow <verb> [options]   (furrow <verb> --help: its options)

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

Every verb lists its options with `furrow VERB --help`. run, check, dot and freeze take
--var NAME=VALUE (set ${NAME} in the graph) and --set NODE.PARAM=VALUE, both repeatable.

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

// A number option's check: `ok(value)` on a finite number, else "expects WHAT, got 'text'".
CLI::Validator number_check(const std::string& what, std::function<bool(double)> ok) {
  return furrow::cli::check([what, ok](const std::string& text) -> std::string {
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (!text.empty() && *end == '\0' && std::isfinite(v) && ok(v)) return "";
    return "expects " + what + ", got '" + text + "'";
  });
}

void add_plugin_options(CLI::App& app, Args& a) {
  app.add_option("--plugin-path", a.plugin_dirs,
                 "also load plugins from DIR (before FURROW_PLUGIN_PATH; repeatable)")
      ->type_name("DIR")
      ->default_str("")
      ->allow_extra_args(false);
  app.add_flag("--allow-insecure-plugins", a.allow_insecure_plugins,
               "load plugin folders/files that every user may write (refused by default; also "
               "FURROW_ALLOW_INSECURE_PLUGINS=1)");
}

// --var, --set and the plugin options of run, check, dot and freeze.
void add_graph_options(CLI::App& app, Args& a) {
  app.add_option("GRAPH", a.positional, "the graph file (YAML, docs/graph_yaml.md)")
      ->default_str("");
  app.add_option_function<std::vector<std::string>>(
         "--var",
         [&a](const std::vector<std::string>& vs) {
           for (const auto& v : vs) {
             const auto eq = v.find('=');
             a.graph.vars[v.substr(0, eq)] = v.substr(eq + 1);
             a.graph_args.push_back("--var " + v);
           }
         },
         "set ${NAME} in the graph file (repeatable)")
      ->type_name("NAME=VALUE")
      ->allow_extra_args(false)
      ->check(furrow::cli::check([](const std::string& v) -> std::string {
        const auto eq = v.find('=');
        return eq == std::string::npos || eq == 0 ? "expects NAME=VALUE, got '" + v + "'" : "";
      }));
  app.add_option_function<std::vector<std::string>>(
         "--set",
         [&a](const std::vector<std::string>& vs) {
           for (const auto& v : vs) {
             a.graph.sets.push_back(v);
             a.graph_args.push_back("--set " + v);
           }
         },
         "override a node parameter (repeatable)")
      ->type_name("NODE.PARAM=VALUE")
      ->allow_extra_args(false);
  add_plugin_options(app, a);
}

void add_run_options(CLI::App& app, Args& a) {
  app.add_option_function<std::string>(
         "--mode",
         [&a](const std::string& m) {
           a.run.mode = m == "live" ? furrow::RunMode::kLive : furrow::RunMode::kReplay;
         },
         "replay: every packet, deterministic (default); live: sensor-paced")
      ->type_name("replay|live")
      ->check(furrow::cli::check([](const std::string& m) -> std::string {
        return m == "replay" || m == "live" ? "" : "expects replay or live, got '" + m + "'";
      }));
  app.add_option("--threads", a.run.threads, "worker threads (default: one per core)")
      ->check(CLI::Range(1, 256))
      ->type_name("N")
      ->default_str("");
  app.add_option("--realtime", a.run.realtime_factor,
                 "live mode: replay recorded sources at F x recorded speed")
      ->check(number_check("a factor >= 0", [](double f) { return f >= 0; }))
      ->type_name("F");
  app.add_flag("--stats", a.run.collect_stats,
               "print per-node calls, latency p50/p99, queue depth, drops");
  app.add_option("--trace", a.run.trace_file,
                 "write a Chrome trace-event JSON (open it in Perfetto)")
      ->type_name("FILE");
  app.add_option("--view", a.view_port,
                 "serve the live view at http://127.0.0.1:PORT/ (0: any free port); writes "
                 "${out}/view.json at the end for `furrow view` (docs/view.md)")
      ->check(CLI::Range(0, 65535))
      ->type_name("PORT")
      ->default_str("");
  app.add_option("--view-bind", a.view_bind, "address the view listens on (loopback only by default)")
      ->type_name("ADDR");
  app.add_flag("--view-wait", a.view_wait, "start the run once a browser has connected to the view");
  app.add_option("--drain-timeout", a.run.drain_timeout_s,
                 "after Ctrl-C or a failure, wait at most S seconds for queued work; a node still "
                 "stuck then is named and the run exits 1")
      ->check(number_check("seconds in [0, 3600]", [](double t) { return t >= 0 && t <= 3600; }))
      ->type_name("S");
  app.add_option_function<double>(
         "--max-degraded", [&a](double f) { a.run.max_degraded = f; },
         "fail (exit 1) when a node had no usable output on more than this share of its calls, "
         "e.g. 0.05 (overrides the graph's `max_degraded`); every run warns once per node above "
         "5 % and ends with a summary of them")
      ->check(number_check("a share from 0 to 1 (e.g. 0.05)",
                           [](double f) { return f >= 0.0 && f <= 1.0; }))
      ->type_name("F");
}

constexpr const char* kExitStatus =
    "Exit status: 0 success, 1 the run failed (a node error, a crash, a stuck node), 2 bad usage "
    "or an invalid graph, 130 stopped by a signal.";

// Parses a verb's options into `a`; nullopt: go on, else the exit status (after --help or a
// usage error).
std::optional<int> parse_verb(const std::string& verb, const std::vector<std::string>& rest,
                              Args& a) {
  a.verb = verb;
  furrow::cli::App app("furrow " + verb, "");
  if (verb == "run") {
    app.description("Runs a graph: replays a dataset (every packet, deterministic) or runs live.");
    add_graph_options(app, a);
    add_run_options(app, a);
    app.footer(
        "Ctrl-C (SIGINT) or SIGTERM drains and stops (exit 130); a second one stops without "
        "draining.\nOutput files are written as <file>.partial while running and renamed when the "
        "run ends well;\na failed run keeps its .partial and leaves an earlier result alone "
        "(docs/graph_yaml.md).\n" + std::string(kExitStatus));
  } else if (verb == "check" || verb == "dot" || verb == "freeze") {
    app.description(verb == "check" ? "Validates a graph without running it."
                    : verb == "dot" ? "Prints the graph as Graphviz DOT (furrow dot G.yaml | dot -Tsvg)."
                                    : "Writes the graph with every ${var}, --set and default "
                                      "pinned, for deployment (docs/deploy.md).");
    add_graph_options(app, a);
    // The run options too (checked, not used): the service runs `furrow check G $FURROW_ARGS`
    // before `furrow run G $FURROW_ARGS` (packaging/systemd/furrow@.service), so one set of
    // options must serve both.
    app.option_defaults()->group("Options of run, accepted and checked here (no effect)");
    add_run_options(app, a);
    app.option_defaults()->group("Options");
    if (verb == "freeze") {
      app.add_option("-o,--output", a.output,
                     "write the frozen graph to FILE (whole, or not at all) instead of stdout")
          ->type_name("FILE");
    }
    app.footer("Exit status: 0 success, 1 cannot write the output, 2 bad usage or an invalid graph.");
  } else if (verb == "nodes") {
    app.description(
        "Lists the node types found on the plugin path, or describes the TYPEs given.");
    app.add_option("TYPE", a.positional, "node types to describe")->default_str("");
    app.add_option("--set", a.graph.sets,
                   "a parameter of a type whose ports come from its parameters (python.node: "
                   "--set module=F.py --set class=C; repeatable)")
        ->type_name("PARAM=VALUE")
        ->default_str("")
        ->allow_extra_args(false);
    app.add_flag("--markdown", a.markdown,
                 "the parameter tables of docs/ (every type when no TYPE is given)");
    add_plugin_options(app, a);
    app.footer("Exit status: 0 success, 1 a plugin failed to load, 2 an unknown type.");
  } else {
    return usage_error("unknown verb '" + verb + "'");
  }
  return furrow::cli::parse(app, rest, std::cout, std::cerr);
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
  if (argc < 2) {
    std::cerr << kUsage;
    return 2;
  }
  const std::string verb = argv[1];
  const std::vector<std::string> rest(argv + 2, argv + argc);
  {  // Verbs with their own options, implemented in their own libraries.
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
  if (verb == "--help" || verb == "-h" || verb == "help") {
    std::cout << kUsage;
    return 0;
  }
  if (verb == "--version") {
    std::cout << "furrow " << furrow::kVersion << " (plugin ABI " << furrow::kAbiMajor << "."
              << furrow::kAbiMinor << ")\n";
    return 0;
  }
  Args args;
  if (const auto done = parse_verb(verb, rest, args)) return *done;
  try {
    return verb == "nodes" ? cmd_nodes(args) : cmd_graph(args);
  } catch (const std::exception& e) {
    std::cerr << "furrow: " << e.what() << "\n";
    return 1;
  }
}
