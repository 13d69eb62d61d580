// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: arbitrary text through the `furrow sim` scenario parser
// (plugins/sim/cli/scenario.cpp, instrumented in the fuzz build). Besides crashes, sanitizer
// reports (signed overflow and float-to-int overflow included), hangs and huge allocations (a
// path of a billion passes): nothing throws, a rejected scenario says why, naming the file, an
// accepted one has exactly one way of driving the vehicle and finite, non-negative times. Relative
// manoeuvre and texture files are looked up in an empty scratch folder. Seeds in
// fuzz_corpus/scenario/ (copies of scenarios/*.yaml and variants); see docs/testing.md.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "scenario.hpp"

namespace {

void check(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string base = [] {
    const auto d = std::filesystem::temp_directory_path() / "furrow_fuzz_scenario_empty";
    std::filesystem::create_directories(d);
    return d.string();
  }();
  const std::string text(reinterpret_cast<const char*>(data), size);
  const furrow::sim::ScenarioLoad r = furrow::sim::parse_scenario(text, "fuzz.yaml", base);
  if (!r.ok()) {
    // The first line names the scenario (later ones may quote a manoeuvre file's own errors).
    check(r.errors.front().find("fuzz.yaml") != std::string::npos);
    return 0;
  }
  check(r.scenario.has_value());
  const furrow::sim::Scenario& s = *r.scenario;
  check((s.manoeuvre.has_value() ? 1 : 0) + (s.path.empty() ? 0 : 1) == 1);
  check(std::isfinite(s.duration_s) && s.duration_s >= 0);
  if (s.manoeuvre) {
    for (const auto& seg : s.manoeuvre->segments) check(seg.start_ns >= 0);
  }
  for (const auto& p : s.path) check(std::isfinite(p.x()) && std::isfinite(p.y()));
  return 0;
}
