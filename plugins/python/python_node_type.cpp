// SPDX-License-Identifier: Apache-2.0
// python.node: runs a Python class named in the graph (docs/python.md).
//
//   - id: vo
//     type: python.node
//     params: {module: rigid_vo.py, class: RigidVo, trim: 0.25}
//     inputs: {image: undistort.out}
//
// The class (a furrow.Node subclass) declares its ports and parameters as class attributes; when
// the graph is validated this type is specialized into one with exactly those, so `furrow check`,
// `furrow nodes python.node --set module=... --set class=...` and the executor treat it like any
// node. This file only registers the type and makes sure an interpreter exists: in the `furrow`
// CLI it starts one (libpython made global first, so that numpy's extension modules, loaded later
// by Python itself, find the interpreter's symbols: this plugin is dlopen'ed RTLD_LOCAL); in a
// Python process (a notebook using the furrow module) it uses that one. The node itself is
// implemented in the furrow module (python/src/python_node.cpp), imported through a capsule.
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <dlfcn.h>

#include <filesystem>
#include <mutex>
#include <stdexcept>
#include <string>

#include "furrow/plugin.hpp"
#include "node_api.hpp"

namespace furrow::python_plugin {
namespace {

namespace fs = std::filesystem;

struct Params {
  std::string module;
  std::string class_name;
};

// Where this plugin lives, to find the furrow package next to it: build tree
// build/lib/furrow/plugins -> build/python, installed <prefix>/lib/furrow/plugins ->
// <prefix>/lib/python3/dist-packages.
fs::path plugin_dir() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&plugin_dir), &info) && info.dli_fname) {
    return fs::absolute(info.dli_fname).parent_path();
  }
  return {};
}

std::string fetch_python_error() {
  PyObject *type = nullptr, *value = nullptr, *tb = nullptr;
  PyErr_Fetch(&type, &value, &tb);
  std::string text = "unknown Python error";
  if (value) {
    if (PyObject* s = PyObject_Str(value)) {
      if (const char* c = PyUnicode_AsUTF8(s)) text = c;
      Py_DECREF(s);
    }
  }
  Py_XDECREF(type);
  Py_XDECREF(value);
  Py_XDECREF(tb);
  PyErr_Clear();
  return text;
}

// Starts the interpreter if this process has none. Called with no GIL held; returns with none.
void ensure_interpreter() {
  static std::once_flag once;
  static std::string failure;
  std::call_once(once, [] {
    if (Py_IsInitialized()) return;  // a Python process: its interpreter, its sys.path
    // Promote libpython (loaded as this plugin's dependency, in its private scope) to the global
    // scope, where the extension modules Python loads later (numpy's) look for its symbols.
    Dl_info info{};
    if (dladdr(reinterpret_cast<void*>(&Py_IsInitialized), &info) && info.dli_fname) {
      dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL);
    }
    PyConfig config;
    PyConfig_InitPythonConfig(&config);
    config.install_signal_handlers = 0;  // Ctrl-C stays the CLI's (drain and stop the graph)
    config.parse_argv = 0;
    PyStatus st = Py_InitializeFromConfig(&config);
    PyConfig_Clear(&config);
    if (PyStatus_Exception(st)) {
      failure = std::string("cannot start Python: ") + (st.err_msg ? st.err_msg : "?");
      return;
    }
    // The furrow package that belongs with this plugin goes first on sys.path.
    const fs::path here = plugin_dir();
    PyObject* path = PySys_GetObject("path");  // borrowed
    for (const fs::path& candidate : {here / ".." / ".." / ".." / "python",
                                      here / ".." / ".." / "python3" / "dist-packages"}) {
      std::error_code ec;
      if (fs::exists(candidate / "furrow" / "__init__.py", ec) && path) {
        PyObject* s = PyUnicode_FromString(fs::weakly_canonical(candidate, ec).c_str());
        PyList_Insert(path, 0, s);
        Py_DECREF(s);
        break;
      }
    }
    // The executor's threads take the GIL when they call into Python; this thread lets go of it
    // for good (the interpreter lives until the process ends).
    PyEval_SaveThread();
  });
  if (!failure.empty()) throw std::runtime_error(failure);
}

const pymod::NodeApi& api() {
  ensure_interpreter();
  static std::mutex mu;
  static const pymod::NodeApi* cached = nullptr;
  std::lock_guard<std::mutex> lock(mu);
  if (cached) return *cached;
  PyGILState_STATE g = PyGILState_Ensure();
  auto* a = static_cast<const pymod::NodeApi*>(PyCapsule_Import(pymod::kNodeApiCapsule, 0));
  std::string error;
  if (!a) {
    error = "cannot import the furrow Python module (" + fetch_python_error() +
            "); is it installed, or on PYTHONPATH (build/python)?";
  }
  PyGILState_Release(g);
  if (!a) throw std::runtime_error(error);
  if (a->abi_major != FURROW_PLUGIN_ABI_MAJOR || std::string(a->compiler_id) != FURROW_COMPILER_ID) {
    throw std::runtime_error("the furrow Python module found was built for another Furrow (plugin ABI " +
                             std::to_string(a->abi_major) + ", " + a->compiler_id + "; this is " +
                             std::to_string(FURROW_PLUGIN_ABI_MAJOR) + ", " FURROW_COMPILER_ID ")");
  }
  cached = a;
  return *a;
}

class PythonNode : public Node {
 public:
  using Params = python_plugin::Params;
  static void declare(Contract<Params>& c) {
    c.summary("Runs a Python class (a furrow.Node subclass) as a node; its ports and parameters are the class's");
    c.description(
        "The class declares `inputs`, `outputs` and `params` as class attributes; the graph's "
        "validation reads them, so ports and parameters are checked like a C++ node's. Describe "
        "one with: furrow nodes python.node --set module=FILE.py --set class=NAME. Python "
        "exceptions stop the graph with the node id and the traceback (docs/python.md).");
    c.example(
        "- id: motion\n  type: python.node\n  params: {module: examples/python_vo/rigid_vo.py, class: "
        "RigidVo}\n  inputs: {flow: project.flow}\n");
    c.param(&Params::module, "module",
            "Python file (.py: relative to the working directory, else to the graph's folder) or "
            "dotted module name on sys.path / FURROW_PYTHON_PATH")
        .required();
    c.param(&Params::class_name, "class", "the furrow.Node subclass to run").required();
  }
  explicit PythonNode(const Params&) {
    throw std::logic_error("python.node is made by the graph validator from its class");
  }
};

NodeTypeInfo make_type() {
  NodeTypeInfo t = make_node_type<PythonNode>("python.node");
  t.specialize = [](const std::map<std::string, ParamValue>& values, const fs::path& graph_dir) {
    return api().specialize(values, graph_dir);
  };
  return t;
}

[[maybe_unused]] const bool registered = [] {
  detail::local_node_types().push_back(make_type());
  return true;
}();

}  // namespace
}  // namespace furrow::python_plugin
