// SPDX-License-Identifier: Apache-2.0
// Real data: the downward-camera recording ../shared/data/real/opticflow_direct_dev (a lab floor
// under a flying camera, 1366 frames 320x240 at about 60 fps, 500 Hz motion capture; see its
// README) imported with `furrow import` and its spec experiments/real_opticflow_direct_dev/import.yaml,
// then every downward VO graph (graphs/vo_*.yaml but the two-camera one) and the plain OpenCV
// baseline (graphs/vo_opencv_baseline.yaml) run on it through run_graph with this build's plugins.
//
// Asserted: the import keeps every frame, in order and stamped; every graph processes every frame
// and writes a pose for each; the share of frames without a motion estimate, the 1 s heading-
// increment RMS error and the whole-run heading RMS stay within the bounds measured on this
// recording (docs/vo.md "Real recording"), with a margin. The figures are printed and recorded as
// test properties. Skips with a message when ../shared/data is absent (users' clones).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <string>

#include "furrow/eval/report.hpp"
#include "furrow/eval/trajectory.hpp"
#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/registry.hpp"
#include "test_data.hpp"

namespace furrow::vo {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = 180.0 / 3.14159265358979323846;
constexpr std::size_t kFrames = 1366;

const fs::path kRecording = "real/opticflow_direct_dev";

// Imports the recording once per test process into the build tree.
fs::path imported() {
  static const fs::path dir = [] {
    const fs::path rec = ::furrow::test::shared_data_dir() / kRecording;
    const fs::path out = ::furrow::test::binary_dir() / "test_data" / "real" /
                         ("opticflow_direct_dev_" + std::to_string(::getpid()));
    const std::string cmd =
        "\"" + ::furrow::test::furrow_binary().string() + "\" import \"" +
        (::furrow::test::source_dir() / "experiments" / "real_opticflow_direct_dev" / "import.yaml")
            .string() +
        "\" --images \"" + (rec / "images").string() + "\" --gt \"" + (rec / "mocap.csv").string() +
        "\" --out \"" + out.string() + "\" --force --quiet > \"" + out.string() + ".log\" 2>&1";
    fs::create_directories(out.parent_path());
    if (std::system(cmd.c_str()) != 0) return fs::path();
    return out;
  }();
  return dir;
}

struct Figures {
  bool ran = false;
  std::string error;
  std::int64_t frames_in = 0, poses = 0;
  std::int64_t motion_calls = 0, no_motion = 0;  // the motion node's calls and degraded calls
  std::map<std::string, std::int64_t> reasons;
  double incr_1s_rms_deg = 0, heading_rms_deg = 0;
};

Figures run(const std::string& graph, const std::string& motion_node = "motion") {
  Figures f;
  const fs::path data = imported();
  const fs::path out = data.string() + "_out_" + graph;
  fs::remove_all(out);
  GraphOptions opt;
  opt.vars["dataset"] = data.string();
  opt.vars["out"] = out.string();
  NodeRegistry registry;
  registry.load_default_path();
  RunResult rr;
  try {
    const GraphSpec spec =
        parse_graph_file(::furrow::test::source_dir() / "graphs" / (graph + ".yaml"), opt);
    const ValidatedGraph g = validate_graph(spec, registry);
    RunOptions ro;
    ro.threads = 2;
    rr = run_graph(g, ro);
  } catch (const GraphError& e) {
    f.error = e.what();
    return f;
  }
  if (!rr.status) {
    f.error = rr.status.message();
    return f;
  }
  // A node by its id in the graph's own chain or inside an included one (camera.undistort,
  // down.motion: graphs/chains/).
  const auto is = [](const std::string& id, const std::string& name) {
    return id == name || (id.size() > name.size() &&
                          id.compare(id.size() - name.size() - 1, std::string::npos, "." + name) == 0);
  };
  for (const NodeStats& n : rr.nodes) {
    if (is(n.id, "undistort")) f.frames_in = n.calls;
    if (is(n.id, motion_node)) {
      f.motion_calls = n.calls;
      f.no_motion = n.degraded;
      f.reasons = n.degraded_reasons;
    }
  }
  const eval::Trajectory est = eval::read_tum(out / "trajectory.tum");
  const eval::Trajectory gt = eval::read_tum(data / "groundtruth.tum");
  f.poses = static_cast<std::int64_t>(est.size());
  const eval::EvalOptions options;  // 1 s heading increments; a named object keeps GCC 12 quiet
  const eval::EvalResult e = eval::evaluate(est, gt, options);
  f.incr_1s_rms_deg = e.heading_increments.at(0).rms_rad * kDeg;
  f.heading_rms_deg = e.unaligned.heading.rmse * kDeg;  // VO starts at the true pose
  f.ran = true;
  std::cout << "[ figures  ] real opticflow_direct_dev " << graph << ": 1 s heading-increment RMS "
            << f.incr_1s_rms_deg << " deg, heading RMS " << f.heading_rms_deg << " deg, "
            << f.no_motion << " of " << f.motion_calls << " frames without motion";
  for (const auto& [k, v] : f.reasons) std::cout << " " << k << " " << v;
  std::cout << "\n";
  ::testing::Test::RecordProperty(graph + "_incr_1s_rms_deg", std::to_string(f.incr_1s_rms_deg));
  ::testing::Test::RecordProperty(graph + "_heading_rms_deg", std::to_string(f.heading_rms_deg));
  ::testing::Test::RecordProperty(graph + "_frames_without_motion", std::to_string(f.no_motion));
  return f;
}

bool plugins_available() {
  NodeRegistry registry;
  registry.load_default_path();
  for (const char* t : {"capture.dataset", "undistort", "vo.klt", "vo.opencv_baseline", "io.tum_sink"}) {
    if (!registry.find(t)) return false;
  }
  return fs::exists(::furrow::test::furrow_binary());
}

class RealRecording : public ::testing::Test {
 protected:
  void SetUp() override {
    FURROW_REQUIRE_SHARED_DATA(kRecording / "mocap.csv");
    if (!plugins_available()) GTEST_SKIP() << "furrow binary or io/undistort/vo plugins not built";
    ASSERT_FALSE(imported().empty()) << "furrow import failed, see " << imported().string() << ".log";
  }
};

TEST_F(RealRecording, TheImportKeepsEveryFrameInOrderWithGroundTruth) {
  const fs::path d = imported();
  std::ifstream stamps(d / "down" / "timestamps.csv");
  std::string line;
  std::getline(stamps, line);
  std::size_t rows = 0;
  long long prev = std::numeric_limits<long long>::min();  // the first frame is at -80 ms
  while (std::getline(stamps, line)) {
    const long long t = std::stoll(line.substr(line.find(',') + 1));
    EXPECT_GT(t, prev) << line;
    prev = t;
    ++rows;
  }
  EXPECT_EQ(rows, kFrames);
  const eval::Trajectory gt = eval::read_tum(d / "groundtruth.tum");
  EXPECT_GT(gt.size(), 10000u);  // the 500 Hz motion capture over the frames' span
}

// Bounds: the figures measured on this recording (docs/vo.md "Real recording", 2 threads, this
// commit) with a margin of about 30 %, so that a change that makes a chain worse fails here.
struct Bound {
  const char* graph;
  double max_incr_deg, max_heading_deg, max_no_motion_share;
};

TEST_F(RealRecording, EveryDownwardGraphRunsOnEveryFrame) {
  const Bound bounds[] = {
      // measured 21 Dec (wt-vo2, default graphs): 2.37 deg, 12.8 deg, 5 frames (0.4 %:
      // no_tracks 2, too_few_tracks 3, all in the blurred take-off)
      {"vo_klt_icr", 3.1, 17.0, 0.01},
      // measured: 5.49 deg, 29.8 deg, 5 frames (0.4 %)
      {"vo_klt_rigid", 7.2, 39.0, 0.01},
      // measured: 2.37 deg, 6.28 deg, 21 frames (1.5 %: fit_failed 15 in the take-off)
      {"vo_klt_homography", 3.1, 8.2, 0.025},
      // measured: 2.81 deg, 11.5 deg, 0 frames (3x3 tiles + rigid fit)
      {"vo_phase_correlation", 3.7, 15.0, 0.005},
      // measured: 2.69 deg, 14.4 deg, 2 frames (0.1 %)
      {"vo_opencv_baseline", 3.5, 19.0, 0.01},
  };
  for (const Bound& b : bounds) {
    const Figures f = run(b.graph);
    ASSERT_TRUE(f.ran) << b.graph << ": " << f.error;
    EXPECT_EQ(f.frames_in, static_cast<std::int64_t>(kFrames)) << b.graph;
    EXPECT_EQ(f.poses, static_cast<std::int64_t>(kFrames)) << b.graph;
    EXPECT_EQ(f.motion_calls, static_cast<std::int64_t>(kFrames)) << b.graph;
    EXPECT_LE(f.no_motion, b.max_no_motion_share * kFrames) << b.graph;
    EXPECT_LT(f.incr_1s_rms_deg, b.max_incr_deg) << b.graph;
    EXPECT_LT(f.heading_rms_deg, b.max_heading_deg) << b.graph;
  }
}

// Which frame the ground truth is in (docs/dataset.md "Worked example", "Which frame"): the
// recording's README says the image turns by minus the change of the mocap yaw, which two
// conventions explain: the quaternion rotates world into camera coordinates (inverted), or the
// mocap world is mirrored (x, -y). Both give the same heading increments, so heading metrics
// cannot tell them apart; the direction of travel can. The import reads the quaternion as
// inverted (`gt-orientation: world-in-tracked`), and this test asserts that the ground truth it
// writes is the frame the images move in: over 0.5 s windows of the flight (after the take-off,
// ground-truth displacement >= 5 cm), the direction of the VO's displacement in its own body
// frame (scale-free, independent of any start pose) agrees with the ground truth's displacement
// rotated into the ground truth's body frame (mean resultant near 1, mean near 0). The mirrored
// reading is printed beside it for the record (0.42-0.48 resultant, the difference turning with
// twice the direction of travel), not asserted: it is not what the import writes.
struct Agreement {
  std::size_t windows = 0;
  double mean_deg = 0, resultant = 0, within_30deg = 0;
};

Agreement direction_agreement(const eval::Trajectory& est, const eval::Trajectory& gt,
                              bool mirror_gt) {
  auto gt_at = [&](std::int64_t t) {
    auto it = std::lower_bound(gt.begin(), gt.end(), t,
                               [](const eval::StampedPose2& p, std::int64_t v) { return p.t_ns < v; });
    if (it == gt.begin()) return *it;
    if (it == gt.end()) return gt.back();
    const eval::StampedPose2& b = *it;
    const eval::StampedPose2& a = *(it - 1);
    const double w = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
    eval::StampedPose2 p = a;
    p.x += w * (b.x - a.x);
    p.y += w * (b.y - a.y);
    p.yaw += w * std::remainder(b.yaw - a.yaw, 2 * M_PI);
    return p;
  };
  constexpr std::int64_t kWindow = 500'000'000, kTakeOff = 4'000'000'000;
  double c = 0, s = 0;
  std::size_t within = 0;
  Agreement r;
  std::size_t i = 0;
  while (i < est.size()) {
    std::size_t j = i;
    while (j < est.size() && est[j].t_ns < est[i].t_ns + kWindow) ++j;
    if (j >= est.size()) break;
    const eval::StampedPose2 &a = est[i], &b = est[j];
    i = j;
    if (a.t_ns - est.front().t_ns < kTakeOff) continue;
    const double ex = b.x - a.x, ey = b.y - a.y;
    const double vx = std::cos(a.yaw) * ex + std::sin(a.yaw) * ey;
    const double vy = -std::sin(a.yaw) * ex + std::cos(a.yaw) * ey;
    const eval::StampedPose2 ga = gt_at(a.t_ns), gb = gt_at(b.t_ns);
    const double gx = gb.x - ga.x, gy = (gb.y - ga.y) * (mirror_gt ? -1.0 : 1.0);
    if (std::hypot(gx, gy) < 0.05 || std::hypot(vx, vy) <= 0.0) continue;
    const double bx = std::cos(ga.yaw) * gx + std::sin(ga.yaw) * gy;
    const double by = -std::sin(ga.yaw) * gx + std::cos(ga.yaw) * gy;
    const double d = std::remainder(std::atan2(vy, vx) - std::atan2(by, bx), 2 * M_PI);
    c += std::cos(d);
    s += std::sin(d);
    if (std::fabs(d) < 30.0 / kDeg) ++within;
    ++r.windows;
  }
  if (r.windows == 0) return r;
  r.mean_deg = std::atan2(s, c) * kDeg;
  r.resultant = std::hypot(c, s) / static_cast<double>(r.windows);
  r.within_30deg = static_cast<double>(within) / static_cast<double>(r.windows);
  return r;
}

TEST_F(RealRecording, ImportedGroundTruthMovesAsTheImages) {
  for (const char* graph : {"vo_opencv_baseline", "vo_klt_icr"}) {
    const Figures f = run(graph);
    ASSERT_TRUE(f.ran) << graph << ": " << f.error;
    const fs::path out = imported().string() + "_out_" + graph;
    const eval::Trajectory est = eval::read_tum(out / "trajectory.tum");
    const eval::Trajectory gt = eval::read_tum(imported() / "groundtruth.tum");
    const Agreement as_imported = direction_agreement(est, gt, false);
    const Agreement mirrored = direction_agreement(est, gt, true);  // printed only
    for (const auto& [name, a] : {std::pair{"as imported", as_imported}, {"mirrored", mirrored}}) {
      std::cout << "[ figures  ] real opticflow_direct_dev " << graph
                << ": direction of travel, VO against ground truth " << name << ": " << a.windows
                << " windows of 0.5 s, mean difference " << a.mean_deg << " deg, mean resultant "
                << a.resultant << ", " << 100.0 * a.within_30deg << " % within 30 deg\n";
    }
    // measured: 29 windows, mean -2.0 / -1.7 deg, resultant 0.94 / 0.95, 83 % within 30 deg
    ASSERT_GT(as_imported.windows, 20u) << graph;
    EXPECT_GT(as_imported.resultant, 0.85) << graph;
    EXPECT_LT(std::fabs(as_imported.mean_deg), 10.0) << graph;
    EXPECT_GT(as_imported.within_30deg, 0.7) << graph;
  }
}

// The thesis' arc model (graphs/vo_phase_correlation_arc.yaml) measures heading from the lateral
// shift of a camera ahead of the axle (thesis 4.1.1). This camera is at the rotation centre, so
// vo.arc_motion refuses the geometry with a clear error instead of reading noise as rotation;
// the default vo_phase_correlation.yaml (tiles + rigid fit) runs here and is bounded above.
TEST_F(RealRecording, ArcModelSaysWhyItCannotMeasureHeadingHere) {
  const Figures f = run("vo_phase_correlation_arc");
  ASSERT_FALSE(f.ran) << "the arc model ran with the camera at the rotation centre";
  EXPECT_NE(f.error.find("ahead of the axle"), std::string::npos) << f.error;
}

}  // namespace
}  // namespace furrow::vo
