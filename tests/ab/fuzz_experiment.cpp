// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: arbitrary text through the `furrow ab` experiment parser
// (framework/ab/src/experiment.cpp, instrumented in the fuzz build). Besides crashes and sanitizer
// reports: only ExperimentError comes out, starting "file:line:column: error: ..."; an
// accepted experiment has uniquely named variants and datasets, known metrics, and the
// variant x dataset x repeat cells in the documented order, whose placeholders expand. Seeds in
// fuzz_corpus/experiment/ (copies of experiments/*.yaml and variants); see docs/testing.md.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <set>
#include <string>

#include "furrow/ab/experiment.hpp"

namespace {

namespace ab = furrow::ab;

void check(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  ab::Experiment e;
  try {
    e = ab::parse_experiment_string(text, "/nonexistent/fuzz.yaml");
  } catch (const ab::ExperimentError& err) {
    // Not every line: a message may quote a key or a value with a newline in it.
    check(std::string(err.what()).rfind("/nonexistent/fuzz.yaml:", 0) == 0);
    return 0;
  }
  check(!e.variants.empty() && !e.datasets.empty() && e.repeats >= 1);
  std::set<std::string> names;
  for (const ab::Variant& v : e.variants) check(names.insert(v.name).second);
  names.clear();
  for (const ab::Dataset& d : e.datasets) check(names.insert(d.name).second);
  for (const std::string& m : e.metrics) check(ab::find_metric(m) != nullptr);
  const std::vector<ab::Cell> cells = ab::make_cells(e);
  const std::size_t per_variant = e.datasets.size() * static_cast<std::size_t>(e.repeats);
  check(cells.size() == e.variants.size() * per_variant);
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const ab::Cell& c = cells[i];
    check(c.index == static_cast<int>(i));
    check(static_cast<std::size_t>((c.variant * static_cast<int>(e.datasets.size()) + c.dataset) *
                                       e.repeats +
                                   c.repeat) == i);
    for (const std::string& s : e.variants[c.variant].sets) (void)ab::expand_placeholders(s, c, e);
    for (const std::string& s : e.datasets[c.dataset].sets) (void)ab::expand_placeholders(s, c, e);
  }
  check(ab::fingerprint(e) == ab::fingerprint(e));
  (void)ab::missing_inputs(e);
  return 0;
}
