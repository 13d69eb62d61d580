#pragma once
// Where the tests find real data that this project did not make (../shared/data, see its README).
// A user's clone does not have that folder: tests that need it skip with a message.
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
