// SPDX-License-Identifier: Apache-2.0
// Manoeuvre YAML loading: values, carry-over, and diagnostics naming file:line:column.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "sim/manoeuvre.hpp"

namespace furrow::sim {
namespace {

bool has_error(const ManoeuvreLoadResult& r, const std::string& where, const std::string& what) {
  for (const auto& e : r.errors) {
    const std::string text = e.to_string();
    if (text.rfind(where, 0) == 0 && text.find(what) != std::string::npos) return true;
  }
  return false;
}

constexpr const char* kThesisYaml = R"(name: thesis_3_3_5_2
segments:
  - duration: 20
    gear: 3
    throttle: 0.8
    main_clutch: 1
    left_clutch: 1
    right_clutch: 1
    brake: 0
  - duration: 5.0
    right_clutch: 0
    note: right clutch out
  - duration: 25
    right_clutch: 1
)";

TEST(ManoeuvreYaml, ThesisManoeuvreRoundTripsWithCarryOver) {
  const auto r = parse_manoeuvre(kThesisYaml, "thesis.yaml");
  ASSERT_TRUE(r.ok()) << r.error_text();
  const Manoeuvre built = thesis_validation_manoeuvre();
  ASSERT_EQ(r.manoeuvre->segments.size(), built.segments.size());
  for (std::size_t i = 0; i < built.segments.size(); ++i) {
    EXPECT_EQ(r.manoeuvre->segments[i].start_ns, built.segments[i].start_ns);
    EXPECT_EQ(r.manoeuvre->segments[i].command, built.segments[i].command) << i;
  }
  EXPECT_EQ(r.manoeuvre->end_ns, 50'000'000'000);
  EXPECT_EQ(r.manoeuvre->name, "thesis_3_3_5_2");
  EXPECT_EQ(r.manoeuvre->notes[1], "right clutch out");
  EXPECT_EQ(r.manoeuvre->command_at(22'000'000'000).right_clutch, 0.0);
  EXPECT_EQ(r.manoeuvre->command_at(25'000'000'000).right_clutch, 1.0);
}

TEST(ManoeuvreYaml, UnknownKeyNamesFileAndLine) {
  const auto r = parse_manoeuvre("segments:\n  - duration: 1\n    throtle: 0.5\n", "m.yaml");
  ASSERT_FALSE(r.ok());
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0].line, 3);
  EXPECT_EQ(r.errors[0].column, 5);
  EXPECT_TRUE(has_error(r, "m.yaml:3:5:", "unknown key 'throtle'")) << r.error_text();
  EXPECT_FALSE(r.manoeuvre.has_value());
}

TEST(ManoeuvreYaml, NegativeDurationNamesLine) {
  const auto r = parse_manoeuvre("segments:\n  - duration: 2\n  - duration: -1.5\n", "neg.yaml");
  EXPECT_TRUE(has_error(r, "neg.yaml:3:15:", "'duration' must be > 0")) << r.error_text();
}

TEST(ManoeuvreYaml, BadValuesAreAllReportedAtOnce) {
  const std::string text =
      "name: bad\n"
      "segments:\n"
      "  - duration: 1\n"
      "    throttle: 1.5\n"
      "    gear: three\n"
      "  - gear: 9\n"
      "    brake: -0.1\n"
      "    left_clutch: [1]\n"
      "  - duration: abc\n"
      "extra: 1\n";
  const auto r = parse_manoeuvre(text, "bad.yaml");
  EXPECT_TRUE(has_error(r, "bad.yaml:4:15:", "'throttle' must be in [0, 1]")) << r.error_text();
  EXPECT_TRUE(has_error(r, "bad.yaml:5:11:", "'gear' must be an integer")) << r.error_text();
  EXPECT_TRUE(has_error(r, "bad.yaml:6:5:", "missing required key 'duration'")) << r.error_text();
  EXPECT_TRUE(has_error(r, "bad.yaml:6:11:", "'gear' must be in [-2, 6]")) << r.error_text();
  EXPECT_TRUE(has_error(r, "bad.yaml:7:12:", "'brake' must be in [0, 1]")) << r.error_text();
  EXPECT_TRUE(has_error(r, "bad.yaml:8:18:", "'left_clutch' must be a finite number"))
      << r.error_text();
  EXPECT_TRUE(has_error(r, "bad.yaml:9:15:", "'duration' must be a finite number"))
      << r.error_text();
  EXPECT_TRUE(has_error(r, "bad.yaml:10:1:", "unknown key 'extra'")) << r.error_text();
  EXPECT_EQ(r.errors.size(), 8u) << r.error_text();
}

TEST(ManoeuvreYaml, DuplicateKeyAndStructureErrors) {
  auto r = parse_manoeuvre("segments:\n  - duration: 1\n    duration: 2\n", "dup.yaml");
  EXPECT_TRUE(has_error(r, "dup.yaml:3:5:", "duplicate key 'duration'")) << r.error_text();
  r = parse_manoeuvre("segments: []\n", "empty.yaml");
  EXPECT_TRUE(has_error(r, "empty.yaml:1:11:", "non-empty list")) << r.error_text();
  r = parse_manoeuvre("name: x\n", "none.yaml");
  EXPECT_TRUE(has_error(r, "none.yaml:1:1:", "missing required key 'segments'")) << r.error_text();
  r = parse_manoeuvre("- 1\n- 2\n", "list.yaml");
  EXPECT_TRUE(has_error(r, "list.yaml:1:1:", "must be a map")) << r.error_text();
}

TEST(ManoeuvreYaml, SyntaxErrorNamesLine) {
  const auto r = parse_manoeuvre("segments:\n  - duration: 1\n    brake: [0\n", "syntax.yaml");
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_GE(r.errors[0].line, 3);
  EXPECT_TRUE(has_error(r, "syntax.yaml:", "YAML syntax error")) << r.error_text();
}

TEST(ManoeuvreYaml, LoadsFromFileAndNamesThePath) {
  const std::string path = ::testing::TempDir() + "furrow_manoeuvre_test.yaml";
  {
    std::ofstream out(path);
    out << "segments:\n  - duration: 3\n    gear: 2\n    main_clutch: 1\n    brake: 2\n";
  }
  const auto bad = load_manoeuvre_file(path);
  EXPECT_TRUE(has_error(bad, path + ":5:12:", "'brake' must be in [0, 1]")) << bad.error_text();
  {
    std::ofstream out(path);
    out << "segments:\n  - duration: 3\n    gear: 2\n    main_clutch: 1\n";
  }
  const auto good = load_manoeuvre_file(path);
  ASSERT_TRUE(good.ok()) << good.error_text();
  EXPECT_EQ(good.manoeuvre->segments[0].command.gear, 2);
  EXPECT_EQ(good.manoeuvre->end_ns, 3'000'000'000);
  std::remove(path.c_str());

  const auto missing = load_manoeuvre_file("/nonexistent/furrow.yaml");
  EXPECT_TRUE(has_error(missing, "/nonexistent/furrow.yaml: ", "cannot open"))
      << missing.error_text();
}

TEST(ManoeuvreBuilder, RejectsNonPositiveDurations) {
  Manoeuvre m;
  EXPECT_THROW(m.then(0.0, ActuatorCommand{}), std::invalid_argument);
  EXPECT_THROW(m.then(-1.0, ActuatorCommand{}), std::invalid_argument);
}

}  // namespace
}  // namespace furrow::sim
