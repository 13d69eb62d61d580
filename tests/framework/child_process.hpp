// SPDX-License-Identifier: Apache-2.0
#pragma once
// The real `furrow` binary as a child process, for the CLI tests (test_cli.cpp, test_faults.cpp):
// start it with stdout/stderr in files, wait for it with a guard, read what it wrote.
#include <fcntl.h>
#include <sys/prctl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

namespace furrow::test {

struct Child {
  pid_t pid = -1;
  std::filesystem::path err_file, out_file;
};

// Starts `furrow args...` (FURROW_TEST_BINARY, in FURROW_TEST_SOURCE_DIR) with stdout and stderr
// in `dir`/stdout.txt and stderr.txt.
inline Child spawn_furrow(const std::vector<std::string>& args, const std::filesystem::path& dir) {
  Child c;
  c.err_file = dir / "stderr.txt";
  c.out_file = dir / "stdout.txt";
  std::vector<std::string> argv_s = {FURROW_TEST_BINARY};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : argv_s) argv.push_back(s.data());
  argv.push_back(nullptr);
  c.pid = ::fork();
  if (c.pid == 0) {
    // A test that fails an ASSERT before it stops its child (an endless live graph) must not
    // leave furrow running on the machine: the child dies with the test process.
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    const int out = ::open(c.out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = ::open(c.err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(out, 1);
    ::dup2(err, 2);
    if (::chdir(FURROW_TEST_SOURCE_DIR) != 0) ::_exit(126);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return c;
}

struct Exit {
  bool timed_out = false;  // the guard expired: the child was killed
  bool signalled = false;
  int code = -1;  // exit status, or the signal number when signalled
};

// Waits up to `timeout_s` (a guard against hangs, not a speed check).
inline Exit wait_exit(pid_t pid, double timeout_s) {
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  Exit e;
  for (;;) {
    int status = 0;
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) {
      e.signalled = WIFSIGNALED(status);
      e.code = e.signalled ? WTERMSIG(status) : WEXITSTATUS(status);
      return e;
    }
    if (Clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      e.timed_out = true;
      return e;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

inline std::size_t count_lines(const std::string& s) {
  std::size_t n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

}  // namespace furrow::test
