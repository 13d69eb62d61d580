// SPDX-License-Identifier: Apache-2.0
#pragma once
// Helpers shared by the `furrow sim` tests: a fresh temporary folder, a file's bytes, the verb run
// in process.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "sim_cli.hpp"

namespace furrow::sim::test {

inline std::filesystem::path temp_dir(const std::string& prefix, const std::string& name) {
  const std::filesystem::path p = std::filesystem::temp_directory_path() /
                                  (prefix + std::to_string(::getpid()) + "_" + name);
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

inline std::string read_bytes(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Runs `furrow sim ARGS`; the error (and, when asked, the normal) output into *err_text.
inline int run_sim(const std::vector<std::string>& args, std::string* err_text = nullptr,
                   bool with_stdout = false) {
  std::ostringstream out, err;
  const int rc = run_sim_cli(args, out, err);
  if (err_text) *err_text = err.str() + (with_stdout ? out.str() : std::string());
  return rc;
}

}  // namespace furrow::sim::test
