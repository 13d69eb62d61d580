// SPDX-License-Identifier: Apache-2.0
#pragma once
// Small trajectory builders and a temp folder for the evaluation tests.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "furrow/eval/trajectory.hpp"

namespace furrow::eval::test {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr std::int64_t kNsPerS = 1000000000;

inline std::int64_t ns(double seconds) { return std::llround(seconds * 1e9); }

// A planar trajectory sampled at `rate_hz` for `n` poses from t0, pose k = f(k, t).
template <typename F>
Trajectory make_trajectory(std::size_t n, double rate_hz, F f, double t0 = 100.0) {
  Trajectory out;
  for (std::size_t k = 0; k < n; ++k) {
    const double t = t0 + static_cast<double>(k) / rate_hz;
    double x = 0, y = 0, yaw = 0;
    f(k, t, &x, &y, &yaw);
    out.push_back(StampedPose2::planar(ns(t), x, y, yaw));
  }
  return out;
}

// A fresh folder under the system temp dir, removed when the object dies.
class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    path_ = std::filesystem::temp_directory_path() /
            ("furrow_eval_" + tag + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path file(const std::string& name, const std::string& content) const {
    const auto p = path_ / name;
    std::ofstream(p) << content;
    return p;
  }

 private:
  std::filesystem::path path_;
};

}  // namespace furrow::eval::test
