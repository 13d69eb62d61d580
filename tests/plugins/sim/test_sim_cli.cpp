// SPDX-License-Identifier: Apache-2.0
// `furrow sim`: determinism (same scenario + seed => identical files) and bad scenarios (file:line,
// nothing left behind).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "io/dataset.hpp"
#include "sanitizer.hpp"
#include "scenario.hpp"
#include "sim_cli.hpp"
#include "sim_cli_test_util.hpp"
#include "test_data.hpp"

namespace fs = std::filesystem;
using namespace furrow::sim;

namespace {

fs::path temp_dir(const std::string& name) { return test::temp_dir("furrow_simcli_", name); }
using test::read_bytes;
int run(const std::vector<std::string>& args, std::string* err_text = nullptr) {
  return test::run_sim(args, err_text);
}

// A shorter copy of small_default (same sensors) so the test stays quick.
std::string small_scenario() {
  return "name: tiny\nseed: 1\nduration_s: 1.0\n"
         "vehicle:\n  start: {x: 2.0, y: 3.0, theta: 0.3}\n"
         "  manoeuvre: {pattern: straight, length_m: 20}\n"
         "sensors:\n  down: {preset: tractor, rate_hz: 30, width: 160, height: 120}\n"
         "  station: {rate_hz: 5, width: 160, height: 120}\n";
}

}  // namespace

TEST(SimCli, SmallDefaultScenarioIsValid) {
  const auto r =
      load_scenario((furrow::test::source_dir() / "scenarios" / "small_default.yaml").string());
  ASSERT_TRUE(r.ok()) << r.errors.front();
  for (const char* name : {"straight_10m_30fps", "straight_10m_15fps", "frame_size_640",
                           "frame_size_320", "frame_size_160", "square_loop_textured",
                           "square_loop_cut_grass", "field_test", "validation_manoeuvre"}) {
    const auto s = load_scenario(
        (furrow::test::source_dir() / "scenarios" / (std::string(name) + ".yaml")).string());
    EXPECT_TRUE(s.ok()) << name << ": " << (s.errors.empty() ? "" : s.errors.front());
  }
}

TEST(SimCli, SameSeedGivesIdenticalFiles) {
  const fs::path root = temp_dir("determinism");
  std::ofstream(root / "tiny.yaml") << small_scenario();
  ASSERT_EQ(run({(root / "tiny.yaml").string(), "--out", (root / "a").string(), "--quiet"}), 0);
  ASSERT_EQ(run({(root / "tiny.yaml").string(), "--out", (root / "b").string(), "--quiet"}), 0);
  ASSERT_EQ(run({(root / "tiny.yaml").string(), "--out", (root / "c").string(), "--quiet", "--seed",
                 "2"}),
            0);
  std::size_t files = 0;
  bool any_differs_c = false;
  for (const auto& e : fs::recursive_directory_iterator(root / "a")) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), root / "a");
    ASSERT_TRUE(fs::exists(root / "b" / rel)) << rel;
    EXPECT_EQ(read_bytes(e.path()), read_bytes(root / "b" / rel)) << rel;
    if (read_bytes(e.path()) != read_bytes(root / "c" / rel)) any_differs_c = true;
    ++files;
  }
  // dataset.yaml, 2 calibrations, 4 CSV/TUM files, 31 down + 2 x (6 + 1 timestamps) stereo.
  EXPECT_GE(files, 40u);
  EXPECT_TRUE(any_differs_c);
  EXPECT_TRUE(fs::exists(root / "a" / "stereo" / "left" / "000005.png"));
  EXPECT_FALSE(fs::exists(root / "a.partial"));
  // An existing folder is refused without --force.
  std::string err;
  EXPECT_EQ(run({(root / "tiny.yaml").string(), "--out", (root / "a").string(), "--quiet"}, &err),
            1);
  EXPECT_NE(err.find("already exists"), std::string::npos) << err;
  fs::remove_all(root);
}

// The README's default dataset, generated twice: every file byte-identical (about 2 x 10 s).
TEST(SimCli, SmallDefaultTwiceIsBitIdentical) {
  FURROW_SKIP_UNDER_ASAN(
      "renders the small default dataset twice, several minutes under ASan; "
      "SimCli.SameSeedGivesIdenticalFiles checks the same on a shorter run");
  const fs::path root = temp_dir("small_default");
  const std::string scenario =
      (furrow::test::source_dir() / "scenarios" / "small_default.yaml").string();
  ASSERT_EQ(run({scenario, "--out", (root / "a").string(), "--quiet"}), 0);
  ASSERT_EQ(run({scenario, "--out", (root / "b").string(), "--quiet", "--seed", "1"}), 0);
  std::size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(root / "a")) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), root / "a");
    EXPECT_EQ(read_bytes(e.path()), read_bytes(root / "b" / rel)) << rel;
    ++files;
  }
  EXPECT_GT(files, 160u);  // 121 down + 2 x 21 stereo frames + metadata
  const auto info = furrow::io::read_dataset_info(root / "a");
  ASSERT_TRUE(info);
  EXPECT_EQ(info->name, "small_default");
  fs::remove_all(root);
}

TEST(SimCli, BadScenariosNameFileAndLineAndWriteNothing) {
  const fs::path root = temp_dir("bad");
  struct Case {
    std::string name, text, expect;
  } cases[] = {
      {"unknown_key.yaml", small_scenario() + "colour: red\n",
       "unknown_key.yaml:10:1: unknown key 'colour'"},
      {"negative_rate.yaml",
       "vehicle:\n  manoeuvre: {pattern: straight}\nsensors:\n  down: {rate_hz: -30}\n",
       "negative_rate.yaml:4:19: 'rate_hz' = -30 is out of range"},
      {"missing_texture.yaml", small_scenario() + "texture: no_such_grass.png\n",
       "missing_texture.yaml:10:10: texture file"},
      {"bad_pattern.yaml", "vehicle:\n  manoeuvre: {pattern: spiral}\nsensors: {down: true}\n",
       "bad_pattern.yaml:2:24: unknown pattern 'spiral'"},
      {"syntax.yaml", "vehicle: [\n", "syntax.yaml:"},
  };
  for (const auto& c : cases) {
    std::ofstream(root / c.name) << c.text;
    std::string err;
    const fs::path out = root / ("out_" + c.name);
    EXPECT_EQ(run({(root / c.name).string(), "--out", out.string(), "--quiet"}, &err), 2) << c.name;
    EXPECT_NE(err.find(c.expect), std::string::npos) << c.name << ":\n" << err;
    EXPECT_FALSE(fs::exists(out)) << c.name;
    EXPECT_FALSE(fs::exists(out.string() + ".partial")) << c.name;
  }
  std::string err;
  EXPECT_EQ(run({"--out", "x"}, &err), 2);
  fs::remove_all(root);
}

// A tilling field or pass spacing that would make billions of passes is an error, not a loop that
// runs until memory is gone (found by fuzz_scenario: field_m [1e7, 1e7], spacing 1 mm).
TEST(SimCli, TillingPatternIsBoundedBeforeThePathIsBuilt) {
  const std::string sensors = "sensors:\n  down: {preset: tractor, rate_hz: 30}\n";
  const auto huge = parse_scenario(
      "vehicle:\n  manoeuvre: {pattern: tilling, field_m: [1e7, 1e7], pass_spacing_m: 0.001}\n" +
          sensors,
      "huge.yaml", ".");
  ASSERT_FALSE(huge.ok());
  EXPECT_NE(huge.errors.front().find("huge.yaml:2:"), std::string::npos) << huge.errors.front();
  EXPECT_NE(huge.errors.front().find("10000 m"), std::string::npos) << huge.errors.front();
  const auto fine = parse_scenario(
      "vehicle:\n  manoeuvre: {pattern: tilling, field_m: [100, 50], pass_spacing_m: 0.000001}\n" +
          sensors,
      "fine_spacing.yaml", ".");
  ASSERT_FALSE(fine.ok());
  EXPECT_NE(fine.errors.front().find("more than 10000 passes"), std::string::npos)
      << fine.errors.front();
  EXPECT_TRUE(parse_scenario(
                  "vehicle:\n  manoeuvre: {pattern: tilling, field_m: [100, 50]}\n" + sensors,
                  "ok.yaml", ".")
                  .ok());
}

TEST(SimCli, PathFollowerDrivesASquare) {
  Scenario sc;
  std::vector<Eigen::Vector2d> path{{0, 0}, {10, 0}, {10, 10}, {0, 10}, {0, 0}};
  PathFollower f(path, ControllerSpec{});
  PowerTillerModel model;
  const PowerTillerParams params;
  model.reset(state_at_axle_pose(params, {0, 0, 0}));
  double max_dev = 0;
  int ticks = 0;
  while (!f.done() && ticks < 200 * 50) {
    const PlanarPose p = axle_pose(params, model.state());
    const ActuatorCommand cmd = f.update(p);
    model.step(cmd, 0.02);
    // Distance to the square's outline.
    const double dx = std::min(std::abs(p.x), std::abs(p.x - 10)),
                 dy = std::min(std::abs(p.y), std::abs(p.y - 10));
    const bool inside_x = p.x > 0 && p.x<10, inside_y = p.y> 0 && p.y < 10;
    const double dev = inside_x && inside_y ? std::min(dx, dy)
                                            : (inside_x   ? dy
                                               : inside_y ? dx
                                                          : std::hypot(dx, dy));
    max_dev = std::max(max_dev, dev);
    ++ticks;
  }
  EXPECT_TRUE(f.done());
  const PlanarPose end = axle_pose(params, model.state());
  EXPECT_LT(std::hypot(end.x, end.y), 0.6);
  EXPECT_LT(max_dev, 1.0);
}

// The field test's tilling pattern (passes 1.5 m apart, headland turns) on the model alone.
TEST(SimCli, PathFollowerDrivesTheTillingPattern) {
  const auto r =
      load_scenario((furrow::test::source_dir() / "scenarios" / "field_test.yaml").string());
  ASSERT_TRUE(r.ok()) << r.errors.front();
  const Scenario& sc = *r.scenario;
  ASSERT_EQ(sc.path.size(), 12u);  // 6 passes
  PathFollower f(sc.path, sc.controller);
  PowerTillerModel model;
  const PowerTillerParams params;
  model.reset(state_at_axle_pose(params, sc.start));
  double max_pass_dev = 0, t = 0;
  while (!f.done() && t < 300) {
    const PlanarPose p = axle_pose(params, model.state());
    model.step(f.update(p), 0.02);
    t += 0.02;
    // Lateral deviation on the straight parts of the passes (x in [2, 8]).
    if (p.x > 2 && p.x < 8) {
      double best = 1e9;
      for (const auto& v : sc.path) best = std::min(best, std::abs(p.y - v.y()));
      max_pass_dev = std::max(max_pass_dev, best);
    }
    EXPECT_GT(p.x, -0.5);  // stays in the field (station's view: x, y >= 0)
    EXPECT_GT(p.y, -0.5);
  }
  EXPECT_TRUE(f.done());
  EXPECT_LT(max_pass_dev, 0.5);
  RecordProperty("duration_s", std::to_string(t));
  RecordProperty("max_pass_deviation_m", std::to_string(max_pass_dev));
  std::cout << "tilling pattern: " << t << " s, max lateral deviation on passes " << max_pass_dev
            << " m\n";
}
