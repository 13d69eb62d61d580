// SPDX-License-Identifier: Apache-2.0
// The error budget of the thesis's hardware (plugins/sim/cli/sensor_errors.hpp, docs/simulator.md
// "Error budget"): clean datasets unchanged, the preset and the switches, `base:` scenarios, the
// models outside the renderers (servo, camera clocks, calibrations) and what a thesis-conditions
// dataset holds.
#include <gtest/gtest.h>
#include <unistd.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "furrow/calibrate/calibration.hpp"
#include "scenario.hpp"
#include "sensor_errors.hpp"
#include "sim_cli.hpp"
#include "sim_cli_test_util.hpp"
#include "test_data.hpp"

namespace fs = std::filesystem;
using namespace furrow::sim;

namespace {

fs::path temp_dir(const std::string& name) { return test::temp_dir("furrow_budget_", name); }
using test::read_bytes;
int run(const std::vector<std::string>& args, std::string* err_text = nullptr) {
  return test::run_sim(args, err_text, true);
}

ScenarioLoad parse(const std::string& text, const std::string& dir = ".") {
  return parse_scenario(text, "test.yaml", dir);
}

const char* kTiny =
    "name: tiny\nseed: 1\nduration_s: 1.0\n"
    "vehicle:\n  start: {x: 2.0, y: 3.0, theta: 0.3}\n"
    "  manoeuvre: {pattern: straight, length_m: 20}\n"
    "sensors:\n  down: {preset: tractor, rate_hz: 30, width: 160, height: 120}\n"
    "  station: {rate_hz: 5, width: 160, height: 120}\n";

// FNV-1a over every file but dataset.yaml (it names the scenario's path), in path order; PNG
// images by their decoded pixels (RGB), so the digest does not depend on the PNG encoder.
std::uint64_t dataset_digest(const fs::path& root) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file() && e.path().filename() != "dataset.yaml")
      files.push_back(fs::relative(e.path(), root));
  std::sort(files.begin(), files.end());
  std::uint64_t h = 1469598103934665603ULL;
  auto feed = [&h](const void* data, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ULL;
  };
  for (const fs::path& rel : files) {
    const std::string name = rel.generic_string();
    feed(name.c_str(), name.size() + 1);
    if (rel.extension() == ".png") {
      cv::Mat img = cv::imread((root / rel).string(), cv::IMREAD_UNCHANGED);
      if (img.channels() == 3) cv::cvtColor(img, img, cv::COLOR_BGR2RGB);
      for (int y = 0; y < img.rows; ++y) feed(img.ptr(y), img.cols * img.elemSize());
    } else {
      const std::string s = read_bytes(root / rel);
      feed(s.data(), s.size());
    }
  }
  return h;
}

}  // namespace

// Datasets of the clean scenarios stay byte for byte what the simulator wrote before the error
// budget existed (digest of this 1 s scenario measured with the renderer of commit 16a0b77, the
// parent of the error budget). If a change to the clean renderer is intended, update the value
// from this test's output and say so in the commit.
TEST(ErrorBudget, CleanDatasetsAreUnchanged) {
  const fs::path root = temp_dir("clean");
  std::ofstream(root / "tiny.yaml") << kTiny;
  ASSERT_EQ(run({(root / "tiny.yaml").string(), "--out", (root / "a").string(), "--quiet"}), 0);
  const std::uint64_t digest = dataset_digest(root / "a");
  std::printf("clean digest %016llx\n", static_cast<unsigned long long>(digest));
  EXPECT_EQ(digest, 0x7249a0d335b72d57ULL);
  fs::remove_all(root);
}

TEST(ErrorBudget, ThesisPresetTurnsEverySourceOnAndEachCanBeSwitchedOff) {
  const ScenarioLoad clean = parse(kTiny);
  ASSERT_TRUE(clean.ok()) << clean.errors.front();
  EXPECT_FALSE(clean.scenario->errors.any_station_source());
  EXPECT_FALSE(clean.scenario->errors.terrain.on);
  EXPECT_TRUE(clean.scenario->errors.illumination.on);  // the clean scene's sun and clouds

  const ScenarioLoad thesis = parse(std::string(kTiny) + "realism: {preset: thesis}\n");
  ASSERT_TRUE(thesis.ok()) << thesis.errors.front();
  const ErrorBudget& b = thesis.scenario->errors;
  EXPECT_TRUE(b.stereo_calibration.on && b.stereo_sync.on && b.auto_exposure.on &&
              b.ball_occlusion.on && b.servo.on && b.rig_level.on && b.clock.on &&
              b.terrain.on && b.sinkage.on && b.engine_vibration.on && b.dust.on &&
              b.grass_motion.on && b.frame_timing.on && b.camera_calibration.on);
  EXPECT_DOUBLE_EQ(b.rolling_shutter_readout_s, 0.030);

  const ScenarioLoad off = parse(std::string(kTiny) +
                                 "realism: {preset: thesis, servo: false, rolling_shutter: false,"
                                 " terrain: {clod_rms_m: 0.02}, dust: {enabled: false}}\n");
  ASSERT_TRUE(off.ok()) << off.errors.front();
  const ErrorBudget& o = off.scenario->errors;
  EXPECT_FALSE(o.servo.on);
  EXPECT_EQ(o.rolling_shutter_readout_s, 0.0);
  EXPECT_TRUE(o.terrain.on);
  EXPECT_DOUBLE_EQ(o.terrain.clod_rms_m, 0.02);
  EXPECT_FALSE(o.dust.on);
  EXPECT_TRUE(o.stereo_sync.on);

  // Every named source is a key; unknown ones and bad magnitudes are reported with their line.
  for (const std::string& n : ErrorBudget::source_names()) {
    const ScenarioLoad s = parse(std::string(kTiny) + "realism: {" + n + ": false}\n");
    EXPECT_TRUE(s.ok()) << n << ": " << (s.errors.empty() ? "" : s.errors.front());
  }
  const ScenarioLoad bad = parse(std::string(kTiny) +
                                 "realism:\n  preset: thesis\n  servo: {backlash_rad: -1}\n"
                                 "  sunshine: true\n  dust: maybe\n");
  ASSERT_EQ(bad.errors.size(), 3u);
  EXPECT_NE(bad.errors[0].find("test.yaml:13:3: unknown key 'sunshine'"), std::string::npos)
      << bad.errors[0];
  EXPECT_NE(bad.errors[1].find("test.yaml:12:25: 'backlash_rad' = -1 is out of range"),
            std::string::npos)
      << bad.errors[1];
  EXPECT_NE(bad.errors[2].find("'dust' must be true, false or a map"), std::string::npos)
      << bad.errors[2];
  const ScenarioLoad preset = parse(std::string(kTiny) + "realism: {preset: harsh}\n");
  ASSERT_FALSE(preset.ok());
  EXPECT_NE(preset.errors[0].find("unknown realism preset 'harsh'"), std::string::npos);
}

TEST(ErrorBudget, BaseScenarioIsMergedKeyByKey) {
  const fs::path root = temp_dir("base");
  std::ofstream(root / "parent.yaml") << kTiny << "realism: {preset: thesis}\n";
  std::ofstream(root / "child.yaml")
      << "base: parent.yaml\nseed: 9\nsensors:\n  down: {rate_hz: 15}\nrealism: {servo: false}\n";
  const ScenarioLoad c = load_scenario((root / "child.yaml").string());
  ASSERT_TRUE(c.ok()) << c.errors.front();
  const Scenario& s = *c.scenario;
  EXPECT_EQ(s.name, "child");  // its own file name, not the parent's name
  EXPECT_EQ(s.seed, 9u);
  EXPECT_DOUBLE_EQ(s.down.rate_hz, 15.0);
  EXPECT_EQ(s.down.width, 160);  // kept from the parent's map
  EXPECT_TRUE(s.station.enabled);
  EXPECT_FALSE(s.errors.servo.on);
  EXPECT_TRUE(s.errors.stereo_sync.on);
  // An error in the base is reported with the base file's name and line; a cycle stops.
  std::ofstream(root / "broken.yaml") << kTiny << "colour: red\n";
  std::ofstream(root / "child2.yaml") << "base: broken.yaml\n";
  const ScenarioLoad e = load_scenario((root / "child2.yaml").string());
  ASSERT_FALSE(e.ok());
  // The first error names the file the user gave, at its `base` line; the base's own follow.
  ASSERT_GE(e.errors.size(), 2u);
  EXPECT_NE(e.errors[0].find("child2.yaml:1:7: base scenario 'broken.yaml' cannot be used"),
            std::string::npos)
      << e.errors[0];
  EXPECT_NE(e.errors[1].find("broken.yaml:10:1: unknown key 'colour'"), std::string::npos)
      << e.errors[1];
  std::ofstream(root / "a.yaml") << "base: b.yaml\n";
  std::ofstream(root / "b.yaml") << "base: a.yaml\n";
  const ScenarioLoad cyc = load_scenario((root / "a.yaml").string());
  ASSERT_FALSE(cyc.ok());
  EXPECT_NE(cyc.errors.back().find("nested deeper than 8"), std::string::npos) << cyc.errors.back();
  std::ofstream(root / "missing.yaml") << "base: nowhere.yaml\n";
  const ScenarioLoad m = load_scenario((root / "missing.yaml").string());
  ASSERT_FALSE(m.ok());
  ASSERT_GE(m.errors.size(), 2u);
  EXPECT_NE(m.errors[0].find("missing.yaml:1:7: base scenario 'nowhere.yaml'"), std::string::npos)
      << m.errors[0];
  EXPECT_NE(m.errors[1].find("nowhere.yaml: cannot read base scenario file"), std::string::npos);
  fs::remove_all(root);
}

TEST(ErrorBudget, ThesisScenariosAreValid) {
  const fs::path dir = furrow::test::source_dir() / "scenarios";
  for (const char* name : {"thesis_field_test", "thesis_loop_textured", "thesis_loop_cut_grass"}) {
    const auto s = load_scenario((dir / (std::string(name) + ".yaml")).string());
    ASSERT_TRUE(s.ok()) << name << ": " << s.errors.front();
    EXPECT_EQ(s.scenario->preset, "thesis") << name;
  }
  int budget = 0;
  for (const auto& e : fs::directory_iterator(dir / "thesis_budget")) {
    const auto s = load_scenario(e.path().string());
    ASSERT_TRUE(s.ok()) << e.path() << ": " << s.errors.front();
    ++budget;
  }
  EXPECT_GE(budget, 20);
}

// The hobby servo: runs at its top speed, stops within half its dead band of the target, and
// the platform lags the horn by the gear play when the motion reverses.
TEST(ErrorBudget, HobbyServoRateDeadBandAndBacklash) {
  ServoSource p;
  p.max_rate_rad_s = 2.0;
  p.deadband_rad = 0.01;
  p.backlash_rad = 0.02;
  HobbyServo s(p, 0.0);
  s.command(1.0, 0.5);
  EXPECT_DOUBLE_EQ(s.motor_at(0.5), 0.0);
  EXPECT_NEAR(s.motor_at(1.1), 0.2, 1e-12);         // 2 rad/s for 0.1 s
  EXPECT_NEAR(s.motor_at(3.0), 0.5 - 0.005, 1e-12);  // stops at the dead band's edge
  EXPECT_NEAR(s.angle_at(3.0), 0.495 - 0.01, 1e-12);  // dragged behind by half the play
  // A target inside the dead band: nothing moves.
  s.command(3.0, 0.497);
  EXPECT_NEAR(s.motor_at(4.0), 0.495, 1e-12);
  // Reversal: the horn first crosses the play, the platform stays until it is taken up.
  s.command(4.0, 0.3);
  EXPECT_NEAR(s.angle_at(4.005), 0.485, 1e-12);  // horn at 0.485, platform still at 0.485
  EXPECT_NEAR(s.motor_at(4.01), 0.475, 1e-12);
  EXPECT_NEAR(s.angle_at(4.01), 0.485, 1e-12);  // within the play: unmoved
  EXPECT_NEAR(s.angle_at(5.0), 0.305 + 0.01, 1e-12);
  // Past moments stay as they were (the history is kept): the exposure of an earlier frame.
  EXPECT_NEAR(s.motor_at(1.1), 0.2, 1e-12);
  EXPECT_DOUBLE_EQ(s.target(), 0.3);
}

TEST(ErrorBudget, CameraClockGivesTheNewestTransferredFrame) {
  CameraClock c;
  c.period_s = 0.04;
  c.phase_s = 0.013;
  // Frames at 0.013 + 0.04 k; available 0.03 s after mid-exposure.
  EXPECT_NEAR(c.newest_before(0.2, 0.03), 0.133, 1e-12);
  EXPECT_NEAR(c.newest_before(0.163, 0.03), 0.133, 1e-12);
  EXPECT_NEAR(c.newest_before(0.1629, 0.03), 0.093, 1e-12);
}

// The two calibrations of the rig as built: the chessboard file rectifies the built cameras (the
// ball's rows agree after R1/P1, R2/P2 to the calibration's error), and the thesis's trend line
// passes near the taped ranges it was fitted to.
TEST(ErrorBudget, StationCalibrationsDescribeTheBuiltRig) {
  const ErrorBudget b = ErrorBudget::thesis();
  StationParams p;
  const StationBuild build = draw_station_build(b, p, 5);
  ASSERT_TRUE(build.left && build.right);
  p.left_build = build.left;
  p.right_build = build.right;
  const StereoStation rig(p);
  const fs::path root = temp_dir("calib");
  std::string e;
  ASSERT_TRUE(write_chessboard_calibration(b, rig, 5, (root / "stereo.yaml").string(), &e)) << e;
  cv::FileStorage fs((root / "stereo.yaml").string(), cv::FileStorage::READ);
  cv::Mat kl, dl, kr, dr, r1, r2, p1, p2;
  fs["camera_matrix_left"] >> kl;
  fs["distortion_coefficients_left"] >> dl;
  fs["camera_matrix_right"] >> kr;
  fs["distortion_coefficients_right"] >> dr;
  fs["R1"] >> r1;
  fs["R2"] >> r2;
  fs["P1"] >> p1;
  fs["P2"] >> p2;
  ASSERT_FALSE(p1.empty());
  // Points at 4-14 m in front of the rig: unrectified rows differ by pixels; rectified, by the
  // calibration's error (0.1 mrad x 700 px: a tenth of a pixel).
  double raw_max = 0, rect_max = 0;
  for (double z = 4; z <= 14; z += 2) {
    for (double x = -1.5; x <= 1.5; x += 1.5) {
      const Eigen::Vector3d pw = rig.world_T_rig(-M_PI / 4) * Eigen::Vector3d(x, -0.3, z);
      const Eigen::Vector3d ql = (rig.world_T_rig_built(-M_PI / 4) * rig.rig_T_camera_built(false)).inverse() * pw;
      const Eigen::Vector3d qr = (rig.world_T_rig_built(-M_PI / 4) * rig.rig_T_camera_built(true)).inverse() * pw;
      const Eigen::Vector2d ul = rig.camera_built(false).project(ql), ur = rig.camera_built(true).project(qr);
      raw_max = std::max(raw_max, std::abs(ul.y() - ur.y()));
      std::vector<cv::Point2f> in_l{cv::Point2f(ul.x(), ul.y())}, in_r{cv::Point2f(ur.x(), ur.y())}, out_l, out_r;
      cv::undistortPoints(in_l, out_l, kl, dl, r1, p1);
      cv::undistortPoints(in_r, out_r, kr, dr, r2, p2);
      rect_max = std::max(rect_max, static_cast<double>(std::abs(out_l[0].y - out_r[0].y)));
    }
  }
  RecordProperty("raw_row_offset_px", std::to_string(raw_max));
  RecordProperty("rectified_row_offset_px", std::to_string(rect_max));
  EXPECT_GT(raw_max, 1.0);
  EXPECT_LT(rect_max, 0.5);
  auto r2f = write_range_curve(b, rig, 5, (root / "curve.yaml").string(),
                               (root / "points.yaml").string(), &e);
  ASSERT_TRUE(r2f) << e;
  EXPECT_GT(*r2f, 0.9);
  EXPECT_LT(*r2f, 1.0);  // a parabola through 1/d: never exact
  const auto curve = furrow::calibrate::load_range_curve_yaml((root / "curve.yaml").string(), &e);
  ASSERT_TRUE(curve) << e;
  EXPECT_EQ(curve->n_points, 13);
  // Source off: the exact law of the ideal rig.
  ErrorBudget ideal = b;
  ideal.stereo_calibration.on = false;
  const StereoStation perfect{StationParams{}};
  auto r2i = write_range_curve(ideal, perfect, 5, (root / "c2.yaml").string(),
                               (root / "p2.yaml").string(), &e);
  ASSERT_TRUE(r2i) << e;
  EXPECT_GT(*r2i, 0.999999);
  fs::remove_all(root);
}

// A short thesis-conditions run: both calibrations in calib/, stamps that increase, dropped
// frames, the servo's read-back next to its command; and switching one source off leaves the
// other sources' draws alone.
TEST(ErrorBudget, ThesisDatasetAndIndependentSources) {
  const fs::path root = temp_dir("thesis");
  const std::string base = std::string(kTiny) +
                           "realism:\n  preset: thesis\n  frame_timing: {drop_probability: 0.2}\n";
  std::ofstream(root / "a.yaml") << base;
  std::ofstream(root / "b.yaml") << base << "  stereo_sync: false\n";
  std::string err;
  ASSERT_EQ(run({(root / "a.yaml").string(), "--out", (root / "a").string(), "--quiet"}, &err), 0)
      << err;
  ASSERT_EQ(run({(root / "b.yaml").string(), "--out", (root / "b").string(), "--quiet"}, &err), 0)
      << err;
  for (const char* f : {"calib/stereo.yaml", "calib/range_curve.yaml", "calib/range_points.yaml",
                        "calib/down.yaml"}) {
    ASSERT_TRUE(fs::exists(root / "a" / f)) << f;
    // The rig, its calibrations and the camera draws do not depend on the synchronisation.
    EXPECT_EQ(read_bytes(root / "a" / f), read_bytes(root / "b" / f)) << f;
  }
  std::ifstream ts(root / "a" / "down" / "timestamps.csv");
  std::string line;
  std::getline(ts, line);
  long long last = -1;
  int frames = 0;
  while (std::getline(ts, line)) {
    const long long stamp = std::stoll(line.substr(line.find(',') + 1));
    EXPECT_GT(stamp, last);
    // Stamps on the 15.625 ms grid of the logging clock.
    EXPECT_EQ(stamp % 15625000, 0) << stamp;
    last = stamp;
    ++frames;
  }
  EXPECT_LT(frames, 31);  // 20 % dropped (of 31)
  EXPECT_GT(frames, 15);
  // The station's stereo pairs differ (exposures apart), the ground camera's frames do not.
  EXPECT_NE(read_bytes(root / "a" / "stereo" / "left" / "000002.png"),
            read_bytes(root / "b" / "stereo" / "left" / "000002.png"));
  EXPECT_EQ(read_bytes(root / "a" / "down" / "000003.png"),
            read_bytes(root / "b" / "down" / "000003.png"));
  fs::remove_all(root);
}

// Every source on (the forward camera and the wind in the cut grass too): the same scenario and
// seed give the same bytes in every file, another seed gives other draws. The sources draw from
// hashed seed streams, never from a shared generator, so this holds whatever the render order.
TEST(ErrorBudget, ThesisDatasetSameSeedIsBitIdentical) {
  const fs::path root = temp_dir("thesis_twice");
  std::ofstream(root / "s.yaml")
      << kTiny << "  front: {preset: forward, rate_hz: 15, width: 160, height: 120}\n"
      << "texture: cut_grass\nrealism: {preset: thesis}\n";
  std::string err;
  for (const char* out : {"a", "b"})
    ASSERT_EQ(run({(root / "s.yaml").string(), "--out", (root / out).string(), "--quiet"}, &err), 0)
        << err;
  ASSERT_EQ(run({(root / "s.yaml").string(), "--out", (root / "c").string(), "--seed", "2",
                 "--quiet"},
                &err),
            0)
      << err;
  std::size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(root / "a")) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), root / "a");
    EXPECT_EQ(read_bytes(e.path()), read_bytes(root / "b" / rel)) << rel;
    ++files;
  }
  EXPECT_GT(files, 40u);  // down, front, both station cameras, calibrations, csv files
  EXPECT_NE(dataset_digest(root / "a"), dataset_digest(root / "c"));
  EXPECT_NE(read_bytes(root / "a" / "calib" / "stereo.yaml"),
            read_bytes(root / "c" / "calib" / "stereo.yaml"));  // another rig as built
  fs::remove_all(root);
}

TEST(ErrorBudget, TerrainReliefSinkageAndAttitude) {
  TerrainParams p;
  p.clod_rms_m = 0.012;
  p.clod_size_m = 0.06;
  const Terrain clods(p);
  double sq = 0, mean = 0;
  int n = 0;
  for (double x = 0; x < 10; x += 0.037)
    for (double y = 0; y < 10; y += 0.041) {
      const double h = clods.height(x, y);
      sq += h * h;
      mean += h;
      ++n;
    }
  EXPECT_NEAR(std::sqrt(sq / n), 0.012, 0.003);
  EXPECT_NEAR(mean / n, 0.0, 0.002);
  EXPECT_FALSE(clods.flat());
  // Ridges along x: the left wheel on a crest and the right one in a furrow roll the body left
  // side up; the body rides at the mean contact height less the sinkage.
  TerrainParams r;
  r.ridge_amplitude_m = 0.02;
  r.ridge_spacing_m = 1.2;  // crest at y = 0, furrow at y = 0.6 = the track width
  r.sinkage_mean_m = 0.015;
  const Terrain ridges(r);
  const PosePerturbation a = ridges.vehicle_attitude(5.0, 0.3, 0.0);  // left wheel y = 0.6
  EXPECT_LT(a.roll_rad, -0.05);                                       // left in the furrow
  const PosePerturbation b = ridges.vehicle_attitude(5.0, -0.3, 0.0);  // right wheel y = -0.6
  EXPECT_NEAR(b.roll_rad, -a.roll_rad, 1e-9);
  EXPECT_NEAR(a.dz_m, -0.015 - 0.02 * 0.0, 0.004);
  EXPECT_DOUBLE_EQ(ridges.sinkage(1.0, 2.0), 0.015);
  EXPECT_TRUE(Terrain(TerrainParams{}).flat());
}
