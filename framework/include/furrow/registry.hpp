// SPDX-License-Identifier: Apache-2.0
#pragma once
// Finding and loading node plugins.
//
// Plugins are shared libraries exporting `furrow_plugin_entry` (see plugin.hpp). They are searched
// in the folders of FURROW_PLUGIN_PATH (colon-separated), then the install/build plugin folder
// next to the `furrow` binary (<bin>/../lib/furrow/plugins). A graph cannot name a library path:
// only folders the user put on the search path are loaded.
//
// Loading is done with RTLD_NOW | RTLD_LOCAL. A library is never unloaded while anything it
// created may be alive: every node type keeps a reference to its library, and the registry keeps
// them until it is destroyed.
//
// Isolation (docs/plugin_abi.md, "Crashes"): before a library is loaded into this process, a
// helper process (furrow-plugin-scanner, like GStreamer's gst-plugin-scanner) loads it first. A
// library that crashes, calls exit() or hangs while loading there is recorded in errors() and
// never loaded here, so one broken file in a plugin folder cannot take `furrow` down.
// A plugin folder or file that every user may write is refused (anyone could put code there
// that furrow would run) unless allowed explicitly: set_allow_insecure(true), the CLI's
// --allow-insecure-plugins, or FURROW_ALLOW_INSECURE_PLUGINS=1.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "furrow/node.hpp"

namespace furrow {

struct PluginLoadError {
  std::string path;
  std::string message;
};

struct RegisteredType {
  const NodeTypeInfo* info = nullptr;
  std::string plugin_path;  // "" for types added in-process (tests, built-ins)
  std::string plugin_name;
  std::shared_ptr<void> library;           // keeps the .so loaded
  std::shared_ptr<const NodeTypeInfo> owned;  // types added in-process
  std::vector<std::string> also_found_in;  // other plugin files registering the same type name
};

// Thread safety: loading is not thread-safe; lookups on a loaded registry are.
class NodeRegistry {
 public:
  NodeRegistry();
  ~NodeRegistry();
  NodeRegistry(const NodeRegistry&) = delete;
  NodeRegistry& operator=(const NodeRegistry&) = delete;

  // Loads every `*.so` file in `dir` (not recursive). Failures are recorded in errors(), not
  // thrown: one broken file must not hide the others.
  void load_directory(const std::filesystem::path& dir);
  // Loads one library; returns false and records the reason in errors() on failure.
  bool load_library(const std::filesystem::path& path);
  // Loads the default search path (FURROW_PLUGIN_PATH, then the folder next to the binary).
  void load_default_path();
  // Load world-writable folders and files too (default: refused, see above).
  void set_allow_insecure(bool allow) { allow_insecure_ = allow; }
  // Load libraries into a helper process first (default: on when furrow-plugin-scanner is found
  // and FURROW_PLUGIN_ISOLATION is not 0). The scanner itself loads without.
  void set_isolated(bool isolated) { isolated_ = isolated; }
  // Adds a type defined in this process (unit tests, the harness).
  void add(const NodeTypeInfo& info, const std::string& origin = "");

  const RegisteredType* find(const std::string& type_name) const;
  // The same, sharing ownership: a ValidatedGraph holds its types (and so their libraries) this
  // way, so it may outlive the registry.
  std::shared_ptr<const RegisteredType> find_shared(const std::string& type_name) const;
  // Registered names close to `type_name` (edit distance, shared prefix), best first.
  std::vector<std::string> near_matches(const std::string& type_name, std::size_t max = 3) const;
  std::vector<const RegisteredType*> types() const;  // sorted by name
  const std::vector<PluginLoadError>& errors() const { return errors_; }
  const std::vector<std::string>& searched_dirs() const { return searched_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  // Paths that the scanner saw crash, exit or hang; empty if all loaded (or no scanner).
  std::vector<PluginLoadError> scan(const std::vector<std::filesystem::path>& files);
  bool load_checked(const std::filesystem::path& path);
  bool insecure(const std::filesystem::path& path, bool folder);

  std::vector<PluginLoadError> errors_;
  std::vector<std::string> searched_;
  bool allow_insecure_ = false;
  bool isolated_ = true;
};

// The plugin scanner's half of the protocol (framework/tools/plugin_scanner.cpp): loads each
// library in-process, reporting on `fd` before and after each one.
int run_plugin_scanner(int fd, const std::vector<std::string>& paths);

// Where furrow-plugin-scanner is ("" if not found): FURROW_PLUGIN_SCANNER, else next to the
// plugin folder of the running binary (<bin>/../lib/furrow/furrow-plugin-scanner).
std::filesystem::path plugin_scanner_path();

// FURROW_PLUGIN_PATH entries followed by the folder next to the running binary.
std::vector<std::filesystem::path> default_plugin_dirs();

}  // namespace furrow
