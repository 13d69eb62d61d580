// SPDX-License-Identifier: Apache-2.0
#pragma once
// What the current thread is doing inside the runtime, for the fatal-signal handler
// (install_crash_handlers in furrow/executor.hpp): which node, in which call, at which stamp, or
// which plugin library is being loaded. Internal to libfurrow.
//
// The handler runs in a signal context: it only reads these thread-locals (plain pointers and
// integers written before the call) and writes with write(2).
#include <cstdint>

namespace furrow::detail {

inline constexpr std::int64_t kNoStamp = INT64_MIN;

struct CrashInfo {
  const char* node_id = nullptr;
  const char* node_type = nullptr;
  const char* call = nullptr;  // "process()", "open()", ...
  std::int64_t stamp = kNoStamp;
  const char* loading_library = nullptr;  // set while dlopen() runs a plugin's constructors
};

CrashInfo& crash_info();  // this thread's

// Marks the current thread as inside a node call for its lifetime (nests: restores the outer).
class CrashScope {
 public:
  // One look-up of the thread's record per call (in a shared library each is a __tls_get_addr).
  CrashScope(const char* id, const char* type, const char* call, std::int64_t stamp)
      : info_(crash_info()), saved_(info_) {
    info_.node_id = id;
    info_.node_type = type;
    info_.call = call;
    info_.stamp = stamp;
  }
  ~CrashScope() { info_ = saved_; }
  CrashScope(const CrashScope&) = delete;
  CrashScope& operator=(const CrashScope&) = delete;

 private:
  CrashInfo& info_;
  CrashInfo saved_;
};

class LoadingScope {
 public:
  explicit LoadingScope(const char* path) : saved_(crash_info().loading_library) {
    crash_info().loading_library = path;
  }
  ~LoadingScope() { crash_info().loading_library = saved_; }
  LoadingScope(const LoadingScope&) = delete;
  LoadingScope& operator=(const LoadingScope&) = delete;

 private:
  const char* saved_;
};

}  // namespace furrow::detail

namespace furrow::detail {
// Runs of run_graph in progress in this process (an exit() meanwhile is reported, not obeyed).
void run_started();
void run_ended();
}  // namespace furrow::detail
