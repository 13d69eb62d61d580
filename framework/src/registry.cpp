// SPDX-License-Identifier: Apache-2.0
#include "furrow/registry.hpp"

#include <dlfcn.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

extern char** environ;

#include "crash_context.hpp"
#include "furrow/edit_distance.hpp"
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

}  // namespace

namespace {

bool env_flag(const char* name) {
  const char* v = std::getenv(name);
  return v && *v && std::string(v) != "0";
}

std::string describe_status(int status) {
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    const char* name = strsignal(sig);
    return "crashed with signal " + std::to_string(sig) + " (" + (name ? name : "?") + ")";
  }
  if (WIFEXITED(status)) {
    return "called exit(" + std::to_string(WEXITSTATUS(status)) + ") instead of returning";
  }
  return "ended abnormally";
}

// Scanner replies: "B <i>" before library i, "D <i>" after it (whatever load_library said).
constexpr int kScannerFd = 3;
constexpr double kScanTimeoutS = 30.0;

}  // namespace

std::filesystem::path plugin_scanner_path() {
  if (const char* env = std::getenv("FURROW_PLUGIN_SCANNER")) return env;
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  const auto p = (exe.parent_path().parent_path() / FURROW_PLUGIN_RELDIR).parent_path() /
                 "furrow-plugin-scanner";
  if (access(p.c_str(), X_OK) == 0) return p;
  return {};
}

int run_plugin_scanner(int fd, const std::vector<std::string>& paths) {
  NodeRegistry r;
  r.set_isolated(false);
  r.set_allow_insecure(true);  // the parent decided
  for (std::size_t i = 0; i < paths.size(); ++i) {
    const std::string b = "B " + std::to_string(i) + "\n";
    if (write(fd, b.data(), b.size()) < 0) return 1;
    r.load_library(paths[i]);
    const std::string d = "D " + std::to_string(i) + "\n";
    if (write(fd, d.data(), d.size()) < 0) return 1;
  }
  return 0;
}

namespace {

// Runs furrow-plugin-scanner over `files`. `scanned`: set for the files whose outcome the scanner
// reported (loaded, or crashed/exited in it); the others (a timeout, no scanner) are left out of
// the cache.
std::vector<PluginLoadError> scan_in_helper(const std::filesystem::path& scanner,
                                            const std::vector<std::filesystem::path>& files,
                                            std::vector<bool>& scanned) {
  std::vector<PluginLoadError> bad;
  scanned.assign(files.size(), false);
  std::size_t next = 0;
  while (next < files.size()) {
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0) return bad;
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, fds[1], kScannerFd);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    std::vector<std::string> args = {scanner.string(), "--fd", std::to_string(kScannerFd)};
    for (std::size_t i = next; i < files.size(); ++i) args.push_back(files[i].string());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    pid_t pid = -1;
    const int rc = posix_spawn(&pid, scanner.c_str(), &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    ::close(fds[1]);
    if (rc != 0) {
      ::close(fds[0]);
      return bad;  // cannot isolate: load in-process as before
    }
    // Read "B i" / "D i" lines until EOF; `current` is the library being loaded (-1: none).
    long current = -1;
    std::size_t done_upto = next;  // every library before this one finished
    std::string pending;
    bool timed_out = false;
    auto last = std::chrono::steady_clock::now();
    for (;;) {
      pollfd pfd{fds[0], POLLIN, 0};
      const int pr = poll(&pfd, 1, 200);
      if (pr < 0 && errno == EINTR) continue;
      if (pr == 0) {
        if (std::chrono::duration<double>(std::chrono::steady_clock::now() - last).count() >
            kScanTimeoutS) {
          timed_out = true;
          kill(pid, SIGKILL);
          break;
        }
        continue;
      }
      char buf[512];
      const ssize_t n = read(fds[0], buf, sizeof buf);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      last = std::chrono::steady_clock::now();
      pending.append(buf, static_cast<std::size_t>(n));
      std::size_t nl;
      while ((nl = pending.find('\n')) != std::string::npos) {
        const std::string line = pending.substr(0, nl);
        pending.erase(0, nl + 1);
        if (line.size() < 3) continue;
        const long i = std::strtol(line.c_str() + 2, nullptr, 10) + static_cast<long>(next);
        if (line[0] == 'B') current = i;
        if (line[0] == 'D') {
          current = -1;
          done_upto = static_cast<std::size_t>(i) + 1;
          if (i >= 0 && static_cast<std::size_t>(i) < files.size()) scanned[i] = true;
        }
      }
    }
    ::close(fds[0]);
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    if (current < 0) {
      if (done_upto >= files.size()) break;
      // The scanner died between two libraries (or before the first): not a library's fault.
      if (done_upto == next) break;
      next = done_upto;
      continue;
    }
    const std::string why = timed_out ? "did not finish loading within " +
                                            std::to_string(static_cast<int>(kScanTimeoutS)) + " s"
                                      : describe_status(status);
    if (!timed_out) scanned[static_cast<std::size_t>(current)] = true;  // a hang may be load
    bad.push_back({files[static_cast<std::size_t>(current)].string(),
                   "the library " + why + " while being loaded by furrow-plugin-scanner (its "
                   "static constructors or those of a library it needs); not loaded. Remove it "
                   "from the plugin folder or fix it"});
    next = static_cast<std::size_t>(current) + 1;
  }
  return bad;
}

}  // namespace

namespace {

// ---- scan cache ---------------------------------------------------------------------------------
// What the scanner said about each library file (loaded, or how it crashed), so that a `furrow`
// start does not pay the helper process (about a second: it loads every plugin and what they
// link) when no plugin changed. Like GStreamer's registry cache: one file under
// $XDG_CACHE_HOME/furrow (else ~/.cache/furrow; FURROW_PLUGIN_CACHE names another file, or 0 turns
// the cache off). An entry holds for one file identity: path, size, mtime, ctime, device and
// inode (a rebuilt or copied-over library changes at least one), and the whole cache for one
// runtime: furrow version, plugin ABI, C++ library and the identity of the framework library
// itself (a rebuilt libfurrow may load plugins differently). A hang (scanner timeout) is never
// cached: on a loaded machine it may be slowness. A cache that cannot be read or written is
// simply not used.

std::filesystem::path scan_cache_file() {
  if (const char* env = std::getenv("FURROW_PLUGIN_CACHE")) {
    if (std::string(env) == "0" || !*env) return {};
    return env;
  }
  std::filesystem::path base;
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg && xdg[0] == '/') {
    base = xdg;
  } else if (const char* home = std::getenv("HOME"); home && *home) {
    base = std::filesystem::path(home) / ".cache";
  } else {
    return {};
  }
  return base / "furrow" / "plugin-scan.cache";
}

std::string file_identity(const std::filesystem::path& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return {};
  std::ostringstream os;
  os << st.st_size << ' ' << st.st_mtim.tv_sec << '.' << st.st_mtim.tv_nsec << ' '
     << st.st_ctim.tv_sec << '.' << st.st_ctim.tv_nsec << ' ' << st.st_dev << ' ' << st.st_ino;
  return os.str();
}

// The runtime this cache is valid for (first line of the file).
std::string scan_cache_header() {
  std::string self;
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&scan_cache_file), &info) && info.dli_fname) {
    self = std::string(info.dli_fname) + " " + file_identity(info.dli_fname);
  }
  std::ostringstream os;
  os << "furrow-plugin-scan-cache 1 furrow " << kVersion << " abi " << kAbiMajor << '.'
     << kAbiMinor << ' ' << FURROW_COMPILER_ID << " lib " << self;
  return os.str();
}

// Entry lines: path TAB identity TAB "ok" | "bad" TAB message (no tabs or newlines in either).
struct CacheEntry {
  std::string identity;
  bool ok = true;
  std::string message;
};
using ScanCache = std::map<std::string, CacheEntry>;

ScanCache read_scan_cache(const std::filesystem::path& file, const std::string& header) {
  ScanCache cache;
  std::ifstream in(file);
  std::string line;
  if (!in || !std::getline(in, line) || line != header) return cache;
  while (std::getline(in, line)) {
    const std::size_t a = line.find('\t');
    const std::size_t b = a == std::string::npos ? a : line.find('\t', a + 1);
    const std::size_t c = b == std::string::npos ? b : line.find('\t', b + 1);
    if (c == std::string::npos) continue;
    CacheEntry e;
    e.identity = line.substr(a + 1, b - a - 1);
    e.ok = line.compare(b + 1, c - b - 1, "ok") == 0;
    e.message = line.substr(c + 1);
    cache[line.substr(0, a)] = std::move(e);
  }
  return cache;
}

// Written to a temporary file and renamed over the old one: two furrow processes starting at once
// never see half a cache (one of their updates may be lost, which costs a rescan).
void write_scan_cache(const std::filesystem::path& file, const std::string& header,
                      const ScanCache& cache) {
  std::error_code ec;
  std::filesystem::create_directories(file.parent_path(), ec);
  const std::filesystem::path tmp =
      file.string() + ".tmp" + std::to_string(static_cast<long>(::getpid()));
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return;
    out << header << '\n';
    for (const auto& [path, e] : cache) {
      out << path << '\t' << e.identity << '\t' << (e.ok ? "ok" : "bad") << '\t' << e.message
          << '\n';
    }
    out.flush();
    if (!out) {
      out.close();
      std::filesystem::remove(tmp, ec);
      return;
    }
  }
  std::filesystem::rename(tmp, file, ec);
  if (ec) std::filesystem::remove(tmp, ec);
}

bool cacheable(const std::string& s) { return s.find_first_of("\t\n") == std::string::npos; }

}  // namespace

std::vector<PluginLoadError> NodeRegistry::scan(const std::vector<std::filesystem::path>& files) {
  std::vector<PluginLoadError> bad;
  if (!isolated_ || files.empty() || (std::getenv("FURROW_PLUGIN_ISOLATION") &&
                                          std::string(std::getenv("FURROW_PLUGIN_ISOLATION")) == "0")) {
    return bad;
  }
  const std::filesystem::path scanner = plugin_scanner_path();
  if (scanner.empty()) return bad;  // no helper installed: load in-process, unisolated
  const std::filesystem::path cache_file = scan_cache_file();
  if (cache_file.empty()) {
    std::vector<bool> scanned;
    return scan_in_helper(scanner, files, scanned);
  }
  const std::string header = scan_cache_header();
  ScanCache cache = read_scan_cache(cache_file, header);
  // Keys are absolute paths: the same library reached through another folder spelling is the
  // same file.
  std::vector<std::string> keys(files.size()), ids(files.size());
  std::vector<std::filesystem::path> todo;
  std::vector<std::size_t> todo_index;
  std::vector<std::optional<PluginLoadError>> known(files.size());
  for (std::size_t i = 0; i < files.size(); ++i) {
    std::error_code ec;
    const auto abs = std::filesystem::absolute(files[i], ec);
    keys[i] = ec ? files[i].string() : abs.lexically_normal().string();
    ids[i] = file_identity(files[i]);
    auto it = cache.find(keys[i]);
    if (!ids[i].empty() && it != cache.end() && it->second.identity == ids[i]) {
      if (!it->second.ok) known[i] = PluginLoadError{files[i].string(), it->second.message};
      continue;
    }
    todo.push_back(files[i]);
    todo_index.push_back(i);
  }
  bool changed = false;
  if (!todo.empty()) {
    std::vector<bool> scanned;
    const auto found = scan_in_helper(scanner, todo, scanned);
    for (std::size_t j = 0; j < todo.size(); ++j) {
      const std::size_t i = todo_index[j];
      auto f = std::find_if(found.begin(), found.end(),
                            [&](const PluginLoadError& e) { return e.path == todo[j].string(); });
      if (f != found.end()) known[i] = *f;
      if (!scanned[j] || ids[i].empty() || !cacheable(keys[i]) ||
          (f != found.end() && !cacheable(f->message))) {
        continue;
      }
      // The identity again: a file replaced while the scanner read it is not vouched for.
      if (file_identity(files[i]) != ids[i]) continue;
      cache[keys[i]] = CacheEntry{ids[i], f == found.end(), f == found.end() ? "" : f->message};
      changed = true;
    }
  }
  if (changed) write_scan_cache(cache_file, header, cache);
  for (auto& k : known) {
    if (k) bad.push_back(std::move(*k));
  }
  return bad;
}

bool NodeRegistry::insecure(const std::filesystem::path& path, bool folder) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return false;
  if (!(st.st_mode & S_IWOTH)) return false;
  if (allow_insecure_ || env_flag("FURROW_ALLOW_INSECURE_PLUGINS")) return false;
  char mode[8];
  std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
  errors_.push_back(
      {path.string(), std::string(folder ? "plugin folder" : "plugin library") +
                          " is writable by every user (mode " + mode +
                          "): anyone could put code there that furrow would run, so it is not "
                          "loaded. Fix it with 'chmod o-w " + path.string() +
                          "', or load it anyway with --allow-insecure-plugins (or "
                          "FURROW_ALLOW_INSECURE_PLUGINS=1)"});
  return true;
}

bool NodeRegistry::load_library(const std::filesystem::path& path) {
  if (insecure(path, false)) return false;
  if (isolated_) {
    auto bad = scan({path});
    if (!bad.empty()) {
      errors_.insert(errors_.end(), bad.begin(), bad.end());
      return false;
    }
  }
  return load_checked(path);
}

bool NodeRegistry::load_checked(const std::filesystem::path& path) {
  const std::string p = path.string();
  auto fail = [&](const std::string& msg) {
    errors_.push_back({p, msg});
    return false;
  };
  if (!std::filesystem::is_regular_file(path)) return fail("not a file");
  if (!looks_like_elf(path)) return fail("not an ELF shared library (wrong file on the plugin path?)");

  dlerror();
  detail::LoadingScope loading(p.c_str());  // a crash or exit() in its constructors names it
  int flags = RTLD_NOW | RTLD_LOCAL;
#if defined(__SANITIZE_ADDRESS__)
  // Under ASan a plugin stays mapped after dlclose: once unmapped, what its static data still
  // pointed to looked leaked to LeakSanitizer, and its frames printed as "<unknown module>"
  // (three io tests that run graphs in-process failed the asan_plugins stage so).
  flags |= RTLD_NODELETE;
#endif
  void* handle = dlopen(p.c_str(), flags);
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
  if (insecure(dir, true)) return;
  std::vector<std::filesystem::path> safe;
  for (const auto& f : files) {
    if (!insecure(f, false)) safe.push_back(f);
  }
  // One scanner process for the whole folder; what it saw fail is not loaded here.
  const auto bad = scan(safe);
  errors_.insert(errors_.end(), bad.begin(), bad.end());
  for (const auto& f : safe) {
    const bool failed = std::any_of(bad.begin(), bad.end(),
                                    [&](const PluginLoadError& e) { return e.path == f.string(); });
    if (!failed) load_checked(f);
  }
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
