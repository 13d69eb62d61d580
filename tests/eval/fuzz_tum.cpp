// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: arbitrary text through the TUM trajectory reader of `furrow eval`
// (framework/eval/src/trajectory.cpp, instrumented in the fuzz build). Besides crashes and
// sanitizer reports (signed overflow included): only EvalError comes out, naming the file; an
// accepted trajectory has strictly increasing stamps, finite values, a unit quaternion and yaw
// in (-pi, pi]; written back with write_tum it reads back to the same stamps and positions
// ("a file written back loses nothing", trajectory.hpp); every stamp survives
// format_ns_as_seconds -> parse_seconds_to_ns. Seeds in fuzz_corpus/tum/; see docs/testing.md.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "furrow/eval/trajectory.hpp"

namespace {

namespace eval = furrow::eval;

void check(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  // The stamp parser on its own, on the first line (the reader only sees whitespace-free fields).
  std::int64_t ns = 0;
  if (eval::parse_seconds_to_ns(text.substr(0, text.find('\n')), &ns)) {
    std::int64_t back = 0;
    check(eval::parse_seconds_to_ns(eval::format_ns_as_seconds(ns), &back) && back == ns);
  }
  eval::Trajectory t;
  try {
    std::istringstream in(text);
    t = eval::parse_tum(in, "fuzz.tum");
  } catch (const eval::EvalError& e) {
    check(std::string(e.what()).rfind("fuzz.tum", 0) == 0);
    return 0;
  }
  check(!t.empty());
  for (std::size_t i = 0; i < t.size(); ++i) {
    const eval::StampedPose2& p = t[i];
    check(i == 0 || p.t_ns > t[i - 1].t_ns);
    for (double v : {p.x, p.y, p.z, p.yaw, p.qx, p.qy, p.qz, p.qw}) check(std::isfinite(v));
    const double norm = std::sqrt(p.qx * p.qx + p.qy * p.qy + p.qz * p.qz + p.qw * p.qw);
    check(std::fabs(norm - 1.0) < 1e-9);
    check(p.yaw > -M_PI && p.yaw <= M_PI);
    std::int64_t back = 0;
    check(eval::parse_seconds_to_ns(eval::format_ns_as_seconds(p.t_ns), &back) && back == p.t_ns);
  }
  std::stringstream out;
  eval::write_tum(out, t, "fuzz");
  const eval::Trajectory again = eval::parse_tum(out, "written.tum");
  check(again.size() == t.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    check(again[i].t_ns == t[i].t_ns && again[i].x == t[i].x && again[i].y == t[i].y &&
          again[i].z == t[i].z);
    check(std::fabs(again[i].yaw - t[i].yaw) < 1e-9 ||
          std::fabs(std::fabs(again[i].yaw - t[i].yaw) - 2 * M_PI) < 1e-9);
  }
  return 0;
}
