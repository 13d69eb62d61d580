// SPDX-License-Identifier: Apache-2.0
// furrow._furrow: Furrow in Python (docs/python.md). Graphs (load, validate, run, stats),
// datasets, `furrow eval`, the core math, the message types and python.node's implementation.
// The GIL is released wherever C++ works without Python: a graph run, a dataset read, the math.
#include <dlfcn.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <future>
#include <mutex>
#include <sstream>

#include "cli_common.hpp"
#include "furrow/eval/eval_cli.hpp"
#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/messages.hpp"
#include "furrow/registry.hpp"
#include "furrow/version.hpp"
#include "io/dataset.hpp"
#include "math_bindings.hpp"
#include "messages.hpp"
#include "python_node.hpp"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace furrow::pymod {
namespace {

// The folder of this module's shared object.
fs::path module_dir() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&module_dir), &info) && info.dli_fname) {
    return fs::absolute(info.dli_fname).parent_path();
  }
  return {};
}

// Plugin folders: FURROW_PLUGIN_PATH, then the one that belongs with this module: in the build
// tree build/python/furrow -> build/lib/furrow/plugins, installed
// <prefix>/lib/python3/dist-packages/furrow -> <prefix>/lib/furrow/plugins. (Not the folder next
// to the running binary, which for python3 is unrelated to Furrow.)
std::vector<fs::path> plugin_dirs() {
  std::vector<fs::path> dirs;
  if (const char* env = std::getenv("FURROW_PLUGIN_PATH")) {
    std::stringstream ss(env);
    std::string item;
    while (std::getline(ss, item, ':')) {
      if (!item.empty()) dirs.emplace_back(item);
    }
  }
  const fs::path here = module_dir();
  for (const fs::path& d : {here / ".." / ".." / "lib" / "furrow" / "plugins",
                            here / ".." / ".." / ".." / "furrow" / "plugins"}) {
    std::error_code ec;
    if (fs::is_directory(d, ec)) {
      dirs.push_back(fs::weakly_canonical(d, ec));
      break;
    }
  }
  return dirs;
}

std::mutex g_registry_mu;
NodeRegistry& registry() {
  static NodeRegistry* r = [] {
    auto* reg = new NodeRegistry();  // never destroyed: plugins stay loaded until exit
    for (const auto& d : plugin_dirs()) reg->load_directory(d);
    return reg;
  }();
  return *r;
}

py::object g_graph_error;  // furrow.GraphError
py::object g_run_error;    // furrow.RunError
py::object g_eval_error;   // furrow.EvalError

[[noreturn]] void raise_graph_error(const GraphError& e) {
  std::vector<std::string> diags;
  for (const auto& d : e.diagnostics()) diags.push_back(d.str());
  py::object err = g_graph_error(std::string(e.what()));
  err.attr("diagnostics") = diags;
  PyErr_SetObject(g_graph_error.ptr(), err.ptr());
  throw py::error_already_set();
}

std::string param_text(py::handle v) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    std::string s = "[";
    bool first = true;
    for (auto item : v) {
      s += (first ? "" : ", ") + param_text(item);
      first = false;
    }
    return s + "]";
  }
  if (py::isinstance<py::float_>(v)) return py::repr(v).cast<std::string>();
  return py::str(v).cast<std::string>();
}

GraphOptions graph_options(const std::map<std::string, py::object>& vars, py::object sets) {
  GraphOptions o;
  for (const auto& [k, v] : vars) o.vars[k] = py::str(v).cast<std::string>();
  if (sets.is_none()) return o;
  if (py::isinstance<py::dict>(sets)) {
    for (auto [k, v] : sets.cast<py::dict>()) o.sets.push_back(py::str(k).cast<std::string>() + "=" + param_text(v));
  } else {
    for (auto s : sets) o.sets.push_back(py::str(s).cast<std::string>());
  }
  return o;
}

struct Graph {
  std::shared_ptr<const ValidatedGraph> graph;
};

Graph make_graph(GraphSpec spec) {
  try {
    std::lock_guard<std::mutex> lock(g_registry_mu);
    return Graph{std::make_shared<const ValidatedGraph>(validate_graph(spec, registry()))};
  } catch (const GraphError& e) {
    raise_graph_error(e);
  }
}

Graph load_graph(const fs::path& file, const std::map<std::string, py::object>& vars, py::object sets) {
  try {
    return make_graph(parse_graph_file(file, graph_options(vars, sets)));
  } catch (const GraphError& e) {
    raise_graph_error(e);
  }
}

Graph graph_from_yaml(const std::string& yaml, const std::string& name,
                      const std::map<std::string, py::object>& vars, py::object sets) {
  try {
    return make_graph(parse_graph_string(yaml, name, graph_options(vars, sets)));
  } catch (const GraphError& e) {
    raise_graph_error(e);
  }
}

py::object param_to_py(const ParamValue& v) {
  return std::visit([](const auto& x) { return py::object(py::cast(x)); }, v);
}

py::list graph_nodes(const Graph& g) {
  py::list out;
  for (const auto& n : g.graph->nodes) {
    py::dict params;
    for (const auto& [k, v] : n.values) params[py::str(k)] = param_to_py(v);
    py::dict d;
    d["id"] = n.id;
    d["type"] = n.type->info->contract.type_name;
    d["params"] = params;
    d["plugin"] = n.type->plugin_path;
    out.append(d);
  }
  return out;
}

py::list graph_edges(const Graph& g) {
  py::list out;
  for (const auto& e : g.graph->edges) {
    const auto& a = g.graph->nodes[e.from];
    const auto& b = g.graph->nodes[e.to];
    out.append(py::make_tuple(a.id + "." + a.type->info->contract.outputs[e.from_port].name,
                              b.id + "." + b.type->info->contract.inputs[e.to_port].name,
                              a.output_types[e.from_port]));
  }
  return out;
}

py::dict stats_dict(const NodeStats& s) {
  py::dict d;
  d["id"] = s.id;
  d["type"] = s.type;
  d["calls"] = s.calls;
  d["emitted"] = s.emitted;
  d["p50_us"] = s.p50_us;
  d["p99_us"] = s.p99_us;
  d["max_us"] = s.max_us;
  d["max_queue"] = s.max_queue;
  d["dropped"] = s.dropped;
  d["counters"] = s.counters;
  return d;
}

struct Run {
  RunResult result;
};

Run run_graph_py(const Graph& g, const std::string& mode, int threads, bool stats,
                 double realtime, const std::string& trace, bool check, double drain_timeout) {
  RunOptions o;
  if (mode == "replay") o.mode = RunMode::kReplay;
  else if (mode == "live") o.mode = RunMode::kLive;
  else throw py::value_error("mode must be 'replay' or 'live', not '" + mode + "'");
  if (threads < 0) throw py::value_error("threads must be >= 0 (0: one per core)");
  if (realtime < 0) throw py::value_error("realtime must be >= 0");
  o.threads = threads;
  o.collect_stats = stats;
  o.realtime_factor = realtime;
  o.trace_file = trace;
  o.drain_timeout_s = drain_timeout;
  std::atomic<bool> stop{false};
  o.stop_flag = &stop;
  bool interrupted = false;
  Run r;
  {
    // The run goes on another thread so that this one can notice Ctrl-C (a notebook's
    // interrupt) and stop the graph the way the CLI does: drain, close every node, flush.
    py::gil_scoped_release nogil;
    auto graph = g.graph;
    std::future<RunResult> f =
        std::async(std::launch::async, [graph, o] { return run_graph(*graph, o); });
    while (f.wait_for(std::chrono::milliseconds(50)) != std::future_status::ready) {
      py::gil_scoped_acquire gil;
      if (PyErr_CheckSignals() != 0) {
        PyErr_Clear();
        interrupted = true;
        stop = true;
      }
    }
    r.result = f.get();
  }
  if (interrupted) {
    PyErr_SetString(PyExc_KeyboardInterrupt, "graph stopped: every node was closed");
    throw py::error_already_set();
  }
  if (check && r.result.status.is_error()) {
    py::object err = g_run_error(r.result.status.message());
    err.attr("result") = py::cast(r);
    PyErr_SetObject(g_run_error.ptr(), err.ptr());
    throw py::error_already_set();
  }
  return r;
}

// ---- datasets --------------------------------------------------------------------------------

struct Dataset {
  fs::path dir;
  io::DatasetInfo info;
};

Dataset open_dataset(const fs::path& dir) {
  std::string error;
  auto info = io::read_dataset_info(dir, &error);
  if (!info) throw py::value_error(error.empty() ? "cannot read " + (dir / "dataset.yaml").string() : error);
  return Dataset{dir, *info};
}

const io::StreamInfo* find_stream(const Dataset& d, const std::string& name) {
  for (const auto& s : d.info.streams) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

[[noreturn]] void no_stream(const Dataset& d, const std::string& name) {
  std::string names;
  for (const auto& s : d.info.streams) names += (names.empty() ? "" : ", ") + s.name;
  throw py::key_error("dataset " + d.dir.string() + " has no stream '" + name + "' (streams: " + names + ")");
}

py::array_t<std::int64_t> read_stamps(const Dataset& d, const std::string& stream) {
  const io::StreamInfo* s = find_stream(d, stream);
  if (!s) no_stream(d, stream);
  fs::path file;
  if (s->kind == "image") file = d.dir / stream / "timestamps.csv";
  else if (s->kind == "image_pair") file = d.dir / stream / "left" / "timestamps.csv";
  else throw py::value_error("stream '" + stream + "' is not an image stream; read it with groundtruth(), servo() or actuators()");
  std::ifstream in(file);
  if (!in) throw py::value_error("cannot open " + file.string());
  std::vector<std::int64_t> stamps;
  std::string line;
  int no = 0;
  while (std::getline(in, line)) {
    ++no;
    if (no == 1 || line.empty()) continue;  // header
    const auto comma = line.find(',');
    try {
      stamps.push_back(std::stoll(line.substr(comma + 1)));
    } catch (const std::exception&) {
      throw py::value_error(file.string() + ":" + std::to_string(no) + ": bad row '" + line + "'");
    }
  }
  return py::array_t<std::int64_t>(static_cast<py::ssize_t>(stamps.size()), stamps.data());
}

// Iterates an image stream: (stamp, frame) with frame a furrow.ImageFrame (or ImagePair).
class FrameIterator {
 public:
  FrameIterator(const Dataset& d, const std::string& stream, bool as_messages, std::int64_t start,
                std::int64_t stop, std::int64_t step)
      : as_messages_(as_messages), start_(start), stop_(stop), step_(std::max<std::int64_t>(step, 1)) {
    const io::StreamInfo* s = find_stream(d, stream);
    if (!s) no_stream(d, stream);
    pair_ = s->kind == "image_pair";
    if (s->kind != "image" && !pair_) throw py::value_error("stream '" + stream + "' holds no images");
    camera_ = stream;
    io::ImageStreamReader::Options opt;
    opt.prefetch = 2;  // decode ahead while Python works on the previous frame
    Status st = left_.open(d.dir, pair_ ? stream + "/left" : stream, opt);
    if (st && pair_) st = right_.open(d.dir, stream + "/right", opt);
    if (!st) throw py::value_error(st.message());
  }
  py::object next() {
    for (;;) {
      if (stop_ >= 0 && pos_ >= stop_) throw py::stop_iteration();
      std::int64_t stamp = 0, index = 0, stamp_r = 0, index_r = 0;
      msg::ImageFrame l, r;
      Status st;
      {
        py::gil_scoped_release nogil;
        st = left_.next(stamp, index, l.image);
        if (st.is_ok() && pair_) st = right_.next(stamp_r, index_r, r.image);
      }
      if (st.is_end_of_stream()) throw py::stop_iteration();
      if (st.is_error()) throw py::value_error(st.message());
      const std::int64_t k = pos_++;
      if (k < start_ || (k - start_) % step_ != 0) continue;
      l.camera = r.camera = camera_;
      l.index = r.index = index;
      if (pair_) {
        auto pair = std::make_shared<msg::ImagePair>(msg::ImagePair{std::move(l), std::move(r)});
        py::object o = py::cast(pair);
        if (as_messages_) return py::make_tuple(stamp, o);
        return py::make_tuple(stamp, o.attr("left").attr("image"), o.attr("right").attr("image"));
      }
      py::object o = py::cast(std::make_shared<msg::ImageFrame>(std::move(l)));
      if (as_messages_) return py::make_tuple(stamp, o);
      return py::make_tuple(stamp, o.attr("image"));
    }
  }

 private:
  bool as_messages_, pair_ = false;
  std::int64_t start_, stop_, step_, pos_ = 0;
  std::string camera_;
  io::ImageStreamReader left_, right_;
};

py::dict read_records(const Dataset& d, const std::string& file_name, io::RecordStreamReader::Kind kind) {
  io::RecordStreamReader reader;
  const fs::path file = d.dir / file_name;
  if (!fs::exists(file)) throw py::key_error("dataset " + d.dir.string() + " has no " + file_name);
  Status st = reader.open(file, kind);
  if (!st) throw py::value_error(st.message());
  std::vector<std::int64_t> t;
  std::vector<std::vector<double>> cols;
  std::vector<const char*> names;
  if (kind == io::RecordStreamReader::Kind::kGroundtruth) names = {"x", "y", "theta"};
  else if (kind == io::RecordStreamReader::Kind::kServo) names = {"pan_angle", "applied_pan_angle"};
  else names = {"left_clutch", "right_clutch", "main_clutch", "brake", "throttle", "gear"};
  cols.resize(names.size());
  {
    py::gil_scoped_release nogil;
    for (;;) {
      std::int64_t stamp = 0;
      msg::Pose2D pose;
      msg::ServoCommand servo;
      msg::ActuatorCommand cmd;
      st = reader.next(stamp, &pose, &servo, &cmd);
      if (!st.is_ok()) break;
      t.push_back(stamp);
      if (kind == io::RecordStreamReader::Kind::kGroundtruth) {
        cols[0].push_back(pose.x), cols[1].push_back(pose.y), cols[2].push_back(pose.theta);
      } else if (kind == io::RecordStreamReader::Kind::kServo) {
        cols[0].push_back(servo.pan_angle), cols[1].push_back(servo.applied_pan_angle);
      } else {
        const double v[] = {cmd.left_clutch, cmd.right_clutch, cmd.main_clutch, cmd.brake, cmd.throttle,
                            static_cast<double>(cmd.gear)};
        for (std::size_t i = 0; i < 6; ++i) cols[i].push_back(v[i]);
      }
    }
  }
  if (st.is_error()) throw py::value_error(st.message());
  py::dict out;
  out["t"] = py::array_t<std::int64_t>(static_cast<py::ssize_t>(t.size()), t.data());
  std::vector<double> ts(t.size());
  for (std::size_t i = 0; i < t.size(); ++i) ts[i] = to_seconds(t[i]);
  out["t_s"] = py::array_t<double>(static_cast<py::ssize_t>(ts.size()), ts.data());
  for (std::size_t i = 0; i < names.size(); ++i) {
    out[names[i]] = py::array_t<double>(static_cast<py::ssize_t>(cols[i].size()), cols[i].data());
  }
  return out;
}

py::dict dataset_calibration(const Dataset& d, const std::string& name) {
  const fs::path file = d.dir / "calib" / (name + ".yaml");
  std::string error;
  auto c = io::load_calibration(file, &error);
  if (!c) throw py::value_error(error.empty() ? "cannot read " + file.string() : error);
  py::dict out;
  out["width"] = c->width;
  out["height"] = c->height;
  py::array_t<double> k({3, 3});
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) k.mutable_at(i, j) = c->camera_matrix(i, j);
  out["camera_matrix"] = k;
  out["distortion"] = c->distortion;
  out["stereo"] = c->stereo;
  if (c->stereo) {
    out["baseline_m"] = c->baseline_m;
    py::array_t<double> r({3, 3});
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r.mutable_at(i, j) = c->R(i, j);
    out["R"] = r;
    out["T"] = std::vector<double>{c->T[0], c->T[1], c->T[2]};
  }
  out["path"] = file.string();
  return out;
}

// ---- eval ------------------------------------------------------------------------------------

// `furrow eval --json -` itself: the same C++ code and the same JSON text, parsed by Python's
// json module, so every number is the CLI's to the last digit.
py::object eval_py(const std::string& est, const std::string& gt, const std::string& align,
                   py::object tolerance, py::object segments, py::object plots) {
  std::vector<std::string> args{"--est", est, "--gt", gt, "--align", align, "--json", "-"};
  if (!tolerance.is_none()) args.insert(args.end(), {"--tolerance", py::repr(tolerance.cast<py::float_>()).cast<std::string>()});
  if (!segments.is_none()) {
    std::string s;
    for (auto v : segments) {
      s += (s.empty() ? "" : ",") + py::repr(py::float_(py::reinterpret_borrow<py::object>(v))).cast<std::string>();
    }
    args.insert(args.end(), {"--segments", s});
  }
  if (!plots.is_none()) args.insert(args.end(), {"--plots", py::str(plots).cast<std::string>()});
  std::ostringstream out, err;
  int rc = 0;
  {
    py::gil_scoped_release nogil;
    rc = eval::run_eval_cli(args, out, err);
  }
  if (rc != 0) {
    std::string msg = err.str();
    while (!msg.empty() && msg.back() == '\n') msg.pop_back();
    PyErr_SetString(g_eval_error.ptr(), msg.c_str());
    throw py::error_already_set();
  }
  if (!err.str().empty()) {
    PyErr_WarnEx(PyExc_RuntimeWarning, err.str().c_str(), 1);
  }
  return py::module_::import("json").attr("loads")(out.str());
}

}  // namespace
}  // namespace furrow::pymod

PYBIND11_MODULE(_furrow, m) {
  using namespace furrow::pymod;
  using namespace furrow;
  m.doc() = "Furrow: graphs, datasets, evaluation, the core math and Python nodes (docs/python.md)";
  m.attr("__version__") = kVersion;
  m.attr("ABI_MAJOR") = kAbiMajor;

  g_graph_error = py::exception<GraphError>(m, "GraphError", PyExc_ValueError);
  g_graph_error.attr("__doc__") = "An invalid graph; .diagnostics lists every problem as 'file:line:col: error: ...'.";
  g_run_error = py::exception<std::runtime_error>(m, "RunError", PyExc_RuntimeError);
  g_run_error.attr("__doc__") = "A run that failed; the message names the node; .result is the furrow.RunResult.";
  g_eval_error = py::exception<std::domain_error>(m, "EvalError", PyExc_ValueError);
  // Keep the exception types alive with the module (they are referenced from C++).
  m.attr("_keep") = py::make_tuple(g_graph_error, g_run_error, g_eval_error);

  bind_messages(m);
  bind_python_node(m);
  bind_math(m);

  m.def("plugin_dirs", [] {
    std::vector<std::string> out;
    for (const auto& d : plugin_dirs()) out.push_back(d.string());
    return out;
  }, "Folders plugins are loaded from: FURROW_PLUGIN_PATH, then the one installed with this module.");
  m.def("node_types", [] {
    std::lock_guard<std::mutex> lock(g_registry_mu);
    py::list out;
    for (const auto* t : registry().types()) {
      py::dict d;
      d["type"] = t->info->contract.type_name;
      d["summary"] = t->info->contract.summary;
      d["source"] = t->info->contract.kind == NodeKind::kSource;
      d["plugin"] = t->plugin_path;
      out.append(d);
    }
    return out;
  }, "Every node type found, as `furrow nodes` lists them.");
  m.def("plugin_errors", [] {
    std::lock_guard<std::mutex> lock(g_registry_mu);
    std::vector<std::string> out;
    for (const auto& e : registry().errors()) out.push_back(e.path + ": " + e.message);
    return out;
  });
  m.def("describe", [](const std::string& type, py::kwargs params) {
    std::lock_guard<std::mutex> lock(g_registry_mu);
    const RegisteredType* t = registry().find(type);
    if (!t) throw py::key_error("unknown node type '" + type + "'");
    if (t->info->specialize && params.size() > 0) {
      std::string yaml;
      for (auto [k, v] : params) yaml += py::str(k).cast<std::string>() + ": " + param_text(v) + "\n";
      std::map<std::string, ParamValue> values;
      try {
        make_params_from_yaml(*t->info, yaml, "describe()", &values);
      } catch (const GraphError& e) {
        raise_graph_error(e);
      }
      RegisteredType special = *t;
      const auto info = t->info->specialize(values, fs::current_path());
      special.info = info.get();
      return cli::describe_type(special);
    }
    return cli::describe_type(*t);
  }, py::arg("type"), "`furrow nodes TYPE` as text; python.node takes module= and class=.");

  py::class_<Run>(m, "RunResult", "What a run did: ok, error, wall_s, stopped, stats, table.")
      .def_property_readonly("ok", [](const Run& r) { return r.result.status.is_ok(); })
      .def_property_readonly("error", [](const Run& r) -> py::object {
        if (r.result.status.is_error()) return py::str(r.result.status.message());
        return py::none();
      })
      .def_property_readonly("wall_s", [](const Run& r) { return r.result.wall_s; })
      .def_property_readonly("stopped", [](const Run& r) { return r.result.stopped_by_signal; })
      .def_property_readonly("stats", [](const Run& r) {
        py::list l;
        for (const auto& n : r.result.nodes) l.append(stats_dict(n));
        return l;
      }, "Per node (graph order): id, type, calls, emitted, p50_us, p99_us, max_us, max_queue, dropped, counters.")
      .def_property_readonly("table", [](const Run& r) { return format_stats(r.result); },
                             "The --stats table.")
      .def("__repr__", [](const Run& r) {
        return std::string("furrow.RunResult(") + (r.result.status.is_ok() ? "ok" : "error") +
               ", wall_s=" + std::to_string(r.result.wall_s) + ")";
      });

  py::class_<Graph>(m, "Graph",
                    "A validated graph. Graph(file, vars={...}, set={'node.param': value}) parses, "
                    "substitutes and validates it; furrow.GraphError lists every problem.")
      .def(py::init(&load_graph), py::arg("file"), py::arg("vars") = std::map<std::string, py::object>{},
           py::arg("set") = py::none())
      .def_static("from_yaml", &graph_from_yaml, py::arg("yaml"), py::arg("name") = "<string>",
                  py::arg("vars") = std::map<std::string, py::object>{}, py::arg("set") = py::none())
      .def_property_readonly("name", [](const Graph& g) { return g.graph->spec.name; })
      .def_property_readonly("file", [](const Graph& g) { return g.graph->spec.file.string(); })
      .def_property_readonly("vars", [](const Graph& g) { return g.graph->spec.vars; })
      .def_property_readonly("nodes", &graph_nodes, "id, type, params (every value in use), plugin")
      .def_property_readonly("edges", &graph_edges, "(from node.port, to node.port, message type)")
      .def("dot", [](const Graph& g) { return to_dot(*g.graph); }, "Graphviz DOT text.")
      .def("run", &run_graph_py, py::arg("mode") = "replay", py::arg("threads") = 0,
           py::arg("stats") = true, py::arg("realtime") = 1.0, py::arg("trace") = "",
           py::arg("check") = true, py::arg("drain_timeout") = 5.0,
           "Runs the graph (GIL released; Ctrl-C stops it cleanly). Raises furrow.RunError when "
           "it fails unless check=False.")
      .def("__repr__", [](const Graph& g) {
        return "furrow.Graph('" + g.graph->spec.name + "', " + std::to_string(g.graph->nodes.size()) + " nodes)";
      });

  py::class_<FrameIterator>(m, "_FrameIterator")
      .def("__iter__", [](py::object self) { return self; })
      .def("__next__", &FrameIterator::next);

  py::class_<Dataset>(m, "Dataset", "A dataset folder (docs/dataset.md).")
      .def(py::init(&open_dataset), py::arg("path"))
      .def_property_readonly("path", [](const Dataset& d) { return d.dir.string(); })
      .def_property_readonly("name", [](const Dataset& d) { return d.info.name; })
      .def_property_readonly("scenario", [](const Dataset& d) { return d.info.scenario; })
      .def_property_readonly("seed", [](const Dataset& d) { return d.info.seed; })
      .def_property_readonly("streams", [](const Dataset& d) {
        py::dict out;
        for (const auto& s : d.info.streams) {
          py::dict x;
          x["kind"] = s.kind;
          x["rate_hz"] = s.rate_hz;
          x["count"] = s.count;
          out[py::str(s.name)] = x;
        }
        return out;
      })
      .def_property_readonly("cameras", [](const Dataset& d) {
        py::dict out;
        for (const auto& [name, c] : d.info.cameras) {
          py::dict x;
          x["x"] = c.x, x["y"] = c.y, x["z"] = c.z, x["pitch_down_rad"] = c.pitch_down_rad, x["yaw_rad"] = c.yaw_rad;
          out[py::str(name)] = x;
        }
        return out;
      })
      .def_property_readonly("station", [](const Dataset& d) -> py::object {
        if (!d.info.station) return py::none();
        py::dict x;
        x["x"] = d.info.station->x, x["y"] = d.info.station->y, x["theta"] = d.info.station->theta;
        x["mount_height_m"] = d.info.station->mount_height_m, x["baseline_m"] = d.info.station->baseline_m;
        return x;
      })
      .def("stamps", &read_stamps, py::arg("stream") = "down", "int64 ns stamps of an image stream")
      .def("frames", [](const Dataset& d, const std::string& s, std::int64_t start, std::int64_t stop, std::int64_t step) {
             return FrameIterator(d, s, false, start, stop, step);
           }, py::arg("stream") = "down", py::arg("start") = 0, py::arg("stop") = -1, py::arg("step") = 1,
           "Iterates (stamp, image) (stereo: (stamp, left, right)) as read-only numpy arrays.")
      .def("messages", [](const Dataset& d, const std::string& s, std::int64_t start, std::int64_t stop, std::int64_t step) {
             return FrameIterator(d, s, true, start, stop, step);
           }, py::arg("stream") = "down", py::arg("start") = 0, py::arg("stop") = -1, py::arg("step") = 1,
           "Iterates (stamp, furrow.ImageFrame) (stereo: furrow.ImagePair), as a node receives them.")
      .def("groundtruth", [](const Dataset& d) {
        return read_records(d, "groundtruth.tum", io::RecordStreamReader::Kind::kGroundtruth);
      }, "Arrays t (int64 ns), t_s, x, y, theta.")
      .def("servo", [](const Dataset& d) { return read_records(d, "servo.csv", io::RecordStreamReader::Kind::kServo); })
      .def("actuators", [](const Dataset& d) {
        return read_records(d, "actuators.csv", io::RecordStreamReader::Kind::kActuators);
      })
      .def("calibration", &dataset_calibration, py::arg("name") = "down", "calib/<name>.yaml as a dict")
      .def("__repr__", [](const Dataset& d) { return "furrow.Dataset('" + d.dir.string() + "')"; });

  m.def("eval", &eval_py, py::arg("est"), py::arg("gt"), py::arg("align") = "se2",
        py::arg("tolerance") = py::none(), py::arg("segments") = py::none(), py::arg("plots") = py::none(),
        "`furrow eval --json -` as a dict: the same C++ code and the same numbers.");
}
