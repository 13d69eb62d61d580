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
  for (const NodeStats& n : rr.nodes) {
    if (n.id == "undistort") f.frames_in = n.calls;
    if (n.id == motion_node) {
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
      // measured: 6.67 deg, 31.7 deg, 365 frames (26.7 %; no_tracks 53, too_few_tracks 312)
      {"vo_klt_icr", 8.7, 41.0, 0.35},
      // measured: 7.12 deg, 26.2 deg, 365 frames (26.7 %)
      {"vo_klt_rigid", 9.3, 34.0, 0.35},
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

// The phase-correlation chain measures heading from the lateral shift of a camera ahead of the
// axle (thesis 4.1.1). This camera is at the rotation centre, so vo.arc_motion refuses the
// geometry with a clear error instead of reading noise as rotation; a registration that recovers
// rotation (issue 15 item 7) will make it run, and then this test gets bounds like the others.
TEST_F(RealRecording, PhaseCorrelationSaysWhyItCannotMeasureHeadingHere) {
  const Figures f = run("vo_phase_correlation");
  if (f.ran) {
    EXPECT_EQ(f.poses, static_cast<std::int64_t>(kFrames));
    GTEST_SKIP() << "vo_phase_correlation runs on this recording now: give it bounds (1 s "
                    "increment RMS " << f.incr_1s_rms_deg << " deg)";
  }
  EXPECT_NE(f.error.find("ahead of the axle"), std::string::npos) << f.error;
}

}  // namespace
}  // namespace furrow::vo
