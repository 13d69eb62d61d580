// SPDX-License-Identifier: Apache-2.0
// Issue 17: the filter's default noise model must be consistent on the simulated field test
// chain (graphs/field_test.yaml: KLT + ICR visual odometry, stereo station, gated EKF, every
// parameter at its default): the mean NIS of the fixes and the mean NEES of the poses against
// the ground truth inside their chi-square bands. Before: mean NIS 0.49 against 2 (the monitor
// said too_low): the noise model was pessimistic.
//
// The graph runs in this process on the first 12 s of scenarios/field_test.yaml (the test writes
// that scenario with `duration_s: 12` and simulates it once into the build folder: 361 downward
// frames, 61 stereo pairs, from the start near the station along the first pass), with
// collectors on ekf.pose (mean and covariance), ekf.nis, station.range_bearing.range and
// odometry.increment. It prints the figures of docs/fusion.md "Noise model": the NIS and NEES
// means against their bands, and the station's and the odometry's errors alone against their
// covariances. FURROW_CONSISTENCY_DATASET=DIR measures another dataset (the whole field test);
// FURROW_CONSISTENCY_SET="node.param=value ..." runs with --set overrides (what-if);
// FURROW_CONSISTENCY_DUMP=1 prints every pose, fix and increment. Skips when the furrow binary or
// a plugin is missing.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <vector>

#include <Eigen/Cholesky>

#include "furrow/angle.hpp"
#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/messages.hpp"
#include "furrow/registry.hpp"
#include "fusion/consistency.hpp"
#include "fusion/ekf.hpp"
#include "test_data.hpp"

namespace furrow::fusion {
namespace {

namespace fs = std::filesystem;

// A sink keeping every (stamp, value) it gets in a process-wide log.
template <class T>
class Log : public Node {
 public:
  struct Params {};
  static constexpr Input<T> kIn{"in", "packets to keep"};
  static void declare(Contract<Params>& c) {
    c.summary("keeps packets");
    c.input(kIn);
  }
  explicit Log(const Params&) {}
  furrow::Status process(const InputSet& in, OutputSet&) override {
    std::lock_guard<std::mutex> lock(mu());
    items().emplace_back(in.stamp(), *in.get(kIn));
    return furrow::Status::ok();
  }
  static std::mutex& mu() {
    static std::mutex m;
    return m;
  }
  static std::vector<std::pair<Timestamp, T>>& items() {
    static std::vector<std::pair<Timestamp, T>> v;
    return v;
  }
};

struct Truth {
  std::vector<double> t, x, y, theta;
  // Linear interpolation (the heading through its shortest arc).
  bool at(double s, Eigen::Vector3d* q) const {
    if (t.empty() || s < t.front() - 1e-6 || s > t.back() + 1e-6) return false;
    const auto it = std::lower_bound(t.begin(), t.end(), s);
    std::size_t i = static_cast<std::size_t>(it - t.begin());
    if (i == 0) i = 1;
    if (i >= t.size()) i = t.size() - 1;
    const double a = std::clamp((s - t[i - 1]) / (t[i] - t[i - 1]), 0.0, 1.0);
    (*q)(0) = x[i - 1] + a * (x[i] - x[i - 1]);
    (*q)(1) = y[i - 1] + a * (y[i] - y[i - 1]);
    (*q)(2) = wrap_angle(theta[i - 1] + a * wrap_angle(theta[i] - theta[i - 1]));
    return true;
  }
};

Truth read_tum(const fs::path& p) {
  Truth g;
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    double t, x, y, z, qx, qy, qz, qw;
    if (!(s >> t >> x >> y >> z >> qx >> qy >> qz >> qw)) continue;
    g.t.push_back(t);
    g.x.push_back(x);
    g.y.push_back(y);
    g.theta.push_back(2.0 * std::atan2(qz, qw));
  }
  return g;
}

struct Band {
  double lower, upper;
};
Band band_of_mean(int samples, int dof, double p) {
  Band b{};
  NisMonitor::band(samples, dof, p, &b.lower, &b.upper);
  return b;
}

TEST(FieldConsistency, DefaultNoiseModelIsConsistentOnTheSimulatedFieldTest) {
  const fs::path bin = ::furrow::test::binary_dir();
  const fs::path src = ::furrow::test::source_dir();
  const fs::path plugins = bin / "lib" / "furrow" / "plugins";
  if (!fs::exists(bin / "bin" / "furrow")) GTEST_SKIP() << "furrow binary not built";
  for (const char* p : {"io", "undistort", "vo", "stereo", "fusion", "util"}) {
    if (!fs::exists(plugins / ("libfurrow_" + std::string(p) + ".so"))) {
      GTEST_SKIP() << "plugin not built: " << p;
    }
  }
  fs::path data;
  if (const char* env = std::getenv("FURROW_CONSISTENCY_DATASET")) {
    data = env;
  } else {
    // Today's field-test scenario, cut to 12 s (CI time: the station's ray tracing dominates).
    const fs::path dir = bin / "test_data" / "fusion";
    fs::create_directories(dir);
    const fs::path scenario = dir / "field_test_12s.yaml";
    {
      std::ifstream in(src / "scenarios" / "field_test.yaml");
      std::stringstream text;
      text << in.rdbuf();
      std::ofstream out(scenario.string() + ".tmp" + std::to_string(::getpid()));
      out << text.str() << "\nduration_s: 12\n";
    }
    fs::rename(scenario.string() + ".tmp" + std::to_string(::getpid()), scenario);
    data = dir / "field_test_12s";
    const std::string failed = ::furrow::test::simulate_once(scenario, data);
    ASSERT_TRUE(failed.empty()) << failed;
  }

  NodeRegistry reg;
  reg.load_directory(plugins);
  reg.add(make_node_type<Log<msg::Pose2D>>("test.poses"));
  reg.add(make_node_type<Log<msg::Scalar>>("test.nis"));
  reg.add(make_node_type<Log<msg::RangeBearing>>("test.fixes"));
  reg.add(make_node_type<Log<msg::MotionIncrement>>("test.increments"));
  GraphOptions go;
  go.vars["dataset"] = data.string();
  go.vars["out"] = (fs::temp_directory_path() / ("furrow-consistency-" + std::to_string(::getpid()))).string();
  // FURROW_CONSISTENCY_SET="node.param=value node.param=value": what-if runs (not in CI).
  if (const char* env = std::getenv("FURROW_CONSISTENCY_SET")) {
    std::istringstream sets(env);
    std::string one;
    while (sets >> one) go.sets.push_back(one);
  }
  GraphSpec spec = parse_graph_file(src / "graphs" / "field_test.yaml", go);
  auto add_log = [&](const std::string& id, const std::string& type, const std::string& from,
                     const std::string& port) {
    NodeSpec n;
    n.id = id;
    n.type = type;
    spec.nodes.push_back(n);
    EdgeSpec e;
    e.from_node = from;
    e.from_port = port;
    e.to_node = id;
    e.to_port = "in";
    spec.edges.push_back(e);
  };
  add_log("log_poses", "test.poses", "ekf", "pose");
  add_log("log_nis", "test.nis", "ekf", "nis");
  add_log("log_fixes", "test.fixes", "station.range_bearing", "range");
  add_log("log_increments", "test.increments", "down.odometry", "increment");
  const ValidatedGraph g = validate_graph(spec, reg);
  Log<msg::Pose2D>::items().clear();
  Log<msg::Scalar>::items().clear();
  Log<msg::RangeBearing>::items().clear();
  Log<msg::MotionIncrement>::items().clear();
  RunOptions o;
  o.threads = 2;
  const RunResult r = run_graph(g, o);
  ASSERT_TRUE(r.status.is_ok()) << r.status.message();
  std::error_code ec;
  fs::remove_all(go.vars["out"], ec);

  const Truth truth = read_tum(data / "groundtruth.tum");
  ASSERT_FALSE(truth.t.empty());
  // NEES of every pose: e' P^-1 e, and its position (2 dof) and heading (1 dof) parts.
  double nees = 0, nees_xy = 0, nees_th = 0;
  int poses = 0;
  for (const auto& [stamp, p] : Log<msg::Pose2D>::items()) {
    Eigen::Vector3d q;
    if (!truth.at(to_seconds(stamp), &q)) continue;
    Eigen::Vector3d e(q(0) - p.x, q(1) - p.y, wrap_angle(q(2) - p.theta));
    const double one = e.dot(p.covariance.llt().solve(e));
    nees += one;
    if (std::getenv("FURROW_CONSISTENCY_DUMP")) {
      std::printf("POSE %.3f %.9g %.6f %.6f %.6f %.3g %.3g %.3g\n", to_seconds(stamp), one, e(0), e(1),
                  e(2), std::sqrt(p.covariance(0, 0)), std::sqrt(p.covariance(1, 1)),
                  std::sqrt(p.covariance(2, 2)));
    }
    const Eigen::Vector2d exy = e.head<2>();
    nees_xy += exy.dot(p.covariance.topLeftCorner<2, 2>().llt().solve(exy));
    nees_th += e(2) * e(2) / p.covariance(2, 2);
    ++poses;
  }
  ASSERT_GT(poses, 50);
  nees /= poses;
  nees_xy /= poses;
  nees_th /= poses;
  std::vector<double> nis;
  for (const auto& [stamp, v] : Log<msg::Scalar>::items()) {
    nis.push_back(v.value);
    if (std::getenv("FURROW_CONSISTENCY_DUMP")) std::printf("NIS %.3f %.6g\n", to_seconds(stamp), v.value);
  }
  ASSERT_GE(nis.size(), 15u);
  double nis_mean = 0;
  for (double v : nis) nis_mean += v;
  nis_mean /= static_cast<double>(nis.size());
  std::vector<double> sorted = nis;
  std::sort(sorted.begin(), sorted.end());
  // The fixes alone against the truth: normalized range and bearing errors (R's share of S).
  double fix_r = 0, fix_b = 0;
  int fixes = 0;
  for (const auto& [stamp, f] : Log<msg::RangeBearing>::items()) {
    Eigen::Vector3d q;
    if (!f.valid || !truth.at(to_seconds(stamp), &q)) continue;
    const double er = f.range - std::hypot(q(0), q(1));
    const double eb = wrap_angle(f.bearing - std::atan2(q(1), q(0)));
    if (std::getenv("FURROW_CONSISTENCY_DUMP")) {
      std::printf("FIX %.3f %.4f %.5f %.6f %.5f %.6f\n", to_seconds(stamp), std::hypot(q(0), q(1)), er,
                  eb, std::sqrt(f.covariance(0, 0)), std::sqrt(f.covariance(1, 1)));
    }
    fix_r += er * er / f.covariance(0, 0);
    fix_b += eb * eb / f.covariance(1, 1);
    ++fixes;
  }
  // The odometry alone against the truth: each increment's errors normalized by its Gamma, and
  // the same summed over windows of 6 increments (the fix interval) against the summed Gamma plus
  // the filter's process noise Q (eq. 6.8, default coefficients), which is what the filter adds
  // between two fixes. A white error has the same ratio in both; a correlated one grows.
  double inc_d = 0, inc_t = 0, win_d = 0, win_t = 0, win_dq = 0, win_tq = 0;
  int incs = 0, wins = 0;
  {
    const auto& items = Log<msg::MotionIncrement>::items();
    double sum_ed = 0, sum_et = 0, sum_gd = 0, sum_gt = 0, sum_qd = 0, sum_qt = 0;
    int in_window = 0;
    const ProcessNoise k;
    for (std::size_t i = 1; i < items.size(); ++i) {
      Eigen::Vector3d a, b;
      if (!truth.at(to_seconds(items[i - 1].first), &a) || !truth.at(to_seconds(items[i].first), &b))
        continue;
      const msg::MotionIncrement& m = items[i].second;
      if (!(m.confidence > 0) || !(m.covariance(0, 0) > 0) || !(m.covariance(1, 1) > 0)) continue;
      const double dd = (b(0) - a(0)) * std::cos(a(2)) + (b(1) - a(1)) * std::sin(a(2));
      const double dt = wrap_angle(b(2) - a(2));
      const double ed = m.d_distance - dd, et = wrap_angle(m.d_theta - dt);
      if (std::getenv("FURROW_CONSISTENCY_DUMP")) {
        std::printf("INC %.6f %.6f %.6f %.9g %.9g %.6f\n", ed, et, m.d_distance, m.covariance(0, 0),
                    m.covariance(1, 1), m.d_theta);
      }
      inc_d += ed * ed / m.covariance(0, 0);
      inc_t += et * et / m.covariance(1, 1);
      ++incs;
      sum_ed += ed;
      sum_et += et;
      sum_gd += m.covariance(0, 0);
      sum_gt += m.covariance(1, 1);
      sum_qd += k.k_ss * std::fabs(m.d_distance);
      sum_qt += k.k_stheta * std::fabs(m.d_distance) + k.k_thetatheta * std::fabs(m.d_theta);
      if (++in_window == 6) {
        win_d += sum_ed * sum_ed / sum_gd;
        win_t += sum_et * sum_et / sum_gt;
        win_dq += sum_ed * sum_ed / (sum_gd + sum_qd);
        win_tq += sum_et * sum_et / (sum_gt + sum_qt);
        ++wins;
        sum_ed = sum_et = sum_gd = sum_gt = sum_qd = sum_qt = 0;
        in_window = 0;
      }
    }
  }
  if (incs > 0 && wins > 0) {
    std::printf("odometry alone: %d increments, mean (e_D^2/Gamma_DD) %.3f, (e_th^2/Gamma_thth) %.3f;"
                " over %d windows of 6: %.3f, %.3f against Gamma, %.3f, %.3f against Gamma + Q\n",
                incs, inc_d / incs, inc_t / incs, wins, win_d / wins, win_t / wins, win_dq / wins,
                win_tq / wins);
  }
  const int n = static_cast<int>(nis.size());
  // 99 % two-sided bands of the mean: n independent chi-square(2) NIS values; for the NEES,
  // time-averaged over correlated poses, the band of as many independent draws as fixes (each
  // fix is what brings new information), which is the wider, honest one.
  const Band nis_band = band_of_mean(n, 2, 0.99);
  const Band nees_band = band_of_mean(n, 3, 0.99);
  const double gated = static_cast<double>(std::count_if(nis.begin(), nis.end(),
                                                        [](double v) { return v > 5.991; })) / n;
  std::printf(
      "field consistency on %s: %d fixes, mean NIS %.3f (median %.3f, %.1f %% above 5.991; 99%% "
      "band [%.3f, %.3f] for 2 dof), %d poses, mean NEES %.3f (band [%.3f, %.3f] for 3 dof; "
      "position %.3f of 2, heading %.3f of 1); fixes alone: mean (e_r/sigma_r)^2 %.3f, "
      "(e_b/sigma_b)^2 %.3f over %d\n",
      data.filename().c_str(), n, nis_mean, sorted[sorted.size() / 2], 100.0 * gated,
      nis_band.lower, nis_band.upper, poses, nees, nees_band.lower, nees_band.upper, nees_xy,
      nees_th, fixes ? fix_r / fixes : 0.0, fixes ? fix_b / fixes : 0.0, fixes);
  ::testing::Test::RecordProperty("nis_mean", std::to_string(nis_mean));
  ::testing::Test::RecordProperty("nees_mean", std::to_string(nees));
  EXPECT_GE(nis_mean, nis_band.lower) << "pessimistic: the noise model overstates the errors";
  EXPECT_LE(nis_mean, nis_band.upper) << "overconfident: the noise model understates the errors";
  EXPECT_GE(nees, nees_band.lower) << "pessimistic covariance";
  EXPECT_LE(nees, nees_band.upper) << "overconfident covariance";
}

}  // namespace
}  // namespace furrow::fusion
