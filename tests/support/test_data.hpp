// SPDX-License-Identifier: Apache-2.0
#pragma once
// Where the tests find real data that this project did not make (../shared/data, see its README).
// A user's clone does not have that folder: tests that need it skip with a message.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace furrow::test {

inline std::filesystem::path shared_data_dir() {
  if (const char* env = std::getenv("FURROW_SHARED_DATA")) return env;
  return FURROW_SHARED_DATA_DIR;
}

inline std::filesystem::path source_dir() { return FURROW_SOURCE_DIR; }
inline std::filesystem::path binary_dir() { return FURROW_BINARY_DIR; }
inline std::filesystem::path furrow_binary() { return binary_dir() / "bin" / "furrow"; }

// `furrow sim SCENARIO --out DIR`, once: a DIR holding dataset.yaml is reused. Safe when ctest -j
// runs several test processes wanting the same DIR: each simulates into its own sibling folder
// and renames it into place; a process that loses the race keeps the winner's (the simulator is
// deterministic, so both are identical). Returns "" on success, else the failed command.
inline std::string simulate_once(const std::filesystem::path& scenario,
                                 const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  if (fs::exists(dir / "dataset.yaml")) return "";
  fs::create_directories(dir.parent_path());
  const fs::path mine = dir.string() + ".tmp" + std::to_string(::getpid());
  const std::string cmd = "\"" + furrow_binary().string() + "\" sim \"" + scenario.string() +
                          "\" --out \"" + mine.string() + "\" --force --quiet";
  if (std::system(cmd.c_str()) != 0) return cmd;
  std::error_code ec;
  fs::rename(mine, dir, ec);
  if (ec) fs::remove_all(mine, ec);
  return fs::exists(dir / "dataset.yaml") ? "" : cmd + " (no dataset.yaml in " + dir.string() + ")";
}

}  // namespace furrow::test

// Skips the current test when a file or folder under ../shared/data is missing.
#define FURROW_REQUIRE_SHARED_DATA(relative)                                              \
  do {                                                                                    \
    const auto _p = ::furrow::test::shared_data_dir() / (relative);                       \
    if (!std::filesystem::exists(_p)) {                                                   \
      GTEST_SKIP() << "shared test data not found at " << _p.string()                     \
                   << " (set FURROW_SHARED_DATA to the folder holding data/README.md)";   \
    }                                                                                     \
  } while (0)
