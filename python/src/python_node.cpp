// SPDX-License-Identifier: Apache-2.0
// python.node: a graph node that runs a Python class (docs/python.md). The plugin
// (plugins/python) registers the type and starts the interpreter when the process has none;
// everything that touches Python is here, in the module, so there is one copy of it.
//
// GIL: held only inside the calls into Python (open, process, produce, close and validation);
// the executor's threads run C++ nodes in parallel meanwhile.
#include "python_node.hpp"

#include <pybind11/stl.h>

#include <deque>
#include <stdexcept>

#include "messages.hpp"
#include "node_api.hpp"

namespace furrow::pymod {

namespace {

namespace pyb = pybind11;

// Drops a Python reference from any thread; at interpreter shutdown the object is leaked rather
// than touched (the GIL can no longer be taken then).
void release(pyb::object& o) {
  if (!o) return;
  if (!Py_IsInitialized() || _Py_IsFinalizing()) {
    o.release();
    return;
  }
  pyb::gil_scoped_acquire gil;
  o = pyb::object();
}

// The Python class behind one specialized python.node type.
struct PyType {
  std::string module, class_name, where;
  pyb::object cls;
  bool source = false;
  std::deque<std::string> strings;  // stable storage for the port names the port keys point at
  std::vector<std::unique_ptr<Input<AnyMessage>>> in_ports;
  std::vector<std::unique_ptr<Output<AnyMessage>>> out_ports;
  std::vector<std::string> in_names, out_names, out_types;
  std::vector<pyb::object> in_keys;  // interned Python strings, the inputs dict's keys

  ~PyType() {
    release(cls);
    for (auto& k : in_keys) release(k);
  }
};

struct PyParams {
  std::map<std::string, ParamValue> values;
};

pyb::object to_py(const ParamValue& v) {
  return std::visit([](const auto& x) { return pyb::object(pyb::cast(x)); }, v);
}

ParamType param_type(const std::string& t) {
  if (t == "bool") return ParamType::kBool;
  if (t == "int") return ParamType::kInt;
  if (t == "double") return ParamType::kDouble;
  if (t == "string") return ParamType::kString;
  if (t == "double_list") return ParamType::kDoubleList;
  if (t == "int_list") return ParamType::kIntList;
  if (t == "string_list") return ParamType::kStringList;
  throw std::invalid_argument("unknown parameter type '" + t + "'");
}

ParamValue param_value(ParamType t, pyb::handle v) {
  switch (t) {
    case ParamType::kBool: return v.cast<bool>();
    case ParamType::kInt: return v.cast<std::int64_t>();
    case ParamType::kDouble: return v.cast<double>();
    case ParamType::kString: return v.cast<std::string>();
    case ParamType::kDoubleList: return v.cast<std::vector<double>>();
    case ParamType::kIntList: return v.cast<std::vector<std::int64_t>>();
    case ParamType::kStringList: return v.cast<std::vector<std::string>>();
  }
  return false;
}

ParamInfo string_param(const char* name, const char* doc) {
  ParamInfo p;
  p.name = name;
  p.doc = doc;
  p.type = ParamType::kString;
  p.default_value = std::string();
  p.required = true;
  const std::string key = name;
  p.assign = [key](void* params, const ParamValue& v) { static_cast<PyParams*>(params)->values[key] = v; };
  return p;
}

InputPolicy policy_of(const std::string& s) {
  if (s == "sync") return InputPolicy::kSync;
  if (s == "latest") return InputPolicy::kLatest;
  return InputPolicy::kMerge;
}

// What a node may ask of the runtime, from Python. Valid from open() to close().
struct NodeContext {
  Context* ctx = nullptr;
  Context& get() const {
    if (!ctx) throw std::runtime_error("the node's context is only valid from open() to close()");
    return *ctx;
  }
};

class PyNode final : public Node {
 public:
  PyNode(std::shared_ptr<const PyType> type, PyParams params)
      : type_(std::move(type)), params_(std::move(params)) {}
  ~PyNode() override {
    release(process_);
    release(produce_);
    release(context_);
    release(self_);
  }

  Status open(Context& ctx) override {
    pyb::gil_scoped_acquire gil;
    try {
      pyb::dict values;
      for (const auto& [k, v] : params_.values) {
        if (k != "module" && k != "class") values[pyb::str(k)] = to_py(v);
      }
      pyb::object ns = pyb::module_::import("furrow._nodes").attr("make_params")(**values);
      context_ = pyb::cast(NodeContext{&ctx});
      self_ = type_->cls(ns, context_);
      process_ = self_.attr("process");
      produce_ = self_.attr("produce");
      self_.attr("open")();
    } catch (pyb::error_already_set& e) {
      return Status::error(failure("open", e));
    } catch (const std::exception& e) {
      return Status::error(type_->where + ": " + e.what());
    }
    return Status::ok();
  }

  Status process(const InputSet& in, OutputSet& out) override {
    pyb::gil_scoped_acquire gil;
    try {
      pyb::dict inputs;
      for (std::size_t i = 0; i < type_->in_keys.size(); ++i) {
        if (const Packet* p = in.packet_at(static_cast<int>(i))) {
          PyDict_SetItem(inputs.ptr(), type_->in_keys[i].ptr(), to_python(*p).ptr());
        }
      }
      pyb::object r = process_(in.stamp(), inputs);
      emit_all(r, in.stamp(), out, "process");
    } catch (pyb::error_already_set& e) {
      return Status::error(failure("process", e));
    } catch (const std::exception& e) {
      return Status::error(type_->where + ".process(): " + e.what());
    }
    return Status::ok();
  }

  Status produce(OutputSet& out) override {
    pyb::gil_scoped_acquire gil;
    try {
      pyb::object r = produce_();
      if (r.is_none()) return Status::end_of_stream();
      if (!pyb::isinstance<pyb::tuple>(r) || pyb::len(r) != 2) {
        throw std::invalid_argument("produce() must return (stamp, {port: message}) or None at the end");
      }
      pyb::tuple t = r;
      emit_all(t[1], stamp_of(t[0]), out, "produce");
    } catch (pyb::error_already_set& e) {
      return Status::error(failure("produce", e));
    } catch (const std::exception& e) {
      return Status::error(type_->where + ".produce(): " + e.what());
    }
    return Status::ok();
  }

  Status close(Context& /*ctx*/) override {
    pyb::gil_scoped_acquire gil;
    Status st;
    try {
      if (self_) self_.attr("close")();
    } catch (pyb::error_already_set& e) {
      st = Status::error(failure("close", e));
    }
    if (context_) context_.cast<NodeContext&>().ctx = nullptr;
    return st;
  }

 private:
  static Timestamp stamp_of(pyb::handle h) {
    if (!PyIndex_Check(h.ptr())) {
      throw std::invalid_argument("a stamp must be an integer number of nanoseconds, got " +
                                  std::string(pyb::str(pyb::type::handle_of(h).attr("__name__"))));
    }
    return pyb::int_(pyb::reinterpret_borrow<pyb::object>(h)).cast<Timestamp>();
  }

  int output_index(const std::string& port) const {
    for (std::size_t i = 0; i < type_->out_names.size(); ++i) {
      if (type_->out_names[i] == port) return static_cast<int>(i);
    }
    std::string names;
    for (const auto& n : type_->out_names) names += (names.empty() ? "" : ", ") + n;
    throw std::invalid_argument("no output '" + port + "' (outputs: " + (names.empty() ? "none" : names) + ")");
  }

  void emit_one(int port, pyb::handle v, Timestamp stamp, OutputSet& out) {
    // (stamp, message): emitted at its own stamp.
    if (PyTuple_Check(v.ptr()) && PyTuple_GET_SIZE(v.ptr()) == 2 &&
        PyIndex_Check(PyTuple_GET_ITEM(v.ptr(), 0))) {
      stamp = stamp_of(PyTuple_GET_ITEM(v.ptr(), 0));
      v = PyTuple_GET_ITEM(v.ptr(), 1);
    }
    try {
      out.emit(*type_->out_ports[port], from_python(v, stamp, type_->out_types[port]));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("output '" + type_->out_names[port] + "': " + e.what());
    }
  }

  void emit_all(pyb::handle r, Timestamp stamp, OutputSet& out, const char* what) {
    if (r.is_none()) return;
    if (!pyb::isinstance<pyb::dict>(r)) {
      throw std::invalid_argument(std::string(what) + "() must return None or a dict {port: message}, got " +
                                  std::string(pyb::str(pyb::type::handle_of(r).attr("__name__"))));
    }
    for (auto [k, v] : pyb::reinterpret_borrow<pyb::dict>(r)) {
      const int port = output_index(pyb::str(k));
      if (pyb::isinstance<pyb::list>(v)) {
        for (auto item : pyb::reinterpret_borrow<pyb::list>(v)) emit_one(port, item, stamp, out);
      } else {
        emit_one(port, v, stamp, out);
      }
    }
  }

  std::string failure(const char* method, pyb::error_already_set& e) const {
    return "Python exception in " + type_->where + "." + method + "():\n" + format_python_error(e);
  }

  std::shared_ptr<const PyType> type_;
  PyParams params_;
  pyb::object self_, context_, process_, produce_;
};

std::shared_ptr<const NodeTypeInfo> specialize(const std::map<std::string, ParamValue>& values,
                                               const std::filesystem::path& graph_dir) {
  pyb::gil_scoped_acquire gil;
  const std::string module = std::get<std::string>(values.at("module"));
  const std::string class_name = std::get<std::string>(values.at("class"));
  auto type = std::make_shared<PyType>();
  type->module = module;
  type->class_name = class_name;
  pyb::dict decl;
  try {
    pyb::module_ nodes = pyb::module_::import("furrow._nodes");
    type->cls = nodes.attr("load_class")(module, class_name, graph_dir.string());
    decl = nodes.attr("declaration")(type->cls, message_type_names());
  } catch (pyb::error_already_set& e) {
    // A wrong declaration is the user's, not Python's: its message is enough.
    const bool plain = e.matches(PyExc_ValueError) || e.matches(PyExc_FileNotFoundError) ||
                       e.matches(PyExc_PermissionError) || e.matches(PyExc_AttributeError);
    throw std::runtime_error("cannot use Python class '" + class_name + "' of '" + module + "': " +
                             (plain ? std::string(pyb::str(e.value())) : "\n" + format_python_error(e)));
  }
  type->where = decl["where"].cast<std::string>();
  type->source = decl["source"].cast<bool>();

  auto info = std::make_shared<NodeTypeInfo>();
  ContractInfo& c = info->contract;
  c.type_name = "python.node";
  c.summary = decl["summary"].cast<std::string>();
  c.description = "Python class " + class_name + " of " + module + " (" + type->where + ")";
  const std::string description = decl["description"].cast<std::string>();
  if (!description.empty()) c.description += ".\n" + description;
  c.thesis = decl["thesis"].cast<std::string>();
  c.kind = type->source ? NodeKind::kSource : NodeKind::kTransform;
  c.concurrency = Concurrency::kSerial;  // one interpreter lock: never worth running reentrant
  c.input_policy = policy_of(decl["input_policy"].cast<std::string>());
  for (auto port : decl["inputs"]) {
    auto t = port.cast<pyb::tuple>();
    const std::string& name = type->strings.emplace_back(t[0].cast<std::string>());
    type->in_ports.push_back(std::make_unique<Input<AnyMessage>>(Input<AnyMessage>{name.c_str(), "", false}));
    c.inputs.push_back(PortInfo{name, t[1].cast<std::string>(), t[2].cast<std::string>(), t[3].cast<bool>(),
                                type->in_ports.back().get(), {}});
    type->in_names.push_back(name);
    PyObject* key = PyUnicode_FromString(name.c_str());
    PyUnicode_InternInPlace(&key);
    type->in_keys.push_back(pyb::reinterpret_steal<pyb::object>(key));
  }
  for (auto port : decl["outputs"]) {
    auto t = port.cast<pyb::tuple>();
    const std::string& name = type->strings.emplace_back(t[0].cast<std::string>());
    type->out_ports.push_back(std::make_unique<Output<AnyMessage>>(Output<AnyMessage>{name.c_str(), ""}));
    c.outputs.push_back(PortInfo{name, t[1].cast<std::string>(), t[2].cast<std::string>(), false,
                                 type->out_ports.back().get(), {}});
    type->out_names.push_back(name);
    type->out_types.push_back(t[1].cast<std::string>());
  }
  c.params.push_back(string_param("module", "Python file (.py) or dotted module name holding the class"));
  c.params.push_back(string_param("class", "the furrow.Node subclass to run"));
  c.params[0].default_value = module;  // `furrow nodes`' example shows this class
  c.params[1].default_value = class_name;
  PyParams defaults;
  defaults.values["module"] = module;
  defaults.values["class"] = class_name;
  try {
    for (auto item : decl["params"]) {
      auto d = item.cast<pyb::dict>();
      ParamInfo p;
      p.name = d["name"].cast<std::string>();
      p.doc = d["doc"].cast<std::string>();
      p.unit = d["unit"].cast<std::string>();
      p.type = param_type(d["type"].cast<std::string>());
      p.default_value = param_value(p.type, d["default"]);
      if (!d["min"].is_none()) p.min = d["min"].cast<double>();
      if (!d["max"].is_none()) p.max = d["max"].cast<double>();
      p.choices = d["choices"].cast<std::vector<std::string>>();
      p.required = d["required"].cast<bool>();
      if (!d["size"].is_none()) p.list_size = d["size"].cast<std::size_t>();
      if (!p.required) {
        const std::string bad = check_param_value(p, p.default_value);
        if (!bad.empty()) throw std::invalid_argument("default of '" + p.name + "': " + bad);
      }
      const std::string key = p.name;
      p.assign = [key](void* params, const ParamValue& v) {
        static_cast<PyParams*>(params)->values[key] = v;
      };
      defaults.values[p.name] = p.default_value;
      c.params.push_back(std::move(p));
    }
  } catch (const pyb::cast_error& e) {
    throw std::runtime_error("class " + type->where + ": a parameter's default does not match its type (" +
                             e.what() + ")");
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error("class " + type->where + ": " + e.what());
  }
  info->make_params = [defaults] { return std::static_pointer_cast<void>(std::make_shared<PyParams>(defaults)); };
  std::shared_ptr<const PyType> shared = type;
  info->create = [shared](const void* params) -> std::unique_ptr<Node> {
    return std::make_unique<PyNode>(shared, *static_cast<const PyParams*>(params));
  };
  return info;
}

const NodeApi kApi{FURROW_PLUGIN_ABI_MAJOR, FURROW_COMPILER_ID, &specialize};

}  // namespace

std::string format_python_error(pyb::error_already_set& e) {
  try {
    pyb::object lines = pyb::module_::import("traceback")
                            .attr("format_exception")(e.type(), e.value(), e.trace());
    std::string s = pyb::str("").attr("join")(lines).cast<std::string>();
    while (!s.empty() && s.back() == '\n') s.pop_back();
    return s;
  } catch (...) {
    return e.what();
  }
}

void bind_python_node(pyb::module_& m) {
  pyb::class_<NodeContext>(m, "NodeContext",
                           "What a Python node may ask of the runtime; valid from open() to close().")
      .def_property_readonly("node_id", [](const NodeContext& c) { return c.get().node_id(); })
      .def_property_readonly("mode", [](const NodeContext& c) { return std::string(to_string(c.get().mode())); })
      .def_property_readonly("stop_requested", [](const NodeContext& c) { return c.get().stop_requested(); })
      .def_property_readonly("graph_dir", [](const NodeContext& c) { return c.get().graph_dir().string(); })
      .def("resolve_path", [](const NodeContext& c, const std::string& p) { return c.get().resolve_path(p).string(); },
           "A path parameter resolved as every node does (working directory, then the graph's folder).")
      .def("info", [](const NodeContext& c, const std::string& s) { c.get().info(s); },
           "A line on stderr prefixed with the node id.")
      .def("warning", [](const NodeContext& c, const std::string& s) { c.get().warning(s); },
           "Like info, and counted in --stats as 'warnings'.")
      .def("count", [](const NodeContext& c, const std::string& name, std::int64_t delta) { c.get().count(name, delta); },
           pyb::arg("name"), pyb::arg("delta") = 1, "A named counter shown in --stats.");
  m.attr("_node_api") = pyb::capsule(&kApi, kNodeApiCapsule);
}

}  // namespace furrow::pymod
