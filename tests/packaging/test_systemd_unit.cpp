// SPDX-License-Identifier: Apache-2.0
// packaging/systemd/furrow@.service against the real `furrow` binary: what `systemctl stop`
// does to the process (the unit's KillSignal, sent to a live graph that runs until stopped) must
// end in an exit status the unit counts as success (0 or SuccessExitStatus=), or every clean stop
// leaves the unit "failed" (issue 17). The unit file is parsed, not copied into the test, so
// changing KillSignal= or SuccessExitStatus= is checked too. Skips when the binary or the util
// plugin is missing.
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "test_data.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;

const fs::path kBin = fs::path(::furrow::test::binary_dir());
const fs::path kSrc = fs::path(::furrow::test::source_dir());
const fs::path kUnit = kSrc / "packaging" / "systemd" / "furrow@.service";

// The [Service] settings of a unit file: key -> every value given (systemd accumulates
// SuccessExitStatus= lines; an empty assignment resets the list).
std::map<std::string, std::vector<std::string>> service_settings(const fs::path& unit) {
  std::ifstream in(unit);
  std::map<std::string, std::vector<std::string>> out;
  std::string line, section;
  while (std::getline(in, line)) {
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#' || line[first] == ';') continue;
    line = line.substr(first);
    if (line[0] == '[') {
      section = line;
      continue;
    }
    if (section != "[Service]") continue;
    const auto eq = line.find('=');
    if (eq == std::string::npos) continue;
    std::string key = line.substr(0, eq), value = line.substr(eq + 1);
    while (!key.empty() && (key.back() == ' ' || key.back() == '\t')) key.pop_back();
    if (value.empty()) {
      out[key].clear();
      continue;
    }
    out[key].push_back(value);
  }
  return out;
}

int signal_number(std::string name) {
  if (name.rfind("SIG", 0) == 0) name = name.substr(3);
  const std::map<std::string, int> known = {{"INT", SIGINT},   {"TERM", SIGTERM}, {"HUP", SIGHUP},
                                            {"QUIT", SIGQUIT}, {"KILL", SIGKILL}, {"USR1", SIGUSR1},
                                            {"USR2", SIGUSR2}};
  const auto it = known.find(name);
  return it == known.end() ? -1 : it->second;
}

TEST(SystemdUnit, CleanStopIsNotAFailure) {
  const fs::path furrow = kBin / "bin" / "furrow";
  if (!fs::exists(furrow)) GTEST_SKIP() << "furrow binary not built: " << furrow;
  if (!fs::exists(kBin / "lib" / "furrow" / "plugins" / "libfurrow_util.so")) {
    GTEST_SKIP() << "util plugin not built";
  }
  ASSERT_TRUE(fs::exists(kUnit)) << kUnit;
  const auto settings = service_settings(kUnit);
  // systemd's default KillSignal is SIGTERM.
  int kill_signal = SIGTERM;
  if (settings.count("KillSignal") && !settings.at("KillSignal").empty()) {
    kill_signal = signal_number(settings.at("KillSignal").back());
  }
  ASSERT_GT(kill_signal, 0) << "KillSignal= not understood";
  ASSERT_NE(kill_signal, SIGKILL) << "a stop must give the graph the chance to close its nodes";
  // Exit codes the unit counts as a clean exit: 0 and SuccessExitStatus= (numbers; signal names
  // there concern a process killed by that signal, which furrow never is on a handled stop).
  std::set<int> success = {0};
  if (settings.count("SuccessExitStatus")) {
    for (const auto& v : settings.at("SuccessExitStatus")) {
      std::istringstream words(v);
      std::string w;
      while (words >> w) {
        if (!w.empty() && std::isdigit(static_cast<unsigned char>(w[0]))) success.insert(std::stoi(w));
      }
    }
  }

  // A live graph that runs until stopped, as the unit's ExecStart= runs one.
  const fs::path out = fs::temp_directory_path() / ("furrow-unit-" + std::to_string(::getpid()));
  fs::remove_all(out);
  std::vector<std::string> args = {furrow.string(), "run", (kSrc / "graphs" / "hello.yaml").string(),
                                   "--mode", "live", "--stats", "--set", "counter.count=0",
                                   "--var", "out=" + out.string()};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  ASSERT_EQ(posix_spawn(&pid, furrow.c_str(), nullptr, nullptr, argv.data(), environ), 0);
  // Running: the CSV sink has written rows (bounded wait; a loaded machine may be slow to start).
  // While the run lasts the sink writes values.csv.partial; an orderly end renames it
  // (docs/graph_yaml.md "Output files").
  const fs::path csv = out / "values.csv";
  const fs::path partial = out / "values.csv.partial";
  bool running = false;
  for (int i = 0; i < 600 && !running; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::error_code ec;
    running = fs::exists(partial, ec) && fs::file_size(partial, ec) > 40;
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) FAIL() << "furrow ended before it was stopped";
  }
  ASSERT_TRUE(running) << "the live graph wrote nothing to " << partial;

  ASSERT_EQ(::kill(pid, kill_signal), 0);
  int status = 0;
  bool exited = false;
  for (int i = 0; i < 1200 && !exited; ++i) {  // 120 s: the unit's TimeoutStopSec is far shorter
    exited = waitpid(pid, &status, WNOHANG) == pid;
    if (!exited) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (!exited) {
    ::kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    FAIL() << "furrow did not stop after " << strsignal(kill_signal);
  }
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  const int code = WEXITSTATUS(status);
  EXPECT_TRUE(success.count(code))
      << "`systemctl stop` sends " << strsignal(kill_signal) << "; furrow exits " << code
      << ", which " << kUnit.filename() << " counts as a failure (SuccessExitStatus=)";
  // The stop was an orderly one: the sink closed its file with whole lines, under its final name.
  EXPECT_FALSE(fs::exists(partial)) << "an orderly stop renames the .partial file";
  std::ifstream in(csv);
  std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all.back(), '\n');
  fs::remove_all(out);
}

}  // namespace
