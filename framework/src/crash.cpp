// SPDX-License-Identifier: Apache-2.0
// Fatal signals and exit() inside plugin code: say which node (or plugin library) it was, keep
// what the output files buffer, and end the process with a failure status. See
// install_crash_handlers() in furrow/executor.hpp and docs/plugin_abi.md ("Crashes").
//
// The handler is async-signal-safe as far as it can be: it formats into a stack buffer and
// writes with write(2); the output files are flushed with try-locks only (detail::
// flush_outputs_now). Then the default action of the signal ends the process (core dump as
// usual), so a supervisor sees the real cause.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <cstring>

#include "crash_context.hpp"
#include "furrow/executor.hpp"
#include "furrow/output_file.hpp"

namespace furrow::detail {

CrashInfo& crash_info() {
  static thread_local CrashInfo info;
  return info;
}

namespace {

std::atomic<int> g_runs{0};

class Buf {
 public:
  void add(const char* s) {
    while (s && *s && n_ < sizeof(b_) - 1) b_[n_++] = *s++;
  }
  void add(std::int64_t v) {
    char tmp[24];
    int k = 0;
    const bool neg = v < 0;
    std::uint64_t u = neg ? 0 - static_cast<std::uint64_t>(v) : static_cast<std::uint64_t>(v);
    do {
      tmp[k++] = static_cast<char>('0' + u % 10);
      u /= 10;
    } while (u && k < 23);
    if (neg) add("-");
    while (k > 0 && n_ < sizeof(b_) - 1) b_[n_++] = tmp[--k];
  }
  void write() const {
    std::size_t off = 0;
    while (off < n_) {
      const ssize_t w = ::write(2, b_ + off, n_ - off);
      if (w <= 0) return;
      off += static_cast<std::size_t>(w);
    }
  }

 private:
  char b_[1024];
  std::size_t n_ = 0;
};

const char* signal_name(int sig) {
  switch (sig) {
    case SIGSEGV: return "SIGSEGV (segmentation fault)";
    case SIGBUS: return "SIGBUS (bus error)";
    case SIGFPE: return "SIGFPE (arithmetic error)";
    case SIGILL: return "SIGILL (illegal instruction)";
    case SIGABRT: return "SIGABRT (abort)";
    default: return "a fatal signal";
  }
}

// Where the current thread is, appended to `b`.
void describe_here(Buf& b) {
  const CrashInfo& c = crash_info();
  if (c.node_id) {
    b.add(" in node '");
    b.add(c.node_id);
    b.add("' (");
    b.add(c.node_type);
    b.add("), in ");
    b.add(c.call);
    if (c.stamp != kNoStamp) {
      b.add(" at packet stamp ");
      b.add(c.stamp);
      b.add(" ns");
    }
  } else if (c.loading_library) {
    b.add(" while loading plugin library ");
    b.add(c.loading_library);
    b.add(" (its static constructors)");
  } else {
    b.add(" outside any node call (in the runtime or a library thread)");
  }
}

std::atomic<bool> g_in_crash{false};

extern "C" void on_fatal_signal(int sig, siginfo_t*, void*) {
  if (g_in_crash.exchange(true)) {
    // Another thread is already reporting: let it finish, then the default action ends us.
    for (int i = 0; i < 200; ++i) ::usleep(10000);
    signal(sig, SIG_DFL);
    raise(sig);
    return;
  }
  Buf b;
  b.add("furrow: fatal: ");
  b.add(signal_name(sig));
  describe_here(b);
  b.add("\nfurrow: writing out what the output files hold (kept as <file>.partial) and exiting\n");
  b.write();
  flush_outputs_now();
  signal(sig, SIG_DFL);
  raise(sig);  // delivered when the handler returns (it is blocked while we run)
}

void on_exit_during_run() {
  const CrashInfo& c = crash_info();
  if (g_runs.load() == 0 && !c.loading_library && !c.node_id) return;
  Buf b;
  b.add("furrow: fatal: exit() was called");
  describe_here(b);
  b.add("; a plugin must return a Status instead. Exiting with status 1, not the one it gave\n");
  b.write();
  flush_outputs_now();
  ::_exit(1);
}

}  // namespace

void run_started() { g_runs.fetch_add(1); }
void run_ended() { g_runs.fetch_sub(1); }

}  // namespace furrow::detail

namespace furrow {

void install_crash_handlers() {
  static std::atomic<bool> installed{false};
  if (installed.exchange(true)) return;
  // An alternate stack for the main thread, so that a stack overflow there is reported too.
  static char alt[64 * 1024];
  stack_t ss{};
  ss.ss_sp = alt;
  ss.ss_size = sizeof alt;
  sigaltstack(&ss, nullptr);
  struct sigaction sa {};
  sa.sa_sigaction = detail::on_fatal_signal;
  sa.sa_flags = SA_SIGINFO | SA_ONSTACK;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT}) sigaction(sig, &sa, nullptr);
  std::atexit(detail::on_exit_during_run);
}

}  // namespace furrow
