// SPDX-License-Identifier: Apache-2.0
// furrow ab end to end: a two-variant, two-dataset toy experiment run through run_ab_cli with
// the real furrow binary and a fixture plugin (tests/ab/fixture_nodes.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "ab_cli.hpp"
#include "furrow/ab/experiment.hpp"
#include "furrow/ab/report.hpp"
#include "furrow/ab/runner.hpp"
#include "furrow/eval/eval_cli.hpp"
#include "test_data.hpp"

namespace furrow::ab {
namespace {

namespace fs = std::filesystem;

struct CliRun {
  int rc = 0;
  std::string out, err;
};

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

// A circle like the fixture source's, as ground truth (TUM).
void write_circle_gt(const fs::path& dir, double radius) {
  fs::create_directories(dir);
  std::ofstream f(dir / "groundtruth.tum");
  f.precision(17);
  for (int i = 0; i < 100; ++i) {
    const double t = i / 10.0;
    const double a = 0.5 * t / radius;
    f << t << " " << radius * std::sin(a) << " " << radius * (1 - std::cos(a)) << " 0 0 0 "
      << std::sin(a / 2) << " " << std::cos(a / 2) << "\n";
  }
}

constexpr const char* kGraph = R"(name: toy
description: circle source with noise -> TUM
vars:
  dataset: .
  out: out/toy
  radius: 2
nodes:
  - id: src
    type: abfix.circle
    params:
      radius: ${radius}
      count: 100
      rate_hz: 10
  - id: sink
    type: abfix.tum_sink
    params: {path: "${out}/trajectory.tum"}
    inputs:
      in: src.out
)";

std::string experiment_text(const std::string& extra_variants = "") {
  return R"(name: toy
description: two noise levels on two circles
graph: toy_graph.yaml
variants:
  - name: clean
    set: {src.noise: 0.01, src.seed: "{repeat}"}
  - name: noisy
    set: {src.noise: 0.2, src.seed: "{repeat}"}
)" + extra_variants +
         R"(datasets:
  - name: small
    path: data/small
    var: {radius: 2}
  - name: big
    path: data/big
    var: {radius: 3}
repeats: 2
threads: 1
metrics: [ate_rmse_m, final_error_m]
compare: [clean, noisy]
)";
}

class AbTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    work_ = fs::path(FURROW_AB_WORK_DIR) / info->name();
    fs::remove_all(work_);
    fs::create_directories(work_);
    write(work_ / "toy_graph.yaml", kGraph);
    write_circle_gt(work_ / "data" / "small", 2.0);
    write_circle_gt(work_ / "data" / "big", 3.0);
    // Once per process: the plugin loader does not skip a folder listed twice.
    static const bool path_set = [] {
      std::string path = FURROW_AB_FIXTURE_DIR;
      if (const char* old = std::getenv("FURROW_PLUGIN_PATH"); old && *old)
        path += std::string(":") + old;
      return setenv("FURROW_PLUGIN_PATH", path.c_str(), 1) == 0;
    }();
    ASSERT_TRUE(path_set);
  }

  fs::path write_experiment(const std::string& text, const std::string& name = "toy.yaml") {
    write(work_ / name, text);
    return work_ / name;
  }

  CliRun ab(std::vector<std::string> args) {
    args.push_back("--furrow");
    args.push_back(FURROW_AB_FURROW_BIN);
    std::ostringstream out, err;
    CliRun r;
    r.rc = run_ab_cli(args, out, err);
    r.out = out.str();
    r.err = err.str();
    return r;
  }

  CliRun run_toy(const fs::path& out, std::vector<std::string> extra = {"--no-plots"}) {
    std::vector<std::string> args = {(work_ / "toy.yaml").string(), "--out", out.string(), "--jobs",
                                     "2"};
    args.insert(args.end(), extra.begin(), extra.end());
    return ab(args);
  }

  fs::path work_;
};

// results.csv as rows of fields (header first).
std::vector<std::vector<std::string>> read_csv(const fs::path& p) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(read(p));
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
    if (!line.empty() && line.back() == ',') f.push_back("");
    rows.push_back(f);
  }
  return rows;
}

TEST_F(AbTest, RunsToyExperimentAndReports) {
  write_experiment(experiment_text());
  const bool have_plots = furrow::eval::find_plot_python().has_value();
  const CliRun r = run_toy(work_ / "out", {});
  ASSERT_EQ(r.rc, 0) << r.out << r.err;
  EXPECT_NE(r.err.find("8/8"), std::string::npos) << "progress bar: " << r.err;

  const auto rows = read_csv(work_ / "out" / "results.csv");
  ASSERT_EQ(rows.size(), 9u);
  EXPECT_EQ(rows[0], (std::vector<std::string>{"index", "variant", "dataset", "repeat", "status",
                                               "ate_rmse_m", "final_error_m"}));
  std::map<std::string, double> ate;  // variant/dataset -> sum over repeats
  for (std::size_t i = 1; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i].size(), 7u);
    EXPECT_EQ(rows[i][0], std::to_string(i - 1));
    EXPECT_EQ(rows[i][4], "ok");
    ate[rows[i][1] + "/" + rows[i][2]] += std::stod(rows[i][5]);
  }
  EXPECT_EQ(rows[1][1], "clean");
  EXPECT_EQ(rows[1][2], "small");
  EXPECT_EQ(rows[8][1], "noisy");
  EXPECT_EQ(rows[8][2], "big");
  EXPECT_GT(ate["noisy/small"], 5 * ate["clean/small"]);
  EXPECT_GT(ate["noisy/big"], 5 * ate["clean/big"]);

  const std::string html = read(work_ / "out" / "report.html");
  EXPECT_NE(html.find("<table"), std::string::npos);
  EXPECT_NE(html.find("(ate_rmse_m)"), std::string::npos);
  EXPECT_NE(html.find("(final_error_m)"), std::string::npos);
  EXPECT_NE(html.find("Paired comparison: clean"), std::string::npos);
  EXPECT_NE(html.find("abfix.circle"), std::string::npos) << "per-node timing table";
  // The best ATE (clean) is marked on both datasets and overall.
  const auto ate_table = html.substr(html.find("(ate_rmse_m)"));
  const auto clean_row = ate_table.substr(ate_table.find("<td class=\"l\">clean"));
  EXPECT_NE(clean_row.substr(0, clean_row.find("</tr>")).find("&#9733;"), std::string::npos);
  const auto noisy_row = ate_table.substr(ate_table.find("<td class=\"l\">noisy"));
  EXPECT_EQ(noisy_row.substr(0, noisy_row.find("</tr>")).find("&#9733;"), std::string::npos);

  const std::string json = read(work_ / "out" / "results.json");
  EXPECT_NE(json.find("\"format\": \"furrow.ab/1\""), std::string::npos);
  EXPECT_TRUE(fs::exists(work_ / "out" / "runs" / "noisy" / "big" / "1" / "run.log"));
  EXPECT_TRUE(fs::exists(work_ / "out" / "runs" / "noisy" / "big" / "1" / "eval.json"));
  if (have_plots) {
    EXPECT_TRUE(fs::exists(work_ / "out" / "plots" / "small" / "clean" / "trajectory.png"));
    EXPECT_NE(html.find("<img src=\"plots/small/clean/trajectory.png\""), std::string::npos);
  }
}

TEST_F(AbTest, ResumeDoesNotRerunFinishedCells) {
  write_experiment(experiment_text());
  ASSERT_EQ(run_toy(work_ / "out").rc, 0);
  const fs::path traj = work_ / "out" / "runs" / "clean" / "small" / "0" / "trajectory.tum";
  const auto before = fs::last_write_time(traj);
  // A cell whose done marker is gone is run again; the others are not.
  const fs::path redo = work_ / "out" / "runs" / "noisy" / "big" / "1";
  fs::remove(redo / "cell.json");
  const auto redo_before = fs::last_write_time(redo / "trajectory.tum");
  const CliRun r = run_toy(work_ / "out");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("7 already done"), std::string::npos) << r.out;
  EXPECT_EQ(fs::last_write_time(traj), before);
  EXPECT_TRUE(fs::exists(redo / "cell.json"));
  EXPECT_NE(fs::last_write_time(redo / "trajectory.tum"), redo_before);
}

TEST_F(AbTest, ShardsMergeToTheUnshardedResult) {
  write_experiment(experiment_text());
  ASSERT_EQ(run_toy(work_ / "all").rc, 0);
  const CliRun s1 = run_toy(work_ / "s1", {"--no-plots", "--shard", "1/2"});
  const CliRun s2 = run_toy(work_ / "s2", {"--no-plots", "--shard", "2/2"});
  ASSERT_EQ(s1.rc, 0) << s1.err;
  ASSERT_EQ(s2.rc, 0) << s2.err;
  EXPECT_EQ(read_csv(work_ / "s1" / "results.csv").size(), 5u);
  // Only even cells in shard 1.
  EXPECT_TRUE(fs::exists(work_ / "s1" / "runs" / "clean" / "small" / "0"));
  EXPECT_FALSE(fs::exists(work_ / "s1" / "runs" / "clean" / "small" / "1"));

  const CliRun m = ab({"merge", (work_ / "s1").string(), (work_ / "s2").string(), "--out",
                       (work_ / "merged").string()});
  ASSERT_EQ(m.rc, 0) << m.out << m.err;
  const auto a = read_csv(work_ / "all" / "results.csv");
  const auto b = read_csv(work_ / "merged" / "results.csv");
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].size(), b[i].size());
    for (std::size_t k = 0; k < a[i].size(); ++k) {
      if (i > 0 && k >= 5) {
        EXPECT_NEAR(std::stod(a[i][k]), std::stod(b[i][k]), 1e-12) << "row " << i << " col " << k;
      } else {
        EXPECT_EQ(a[i][k], b[i][k]);
      }
    }
  }
  EXPECT_NE(read(work_ / "merged" / "report.html").find("8 ok"), std::string::npos);

  // A merge with a shard missing says so and fails.
  const CliRun half = ab({"merge", (work_ / "s1").string(), "--out", (work_ / "half").string()});
  EXPECT_EQ(half.rc, 1);
  EXPECT_NE(half.out.find("4 missing"), std::string::npos) << half.out;
}

TEST_F(AbTest, FailingVariantIsReportedWithoutStoppingOthers) {
  write_experiment(experiment_text("  - name: broken\n    set: {src.no_such_param: 1}\n"));
  const CliRun r = run_toy(work_ / "out");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("broken / small / 0) failed"), std::string::npos) << r.err;
  const auto rows = read_csv(work_ / "out" / "results.csv");
  ASSERT_EQ(rows.size(), 13u);
  int ok = 0, failed = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    if (rows[i][1] == "broken") {
      EXPECT_EQ(rows[i][4], "failed");
      ++failed;
    } else {
      EXPECT_EQ(rows[i][4], "ok");
      ++ok;
    }
  }
  EXPECT_EQ(ok, 8);
  EXPECT_EQ(failed, 4);
  const std::string html = read(work_ / "out" / "report.html");
  EXPECT_NE(html.find("Failed cells"), std::string::npos);
  EXPECT_NE(html.find("no_such_param"), std::string::npos) << "the log tail is in the report";
  // Failed cells are retried on the next run; finished ones are not.
  const CliRun again = run_toy(work_ / "out");
  EXPECT_EQ(again.rc, 1);
  EXPECT_NE(again.out.find("8 already done"), std::string::npos) << again.out;
}

TEST_F(AbTest, BadExperimentFileNamesTheLine) {
  const fs::path f = write_experiment(R"(name: toy
graph: toy_graph.yaml
variants:
  - name: a
repeats: many
datasets:
  - name: d
    path: data/small
    colour: red
metrics: [ate_rmse_m, no_such_metric]
)");
  const CliRun r = ab({f.string(), "--out", (work_ / "out").string()});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("toy.yaml:5:10: error: 'repeats' must be an integer"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("toy.yaml:9:5: error: unknown dataset key 'colour'"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("toy.yaml:10:23: error: unknown metric 'no_such_metric'"), std::string::npos)
      << r.err;

  const fs::path syntax = write_experiment("name: toy\nvariants: [\n", "syntax.yaml");
  const CliRun s = ab({syntax.string(), "--dry-run"});
  EXPECT_EQ(s.rc, 2);
  EXPECT_NE(s.err.find("syntax.yaml:"), std::string::npos) << s.err;

  const fs::path dup = write_experiment(
      "graph: g.yaml\nvariants:\n  - name: a\n  - name: a\ndatasets:\n  - {name: d, path: x}\n",
      "dup.yaml");
  const CliRun d = ab({dup.string(), "--dry-run"});
  EXPECT_EQ(d.rc, 2);
  EXPECT_NE(d.err.find("dup.yaml:4:1: error: variant name 'a' is used twice (first at line 3)"),
            std::string::npos)
      << d.err;
}

// A key given twice in an experiment file (the shared check of graph, scenario and experiment
// loaders): an error at its line, not a silent first-one-wins.
TEST_F(AbTest, DuplicateKeyInExperimentNamesTheLine) {
  const fs::path f = write_experiment(
      "graph: toy_graph.yaml\nrepeats: 2\nvariants:\n  - name: a\nrepeats: 3\n"
      "datasets:\n  - {name: d, path: data/small}\n",
      "dupkey.yaml");
  const CliRun r = ab({f.string(), "--dry-run"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("dupkey.yaml:5:1: error: duplicate key 'repeats' (first at line 2)"),
            std::string::npos)
      << r.err;
}

// An invalid variant graph: the cell's failure names the graph file and the line of the error
// (before: only "furrow run exited with status 2").
TEST_F(AbTest, InvalidVariantGraphIsNamedWithItsLine) {
  write(work_ / "bad_graph.yaml",
        "vars: {dataset: x, out: y, radius: 1}\nnodes:\n  - id: src\n    type: no.such_type\n");
  write_experiment(experiment_text("  - name: bad\n    graph: bad_graph.yaml\n"));
  const CliRun r = run_toy(work_ / "out");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("bad_graph.yaml:4:11: error: unknown node type 'no.such_type'"),
            std::string::npos)
      << r.err;
}

TEST_F(AbTest, SweepExpandsAndDryRunListsCells) {
  const fs::path f = write_experiment(R"(graph: toy_graph.yaml
variants:
  - name: sweep
    set: {src.seed: 7}
    sweep:
      src.noise: [0, 0.1]
      src.count: [50, 100]
  - name: "n{src.noise}"
    sweep: {src.noise: [0.3]}
datasets:
  - {name: small, path: data/small}
  - {name: sim, scenario: scenarios/none.yaml, seeds: [1, 2]}
)");
  const Experiment e = parse_experiment_file(f);
  ASSERT_EQ(e.variants.size(), 5u);
  EXPECT_EQ(e.variants[0].name, "sweep_noise=0_count=50");
  EXPECT_EQ(e.variants[3].name, "sweep_noise=0.1_count=100");
  EXPECT_EQ(e.variants[3].sets,
            (std::vector<std::string>{"src.seed=7", "src.noise=0.1", "src.count=100"}));
  EXPECT_EQ(e.variants[4].name, "n0.3");
  ASSERT_EQ(e.datasets.size(), 3u);
  EXPECT_EQ(e.datasets[2].name, "sim_s2");
  EXPECT_EQ(e.datasets[2].seed, 2);
  EXPECT_EQ(make_cells(e).size(), 15u);

  const CliRun r = ab({f.string(), "--dry-run", "--shard", "2/4"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("5 variants x 3 datasets x 1 repeats = 15 cells"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("scenario"), std::string::npos) << "missing scenario noted";
  EXPECT_NE(r.out.find("4 of 15 cells in shard 2/4"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--set src.noise=0.1 --set src.count=100"), std::string::npos) << r.out;
}

TEST_F(AbTest, SimulatedDatasetFailureFailsItsCellsOnly) {
  write_experiment(experiment_text() + "");
  std::string text = experiment_text();
  text.replace(text.find("repeats: 2"), 10, "repeats: 1");
  text.replace(text.find("  - name: big\n    path: data/big"), 31,
               "  - name: big\n    scenario: no_such_scenario.yaml");
  write_experiment(text);
  const CliRun r = run_toy(work_ / "out");
  EXPECT_EQ(r.rc, 1) << r.err;
  const auto rows = read_csv(work_ / "out" / "results.csv");
  ASSERT_EQ(rows.size(), 5u);
  for (std::size_t i = 1; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i][4], rows[i][2] == "big" ? "failed" : "ok") << rows[i][1] << "/" << rows[i][2];
  }
}

TEST(AbUnits, ParsesTheStatsTable) {
  const std::string log =
      "[undistort] some info line\n"
      "node               type                          calls    emitted     p50_us     p99_us  "
      "max_queue  dropped\n"
      "data               capture.dataset                 263        786    19692.7    45448.0     "
      "     0        0\n"
      "odom               vo.odometry                     524        524        0.5       23.1     "
      "     9        0\n"
      "                     zero_confidence = 1\n"
      "wall time 8.216 s\n"
      "furrow: run failed: something\n";
  const auto rows = parse_stats_table(log);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].id, "odom");
  EXPECT_EQ(rows[1].type, "vo.odometry");
  EXPECT_DOUBLE_EQ(rows[1].calls, 524);
  EXPECT_DOUBLE_EQ(rows[0].p50_us, 19692.7);
  EXPECT_DOUBLE_EQ(rows[0].p99_us, 45448.0);
}

TEST(AbUnits, SummaryUsesTheSampleStd) {
  const Summary s = summarize({1.0, 2.0, 3.0, 4.0});
  EXPECT_EQ(s.n, 4);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_NEAR(s.std, std::sqrt(5.0 / 3.0), 1e-15);
  EXPECT_EQ(summarize({7.0}).std, 0.0);
  EXPECT_EQ(summarize({}).n, 0);
}

TEST(AbUnits, CellRecordRoundTripsThroughJson) {
  CellRecord r;
  r.cell = Cell{5, 1, 0, 2};
  r.variant = "v";
  r.dataset = "d";
  r.status = "failed";
  r.exit_code = 2;
  r.wall_s = 0.1 + 0.2;
  r.message = "said \"no\"\n";
  r.log_tail = "line 1\n\ttabbed \\ back: {braces} [x] #hash\n";
  r.metrics = {{"ate_rmse_m", 1.0 / 3.0}, {"final_error_m", NAN}};
  r.timing = {NodeTiming{"src", "abfix.circle", 101, 0.25, 30.5}};
  r.plots = {"plots/trajectory.png"};
  r.dir = "/tmp/x/runs/v/d/2";
  const CellRecord b = record_from_json_text(record_to_json(r, "/tmp/x"), "/tmp/x");
  EXPECT_EQ(b.cell.index, 5);
  EXPECT_EQ(b.cell.variant, 1);
  EXPECT_EQ(b.cell.repeat, 2);
  EXPECT_EQ(b.status, "failed");
  EXPECT_EQ(b.exit_code, 2);
  EXPECT_EQ(b.wall_s, r.wall_s);
  EXPECT_EQ(b.message, r.message);
  EXPECT_EQ(b.log_tail, r.log_tail);
  EXPECT_EQ(b.metrics.at("ate_rmse_m"), 1.0 / 3.0);
  EXPECT_TRUE(std::isnan(b.metrics.at("final_error_m")));
  ASSERT_EQ(b.timing.size(), 1u);
  EXPECT_EQ(b.timing[0].type, "abfix.circle");
  EXPECT_EQ(b.timing[0].p99_us, 30.5);
  EXPECT_EQ(b.plots, r.plots);
  EXPECT_EQ(b.dir, r.dir);
}

// Every experiment shipped in experiments/ parses and lists its cells.
TEST(AbExperiments, ShippedExperimentsParse) {
  const fs::path dir = furrow::test::source_dir() / "experiments";
  int count = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    ++count;
    std::ostringstream out, err;
    const int rc = run_ab_cli({entry.path().string(), "--dry-run"}, out, err);
    EXPECT_EQ(rc, 0) << entry.path() << ": " << err.str();
    EXPECT_NE(out.str().find(" cells\n"), std::string::npos) << out.str();
  }
  EXPECT_GE(count, 7);
}

}  // namespace
}  // namespace furrow::ab
