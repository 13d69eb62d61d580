// SPDX-License-Identifier: Apache-2.0
// End to end: `furrow sim` makes small straight and square-loop datasets (downward camera,
// 320x240, 30 fps), graphs/vo_klt_icr.yaml (and the other single-camera graphs) run on them
// through validate_graph / run_graph with the plugins of this build (FURROW_PLUGIN_PATH), and the
// trajectory is compared with groundtruth.tum: final position error in % of the distance driven
// and final heading error. Thesis Table 4.1: 8.13 % / 5.93 % loop closure; goals < 0.5 % straight
// 10 m, < 1 % loop closure, heading < 2 deg. The figures are printed and recorded as test
// properties; the assertions only catch a broken chain (they are far looser than the goals).
//
// Datasets are cached under <build>/test_data/vo_nodes/ (delete the folder after changing the
// simulator). Skips when the furrow binary or the io / undistort / vo plugins are not built.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/registry.hpp"
#include "sanitizer.hpp"
#include "test_data.hpp"

namespace furrow::vo {
namespace {

namespace fs = std::filesystem;

struct TumPose {
  double t, x, y, theta;
};

std::vector<TumPose> read_tum(const fs::path& file) {
  std::vector<TumPose> v;
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    double t, x, y, z, qx, qy, qz, qw;
    if (!(s >> t >> x >> y >> z >> qx >> qy >> qz >> qw)) continue;
    v.push_back({t, x, y, 2.0 * std::atan2(qz, qw)});
  }
  return v;
}

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

const fs::path kFurrow = fs::path(::furrow::test::binary_dir()) / "bin" / "furrow";

// Generates (once) a dataset from a scenario text.
fs::path dataset(const std::string& name, const std::string& scenario) {
  const fs::path root = fs::path(::furrow::test::binary_dir()) / "test_data" / "vo_nodes";
  const fs::path dir = root / name;
  if (fs::exists(dir / "groundtruth.tum") && fs::exists(dir / "dataset.yaml")) return dir;
  fs::create_directories(root);
  const fs::path yaml = root / (name + "." + std::to_string(::getpid()) + ".yaml");
  std::ofstream(yaml) << scenario;
  const bool ok = ::furrow::test::simulate_once(yaml, dir).empty();
  fs::remove(yaml);
  return ok ? dir : fs::path();
}

struct Result {
  double distance = 0, final_error = 0, heading_error_deg = 0;
  std::size_t poses = 0;
  bool ok = false;
};

Result run_vo(const std::string& graph, const fs::path& data, const std::string& tag) {
  Result r;
  const fs::path out = fs::path(::furrow::test::binary_dir()) / "test_data" / "vo_nodes" /
                       ("out_" + tag + "_" + graph);
  fs::remove_all(out);
  GraphOptions opt;
  opt.vars["dataset"] = data.string();
  opt.vars["out"] = out.string();
  NodeRegistry registry;
  registry.load_default_path();
  try {
    const GraphSpec spec =
        parse_graph_file(fs::path(::furrow::test::source_dir()) / "graphs" / (graph + ".yaml"), opt);
    const ValidatedGraph g = validate_graph(spec, registry);
    RunOptions ro;
    ro.threads = 2;
    const RunResult rr = run_graph(g, ro);
    EXPECT_TRUE(rr.status) << rr.status.message();
    if (!rr.status) return r;
  } catch (const GraphError& e) {
    ADD_FAILURE() << e.what();
    return r;
  }
  const auto est = read_tum(out / "trajectory.tum");
  const auto gt = read_tum(data / "groundtruth.tum");
  if (est.empty() || gt.size() < 2) {
    ADD_FAILURE() << "empty trajectory or groundtruth";
    return r;
  }
  for (std::size_t i = 1; i < gt.size(); ++i) {
    r.distance += std::hypot(gt[i].x - gt[i - 1].x, gt[i].y - gt[i - 1].y);
  }
  // Ground truth at the estimate's last stamp (nearest sample).
  const TumPose& e = est.back();
  const TumPose* g = &gt.front();
  for (const TumPose& p : gt) {
    if (std::abs(p.t - e.t) < std::abs(g->t - e.t)) g = &p;
  }
  for (const TumPose& p : est) {
    EXPECT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta));
  }
  r.final_error = std::hypot(e.x - g->x, e.y - g->y);
  r.heading_error_deg = std::abs(wrap(e.theta - g->theta)) * 180.0 / M_PI;
  r.poses = est.size();
  r.ok = true;
  return r;
}

void report(const std::string& what, const Result& r) {
  const double pct = 100.0 * r.final_error / std::max(r.distance, 1e-9);
  std::cout << "[ figures  ] " << what << ": distance " << r.distance << " m, final error "
            << r.final_error << " m = " << pct << " % of distance, heading error "
            << r.heading_error_deg << " deg, " << r.poses << " poses\n";
  ::testing::Test::RecordProperty(what + "_final_error_pct", std::to_string(pct));
  ::testing::Test::RecordProperty(what + "_heading_error_deg", std::to_string(r.heading_error_deg));
}

bool plugins_available() {
  NodeRegistry registry;
  registry.load_default_path();
  for (const char* t : {"capture.dataset", "undistort", "vo.klt", "io.tum_sink"}) {
    if (!registry.find(t)) return false;
  }
  return fs::exists(kFurrow);
}

constexpr const char* kStraight = R"(name: vo_nodes_straight_10m
seed: 11
vehicle:
  start: {x: 1.0, y: 2.0, theta: 0.0}
  manoeuvre: {pattern: straight, length_m: 10}
  controller: {gear: 3, throttle: 0.8}
sensors:
  down: {preset: tractor, rate_hz: 30, width: 320, height: 240}
  groundtruth: {rate_hz: 30}
texture: procedural
)";

constexpr const char* kSquare = R"(name: vo_nodes_square_5m
seed: 21
vehicle:
  start: {x: 2.0, y: 2.0, theta: 0.0}
  manoeuvre: {pattern: square_loop, side_m: 5, turn: left}
  controller: {gear: 3, throttle: 0.8, lookahead_m: 1.0}
sensors:
  down: {preset: tractor, rate_hz: 30, width: 320, height: 240}
  groundtruth: {rate_hz: 30}
texture: procedural
)";

TEST(VoNodesIntegration, StraightTenMetres) {
  FURROW_SKIP_UNDER_ASAN(
      "renders and tracks a 10 m run, several minutes under ASan; the VoNodes tests run the same "
      "nodes on short sequences");
  if (!plugins_available()) GTEST_SKIP() << "furrow binary or io/undistort/vo plugins not built";
  const fs::path data = dataset("straight_10m_320", kStraight);
  ASSERT_FALSE(data.empty()) << "furrow sim failed";
  for (const char* graph : {"vo_klt_icr", "vo_klt_rigid", "vo_phase_correlation"}) {
    const Result r = run_vo(graph, data, "straight");
    ASSERT_TRUE(r.ok) << graph;
    report(std::string("straight_10m_") + graph, r);
    EXPECT_GT(r.distance, 9.0);
    EXPECT_LT(r.final_error, 0.10 * r.distance) << graph;
    EXPECT_LT(r.heading_error_deg, 10.0) << graph;
  }
}

// Thesis Fig. 4.8's 15 fps case: 43 px of image motion per frame at 320x240, under the vehicle's
// shadow. Before vo.klt's motion prior the coarse pyramid levels locked onto the static shadow rim
// and this run lost 35-42 % of the distance (seed 12); with it, 0.7 % (rigid) and 1.5 % (ICR).
constexpr const char* kStraight15 = R"(name: vo_nodes_straight_10m_15fps
seed: 12
vehicle:
  start: {x: 1.0, y: 2.0, theta: 0.0}
  manoeuvre: {pattern: straight, length_m: 10}
  controller: {gear: 3, throttle: 0.8}
sensors:
  down: {preset: tractor, rate_hz: 15, width: 320, height: 240}
  groundtruth: {rate_hz: 30}
texture: procedural
)";

TEST(VoNodesIntegration, StraightTenMetresAtFifteenFps) {
  if (!plugins_available()) GTEST_SKIP() << "furrow binary or io/undistort/vo plugins not built";
  const fs::path data = dataset("straight_10m_15fps_320", kStraight15);
  ASSERT_FALSE(data.empty()) << "furrow sim failed";
  for (const char* graph : {"vo_klt_icr", "vo_klt_rigid"}) {
    const Result r = run_vo(graph, data, "straight15");
    ASSERT_TRUE(r.ok) << graph;
    report(std::string("straight_10m_15fps_") + graph, r);
    EXPECT_GT(r.distance, 9.0);
    EXPECT_LT(r.final_error, 0.03 * r.distance) << graph;
    EXPECT_LT(r.heading_error_deg, 3.0) << graph;
  }
}

TEST(VoNodesIntegration, SquareLoop) {
  FURROW_SKIP_UNDER_ASAN(
      "renders and tracks a square loop, several minutes under ASan; the VoNodes tests run the "
      "same nodes on short sequences");
  if (!plugins_available()) GTEST_SKIP() << "furrow binary or io/undistort/vo plugins not built";
  const fs::path data = dataset("square_5m_320", kSquare);
  ASSERT_FALSE(data.empty()) << "furrow sim failed";
  const Result r = run_vo("vo_klt_icr", data, "square");
  ASSERT_TRUE(r.ok);
  report("square_5m_vo_klt_icr", r);
  EXPECT_GT(r.distance, 15.0);
  EXPECT_LT(r.final_error, 0.10 * r.distance);
}

// The camera mounting comes from the dataset: the rover preset's camera is 0.50 m high and 0.15 m
// behind the axle (the graphs' fallback is the tractor's 0.60 m, 0.75 m ahead). Run without any
// --var, the distance must come out right; with the tractor's height it would be 20 % long.
constexpr const char* kRoverStraight = R"(name: vo_nodes_rover_straight_5m
seed: 13
vehicle:
  start: {x: 1.0, y: 2.0, theta: 0.0}
  manoeuvre: {pattern: straight, length_m: 5}
  controller: {gear: 3, throttle: 0.8}
sensors:
  down: {preset: rover, rate_hz: 30, width: 320, height: 240}
  groundtruth: {rate_hz: 30}
texture: procedural
)";

TEST(VoNodesIntegration, TheMountingComesFromTheDataset) {
  if (!plugins_available()) GTEST_SKIP() << "furrow binary or io/undistort/vo plugins not built";
  const fs::path data = dataset("rover_straight_5m_320", kRoverStraight);
  ASSERT_FALSE(data.empty()) << "furrow sim failed";
  // What the graph reads (GraphSpec::vars after the file variables).
  GraphOptions opt;
  opt.vars["dataset"] = data.string();
  const GraphSpec spec = parse_graph_file(
      fs::path(::furrow::test::source_dir()) / "graphs" / "vo_klt_icr.yaml", opt);
  EXPECT_DOUBLE_EQ(std::stod(spec.vars.at("camera.height")), 0.5);
  EXPECT_DOUBLE_EQ(std::stod(spec.vars.at("camera.ahead")), -0.15);
  EXPECT_TRUE(spec.notes.empty());
  for (const char* graph : {"vo_klt_icr", "vo_klt_rigid"}) {
    const Result r = run_vo(graph, data, "rover");
    ASSERT_TRUE(r.ok) << graph;
    report(std::string("rover_straight_5m_") + graph, r);
    EXPECT_GT(r.distance, 4.5);
    // Scale error of a wrong height shows in the final error along the path: 0.6 / 0.5 would
    // put it at 20 % of the distance.
    EXPECT_LT(r.final_error, 0.03 * r.distance) << graph;
  }
  // A --var still overrides the dataset (and so shows what ignoring the mounting costs).
  GraphOptions wrong = opt;
  wrong.vars["camera.height"] = "0.60";
  EXPECT_DOUBLE_EQ(std::stod(parse_graph_file(fs::path(::furrow::test::source_dir()) / "graphs" /
                                                  "vo_klt_icr.yaml",
                                              wrong)
                                 .vars.at("camera.height")),
                   0.6);
}

// ---- no silent degradation: `furrow run` on frames without texture ---------------------------

std::string read_text(const fs::path& file) {
  std::ifstream f(file);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

// `furrow ARGS 2> err`; returns the exit status.
int furrow_run(const std::string& args, const fs::path& err) {
  const std::string cmd = "\"" + kFurrow.string() + "\" " + args + " 2> \"" + err.string() + "\"";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(VoGraphsDegraded, FurrowRunWarnsSummarisesAndFailsOnRequest) {
  NodeRegistry registry;
  registry.load_default_path();
  if (!fs::exists(kFurrow) || !registry.find("capture.images") || !registry.find("vo.klt")) {
    GTEST_SKIP() << "furrow binary or capture/vo plugins not built";
  }
  const fs::path dir = fs::path(::furrow::test::binary_dir()) / "test_data" / "vo_nodes" /
                       ("blank_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "images");
  for (int i = 0; i < 30; ++i) {  // a grey floor without texture: nothing to track
    char name[32];
    std::snprintf(name, sizeof name, "%03d.png", i);
    cv::imwrite((dir / "images" / name).string(), cv::Mat(240, 320, CV_8UC1, cv::Scalar(128)));
  }
  auto graph = [&](const std::string& top) {
    const fs::path g = dir / "blank.yaml";
    std::ofstream(g) << top << R"(nodes:
  - id: cam
    type: capture.images
    params: {path: ")" << (dir / "images" / "*.png").string() << R"(", fps: 30, camera: down}
  - id: flow
    type: vo.klt
    inputs: {image: cam.image}
  - id: project
    type: vo.ground_projection
    params: {model: pinhole, fx: 300, fy: 300, height: 0.6, ahead: 0.75}
    inputs: {flow: flow.flow}
  - id: motion
    type: vo.icr
    inputs: {flow: project.flow}
)";
    return g.string();
  };
  const fs::path err = dir / "err.txt";
  // Default: exit 0, one warning per degrading node, and the summary (first frame excluded).
  ASSERT_EQ(furrow_run("run \"" + graph("") + "\"", err), 0) << read_text(err);
  std::string text = read_text(err);
  EXPECT_NE(text.find("[flow] warning: 19 of the first 20 calls without usable output (no_tracks "
                      "19)"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("[motion] warning:"), std::string::npos) << text;
  EXPECT_NE(text.find("furrow: degraded: motion (vo.icr): 29 of 30 calls (96.7 %) without usable "
                      "output: no_tracks 29"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("furrow: degraded: flow (vo.klt): 29 of 30 calls"), std::string::npos)
      << text;
  // --max-degraded makes it an error (exit 1) naming every node over the limit.
  EXPECT_EQ(furrow_run("run \"" + graph("") + "\" --max-degraded 0.05", err), 1);
  text = read_text(err);
  EXPECT_NE(text.find("run failed: calls without usable output above max_degraded 5 % "
                      "(--max-degraded): 'flow' (vo.klt) 96.7 %"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("'motion' (vo.icr) 96.7 %"), std::string::npos) << text;
  // The graph's own limit, and the command line overriding it.
  EXPECT_EQ(furrow_run("run \"" + graph("max_degraded: 0.5\n") + "\"", err), 1) << read_text(err);
  EXPECT_NE(read_text(err).find("the graph's max_degraded"), std::string::npos) << read_text(err);
  EXPECT_EQ(furrow_run("run \"" + graph("max_degraded: 0.5\n") + "\" --max-degraded 1", err), 0)
      << read_text(err);
  EXPECT_EQ(furrow_run("run \"" + graph("") + "\" --max-degraded 2", err), 2);
  EXPECT_NE(read_text(err).find("--max-degraded expects a share from 0 to 1"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace furrow::vo
