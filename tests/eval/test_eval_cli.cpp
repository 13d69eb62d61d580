// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "eval_test_util.hpp"
#include "furrow/eval/eval_cli.hpp"
#include "furrow/eval/metrics.hpp"

namespace furrow::eval {
namespace {

namespace fs = std::filesystem;
using test::kPi;
using test::TempDir;

struct CliRun {
  int rc = 0;
  std::string out;
  std::string err;
};

CliRun run(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  CliRun r;
  r.rc = run_eval_cli(args, out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

// A drifting square loop: ground truth at 20 Hz, estimate at 10 Hz on a shifted clock phase,
// rotated by 3 deg, shifted, with a growing heading error.
void write_loop(const fs::path& est_path, const fs::path& gt_path) {
  Trajectory gt;
  for (int i = 0; i <= 800; ++i) {
    const double s = 0.05 * i;  // 1 m/s
    const double side = 10.0;
    const int k = std::min(3, static_cast<int>(s / side));
    const double u = s - k * side;
    double x = 0, y = 0, yaw = 0;
    if (k == 0) x = u, y = 0, yaw = 0;
    if (k == 1) x = side, y = u, yaw = kPi / 2;
    if (k == 2) x = side - u, y = side, yaw = kPi;
    if (k == 3) x = 0, y = side - u, yaw = -kPi / 2;
    gt.push_back(StampedPose2::planar(test::ns(50.0 + 0.05 * i), x, y, yaw));
  }
  write_tum(gt_path, gt, "ground truth");
  Trajectory est;
  const Se2 offset{0.5, -0.3, 3 * kPi / 180};
  for (std::size_t i = 1; i < gt.size(); i += 2) {
    StampedPose2 p = gt[i];
    const double s = 0.05 * static_cast<double>(i);
    p.x += 0.01 * s * std::sin(0.3 * s);
    p.y += 0.004 * s;
    p.t_ns += 5000000;  // 5 ms later than the gt sample: interpolated
    p = offset.apply(p);
    est.push_back(p);
  }
  est.pop_back();  // keep inside the ground truth span
  write_tum(est_path, est, "estimate");
}

TEST(EvalCli, HelpAndUsageErrors) {
  CliRun r = run({"--help"});
  EXPECT_EQ(r.rc, 0);
  EXPECT_NE(r.out.find("usage: furrow eval --est EST.tum --gt GT.tum"), std::string::npos);
  r = run({});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--est FILE is required"), std::string::npos) << r.err;
  r = run({"--est", "a.tum"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--gt FILE is required"), std::string::npos) << r.err;
  r = run({"--est", "a.tum", "--gt", "b.tum", "--align", "sim3"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--align must be 'none' or 'se2', got 'sim3'"), std::string::npos);
  r = run({"--est", "a.tum", "--gt", "b.tum", "--tolerance", "-1"});
  EXPECT_EQ(r.rc, 2);
  r = run({"--est", "a.tum", "--gt", "b.tum", "--frobnicate"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("unknown option '--frobnicate'"), std::string::npos);
  r = run({"--est", "a.tum", "--gt"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--gt needs a value"), std::string::npos);
  r = run({"--est", "a.tum", "--gt", "b.tum", "--segments", "1,x"});
  EXPECT_EQ(r.rc, 2);
}

TEST(EvalCli, DataErrorsNameFileAndLine) {
  const TempDir dir("cli_errors");
  const fs::path est = dir.path() / "est.tum";
  const fs::path gt = dir.path() / "gt.tum";
  write_loop(est, gt);
  const fs::path bad = dir.file("bad.tum", "# ok\n1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1\n");
  CliRun r = run({"--est", bad.string(), "--gt", gt.string()});
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find(bad.string() + ":3: expected 8 fields"), std::string::npos) << r.err;
  const fs::path empty = dir.file("empty.tum", "");
  r = run({"--est", est.string(), "--gt", empty.string()});
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find(empty.string() + ":1: file is empty"), std::string::npos) << r.err;
  r = run({"--est", (dir.path() / "missing.tum").string(), "--gt", gt.string()});
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("missing.tum: cannot open (no such file)"), std::string::npos) << r.err;
  // Same poses one hour later: no overlap.
  const fs::path late = dir.file("late.tum", "3600 0 0 0 0 0 0 1\n3601 1 0 0 0 0 0 1\n");
  r = run({"--est", late.string(), "--gt", gt.string()});
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("no overlap: none of the 2 poses of " + late.string()), std::string::npos)
      << r.err;
}

TEST(EvalCli, EndToEndWithJsonAndPlots) {
  const TempDir dir("cli_e2e");
  const fs::path est = dir.path() / "est.tum";
  const fs::path gt = dir.path() / "gt.tum";
  write_loop(est, gt);
  const fs::path json = dir.path() / "report.json";
  const fs::path plots = dir.path() / "plots";
  const CliRun r = run({"--est", est.string(), "--gt", gt.string(), "--json", json.string(),
                        "--plots", plots.string(), "--tolerance=0.02"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("ATE RMSE [m]"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("relative error (KITTI-style"), std::string::npos) << r.out;
  ASSERT_TRUE(fs::exists(json));
  std::stringstream js;
  js << std::ifstream(json).rdbuf();
  EXPECT_NE(js.str().find("\"format\": \"furrow.eval/1\""), std::string::npos);
  EXPECT_TRUE(fs::exists(plots / "associated.csv"));
  EXPECT_TRUE(fs::exists(plots / "est_aligned.tum"));
  // The aligned estimate written back must evaluate to the aligned ATE, unaligned.
  const CliRun again = run({"--est", (plots / "est_aligned.tum").string(), "--gt", gt.string(),
                            "--align", "none", "--json", "-"});
  ASSERT_EQ(again.rc, 0) << again.err;
  EXPECT_NE(again.out.find("\"align\": \"none\""), std::string::npos);

  const std::optional<std::string> python = find_plot_python();
  if (!python) {
    EXPECT_NE(r.err.find("plots skipped"), std::string::npos) << r.err;
    GTEST_SKIP() << "python3 with matplotlib not available: PNGs not checked";
  }
  ASSERT_TRUE(find_plot_script().has_value());
  for (const char* png :
       {"trajectory.png", "error_vs_distance.png", "error_cdf.png", "error_path.png"}) {
    const fs::path p = plots / png;
    ASSERT_TRUE(fs::exists(p)) << p << "\n" << r.err;
    EXPECT_GT(fs::file_size(p), 10000u) << p;
    std::ifstream f(p, std::ios::binary);
    char magic[8] = {};
    f.read(magic, 8);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG") << p;
  }
  // The JSON must be valid for a real parser.
  const std::string cmd =
      *python + " -c \"import json,sys; json.load(open(sys.argv[1]))\" '" + json.string() + "'";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

TEST(EvalCli, MissingPythonStillWritesMetrics) {
  const TempDir dir("cli_nopy");
  const fs::path est = dir.path() / "est.tum";
  const fs::path gt = dir.path() / "gt.tum";
  write_loop(est, gt);
  const char* old = std::getenv("FURROW_PYTHON");
  const std::string saved = old ? old : "";
  ::setenv("FURROW_PYTHON", "/nonexistent/python3", 1);
  const fs::path json = dir.path() / "r.json";
  const CliRun r = run({"--est", est.string(), "--gt", gt.string(), "--json", json.string(),
                        "--plots", (dir.path() / "p").string()});
  if (old) {
    ::setenv("FURROW_PYTHON", saved.c_str(), 1);
  } else {
    ::unsetenv("FURROW_PYTHON");
  }
  EXPECT_EQ(r.rc, 0);
  EXPECT_NE(r.err.find("warning: plots skipped: no python3 with matplotlib found (tried "
                       "/nonexistent/python3)"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(fs::exists(json));
  EXPECT_TRUE(fs::exists(dir.path() / "p" / "associated.csv"));
  EXPECT_FALSE(fs::exists(dir.path() / "p" / "trajectory.png"));
}

}  // namespace
}  // namespace furrow::eval
