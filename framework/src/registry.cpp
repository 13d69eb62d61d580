#include "furrow/registry.hpp"

#include <dlfcn.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "furrow/plugin.hpp"
#include "furrow/version.hpp"

#ifndef FURROW_PLUGIN_RELDIR
#define FURROW_PLUGIN_RELDIR "lib/furrow/plugins"  // relative to the install prefix
#endif

namespace furrow {

struct NodeRegistry::Impl {
  std::map<std::string, std::shared_ptr<RegisteredType>> types;
};

NodeRegistry::NodeRegistry() : impl_(std::make_unique<Impl>()) {}
NodeRegistry::~NodeRegistry() = default;

namespace {

bool looks_like_elf(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  char magic[4] = {};
  f.read(magic, 4);
  return f.gcount() == 4 && magic[0] == 0x7f && magic[1] == 'E' && magic[2] == 'L' &&
         magic[3] == 'F';
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      std::size_t sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

}  // namespace

bool NodeRegistry::load_library(const std::filesystem::path& path) {
  const std::string p = path.string();
  auto fail = [&](const std::string& msg) {
    errors_.push_back({p, msg});
    return false;
  };
  if (!std::filesystem::is_regular_file(path)) return fail("not a file");
  if (!looks_like_elf(path)) return fail("not an ELF shared library (wrong file on the plugin path?)");

  dlerror();
  void* handle = dlopen(p.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    const char* e = dlerror();
    return fail(std::string("dlopen failed: ") + (e ? e : "unknown error"));
  }
  std::shared_ptr<void> library(handle, [](void* h) { dlclose(h); });
  void* sym = dlsym(handle, FURROW_PLUGIN_ENTRY_SYMBOL);
  if (!sym) {
    return fail("no entry point '" FURROW_PLUGIN_ENTRY_SYMBOL
                "' (not a Furrow plugin; was it built with FURROW_PLUGIN()?)");
  }
  auto entry = reinterpret_cast<FurrowPluginEntryFn>(sym);
  const FurrowPluginDescriptor* d = nullptr;
  try {
    d = entry();
  } catch (const std::exception& e) {
    return fail(std::string("entry point threw: ") + e.what());
  } catch (...) {
    return fail("entry point threw an unknown exception");
  }
  if (!d) return fail("entry point returned no descriptor");
  if (d->abi_major != kAbiMajor) {
    std::ostringstream os;
    os << "plugin ABI " << d->abi_major << "." << d->abi_minor << " (framework "
       << (d->framework_version ? d->framework_version : "?") << ") is incompatible with this "
       << "runtime's ABI " << kAbiMajor << "." << kAbiMinor << " (framework " << kVersion
       << "): rebuild the plugin against this Furrow";
    return fail(os.str());
  }
  if (d->abi_minor > kAbiMinor) {
    std::ostringstream os;
    os << "plugin was built for a newer ABI " << d->abi_major << "." << d->abi_minor
       << " than this runtime's " << kAbiMajor << "." << kAbiMinor << ": upgrade Furrow";
    return fail(os.str());
  }
  if (std::string(d->compiler_id ? d->compiler_id : "") != FURROW_COMPILER_ID) {
    return fail(std::string("plugin was built with C++ library '") +
                (d->compiler_id ? d->compiler_id : "?") + "', this runtime with '" +
                FURROW_COMPILER_ID + "'");
  }
  const std::string plugin_name = d->plugin_name ? d->plugin_name : "";
  for (std::size_t i = 0; i < d->node_type_count; ++i) {
    const NodeTypeInfo& info = d->node_types[i];
    auto [it, inserted] = impl_->types.try_emplace(info.contract.type_name);
    if (!inserted) {
      it->second->also_found_in.push_back(p);
      errors_.push_back({p, "node type '" + info.contract.type_name + "' is already registered by " +
                                (it->second->plugin_path.empty() ? std::string("the runtime")
                                                                 : it->second->plugin_path) +
                                "; a graph using it is refused until one of the two is removed"});
      continue;
    }
    it->second = std::make_shared<RegisteredType>();
    it->second->info = &info;
    it->second->plugin_path = p;
    it->second->plugin_name = plugin_name;
    it->second->library = library;
  }
  return true;
}

void NodeRegistry::load_directory(const std::filesystem::path& dir) {
  std::error_code ec;
  // A folder named twice (FURROW_PLUGIN_PATH and --plugin-path, or the build folder twice) is
  // loaded once; otherwise every type in it would look registered twice.
  const std::string key = std::filesystem::weakly_canonical(dir, ec).string();
  if (std::find(searched_.begin(), searched_.end(), key.empty() ? dir.string() : key) !=
      searched_.end()) {
    return;
  }
  searched_.push_back(key.empty() ? dir.string() : key);
  if (!std::filesystem::is_directory(dir, ec)) return;
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const auto& path = entry.path();
    if (path.extension() == ".so" || path.filename().string().find(".so.") != std::string::npos) {
      files.push_back(path);
    }
  }
  std::sort(files.begin(), files.end());  // load order must not depend on the file system
  for (const auto& f : files) load_library(f);
}

void NodeRegistry::load_default_path() {
  for (const auto& dir : default_plugin_dirs()) load_directory(dir);
}

void NodeRegistry::add(const NodeTypeInfo& info, const std::string& origin) {
  auto [it, inserted] = impl_->types.try_emplace(info.contract.type_name);
  if (!inserted) {
    it->second->also_found_in.push_back(origin);
    errors_.push_back({origin, "node type '" + info.contract.type_name + "' is already registered"});
    return;
  }
  auto t = std::make_shared<RegisteredType>();
  t->owned = std::make_shared<const NodeTypeInfo>(info);
  t->info = t->owned.get();
  t->plugin_path = origin;
  it->second = std::move(t);
}

const RegisteredType* NodeRegistry::find(const std::string& type_name) const {
  auto it = impl_->types.find(type_name);
  return it == impl_->types.end() ? nullptr : it->second.get();
}

std::shared_ptr<const RegisteredType> NodeRegistry::find_shared(const std::string& type_name) const {
  auto it = impl_->types.find(type_name);
  return it == impl_->types.end() ? nullptr : it->second;
}

std::vector<std::string> NodeRegistry::near_matches(const std::string& type_name,
                                                    std::size_t max) const {
  std::vector<std::pair<std::size_t, std::string>> scored;
  for (const auto& [name, t] : impl_->types) {
    std::size_t d = edit_distance(type_name, name);
    const std::size_t limit = std::max<std::size_t>(2, name.size() / 3);
    const bool same_tail = name.size() > type_name.size() &&
                           name.compare(name.size() - type_name.size(), type_name.size(),
                                        type_name) == 0;  // "klt" for "vo.klt"
    if (d <= limit || same_tail) scored.emplace_back(same_tail ? 0 : d, name);
  }
  std::sort(scored.begin(), scored.end());
  std::vector<std::string> out;
  for (std::size_t i = 0; i < scored.size() && i < max; ++i) out.push_back(scored[i].second);
  return out;
}

std::vector<const RegisteredType*> NodeRegistry::types() const {
  std::vector<const RegisteredType*> out;
  for (const auto& [name, t] : impl_->types) out.push_back(t.get());
  return out;
}

std::vector<std::filesystem::path> default_plugin_dirs() {
  std::vector<std::filesystem::path> dirs;
  if (const char* env = std::getenv("FURROW_PLUGIN_PATH")) {
    std::stringstream ss(env);
    std::string item;
    while (std::getline(ss, item, ':')) {
      if (!item.empty()) dirs.emplace_back(item);
    }
  }
  std::error_code ec;
  auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    auto dir = exe.parent_path().parent_path() / FURROW_PLUGIN_RELDIR;
    if (std::find(dirs.begin(), dirs.end(), dir) == dirs.end()) dirs.push_back(dir);
  }
  return dirs;
}

}  // namespace furrow
