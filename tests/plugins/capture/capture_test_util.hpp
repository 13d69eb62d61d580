// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "test_data.hpp"

namespace capture_test {

// A fresh folder under the build tree for one test.
inline std::filesystem::path fresh_dir(const std::string& name) {
  const auto d = furrow::test::binary_dir() / "tests" / "capture_tmp" / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

inline void write_stamps(const std::filesystem::path& p, const std::vector<long long>& stamps,
                         long long first_index = 0) {
  std::ofstream f(p);
  f << "index,stamp_ns\n";
  for (std::size_t i = 0; i < stamps.size(); ++i)
    f << first_index + static_cast<long long>(i) << "," << stamps[i] << "\n";
}

inline bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

}  // namespace capture_test
