// The copies of graphs/field_test.yaml's localization chain keep its parameters.
//
// graphs/field_test.yaml is the evaluated system (undistort -> vo.klt -> vo.ground_projection ->
// vo.icr -> vo.odometry -> fusion.ekf <- stereo.range_bearing <- stereo.match <- stereo.tag_detect).
// The A/B variants, the onboard and closed-loop graphs and the split tractor/station graphs copy
// that chain by hand; tuning one of them silently makes it stop being "the same system". For every
// chain node type this test compares the node's parameters in each copy with field_test.yaml's and
// fails on any difference that is not in the copy's allow-list below (each entry with its reason).
// An allow-list entry that no longer differs fails too, so the list stays exact.
//
// What is compared: GraphSpec::params from furrow::parse_graph_file with each graph's own default
// vars, i.e. AFTER ${var} substitution (the parser keeps no unsubstituted text). That is the
// meaningful comparison anyway: a tuned `vars: down_height` reaches vo.ground_projection only
// through substitution. The price is that paths built from a var with another default (the
// dataset folder, a live calibration file) differ and are allow-listed. A parameter set in one
// graph and left to the node's default in the other counts as a difference (no plugin is loaded
// here, so the default is unknown); numbers are compared by value (0.60 == 0.6).
//
// FURROW_GRAPHS_DIR, if set, replaces the repository's graphs/ folder (to check a modified copy).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <ostream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "furrow/graph.hpp"
#include "test_data.hpp"

namespace fs = std::filesystem;
using furrow::GraphSpec;
using furrow::NodeSpec;
using furrow::ParamSetting;

namespace {

const char* const kReference = "field_test.yaml";

// The node types of the shared chain (each occurs once in field_test.yaml).
const std::vector<std::string> kChainTypes = {
    "undistort",         "vo.klt",       "vo.ground_projection", "vo.icr",     "vo.odometry",
    "stereo.tag_detect", "stereo.match", "stereo.range_bearing", "fusion.ekf",
};

struct Absent {
  std::string type;
  std::string reason;
};
struct Intended {
  std::string type;
  std::string param;
  std::string reason;
};
struct Copy {
  std::string file;                // under graphs/
  std::vector<Absent> absent;      // chain types the copy does not have, on purpose
  std::vector<Intended> differs;   // parameters that differ from field_test.yaml, on purpose
};

// gtest shows the file, not the bytes, in the test's description (and in ctest's test list).
void PrintTo(const Copy& c, std::ostream* os) { *os << "graphs/" << c.file; }

// clang-format off
const std::vector<Copy> kCopies = {
    {"field_test_no_gate.yaml",
     {},
     {{"fusion.ekf", "gate", "the variant itself: none instead of chi_square (thesis Figure 7.6)"},
      {"fusion.ekf", "gate_probability", "only read by the chi_square gate, which is off here"}}},

    {"field_test_phase_correlation.yaml",
     {{"vo.klt", "replaced by vo.phase_correlation (the variant itself, thesis 4.1)"},
      {"vo.icr", "replaced by vo.arc_motion (the variant itself, thesis 4.1.1)"}},
     {}},

    {"field_test_onboard.yaml",
     {},
     // vars: dataset defaults to out/datasets/small_default (the onboard-latency rehearsal
     // recording, bench/bench_onboard_latency.cpp), so the calibration paths under it differ.
     {{"undistort", "calibration", "dataset var default: small_default recording, not field_test"},
      {"vo.ground_projection", "calibration", "dataset var default: small_default, not field_test"},
      {"stereo.range_bearing", "calibration", "dataset var default: small_default, not field_test"}}},

    {"closed_loop_sim.yaml",
     {},
     {{"undistort", "calibration", "calibration of the simulated sensors, ${calib} (closed_loop_calib)"},
      {"vo.ground_projection", "calibration", "calibration of the simulated sensors, ${calib}"},
      {"stereo.range_bearing", "calibration", "calibration of the simulated sensors, ${calib}"},
      {"vo.odometry", "initial_pose", "no groundtruth start input: starts at the planned pose"},
      {"fusion.ekf", "initial_pose", "no groundtruth start input: starts at the planned pose"}}},

    {"tractor.yaml",
     {{"stereo.tag_detect", "station half: fixes arrive over io.subscribe (graphs/station.yaml)"},
      {"stereo.match", "station half: fixes arrive over io.subscribe (graphs/station.yaml)"},
      {"stereo.range_bearing", "station half: fixes arrive over io.subscribe (graphs/station.yaml)"}},
     {}},

    {"tractor_live.yaml",
     {{"stereo.tag_detect", "station half: fixes arrive over io.subscribe (graphs/station_live.yaml)"},
      {"stereo.match", "station half: fixes arrive over io.subscribe (graphs/station_live.yaml)"},
      {"stereo.range_bearing", "station half: fixes arrive over io.subscribe (station_live.yaml)"}},
     {{"undistort", "calibration", "live camera: the ${calibration} file, not a dataset's"},
      {"vo.ground_projection", "calibration", "live camera: the ${calibration} file, not a dataset's"},
      {"vo.odometry", "initial_pose", "no groundtruth on the vehicle: starts at the first pass"},
      {"fusion.ekf", "initial_pose", "no groundtruth on the vehicle: starts at the first pass"},
      {"fusion.ekf", "k_ss", "real ground: conservative drift until characterized (docs/fusion.md)"},
      {"fusion.ekf", "k_stheta", "real ground: conservative drift until characterized"},
      {"fusion.ekf", "k_thetatheta", "real ground: conservative drift until characterized"}}},

    {"station.yaml",
     {{"undistort", "tractor half (graphs/tractor.yaml)"},
      {"vo.klt", "tractor half (graphs/tractor.yaml)"},
      {"vo.ground_projection", "tractor half (graphs/tractor.yaml)"},
      {"vo.icr", "tractor half (graphs/tractor.yaml)"},
      {"vo.odometry", "tractor half (graphs/tractor.yaml)"},
      {"fusion.ekf", "tractor half (graphs/tractor.yaml)"}},
     {{"stereo.range_bearing", "calibration",
       "${calibration} defaults to \"\" (standalone on the pinned values); split replays pass the dataset's"},
      // Pinned, with the node's defaults (plugins/stereo/range_bearing_node.hpp), so unchanged in
      // effect; they only apply when calibration is empty.
      {"stereo.range_bearing", "focal_px", "pinned = node default 700, used without calibration file"},
      {"stereo.range_bearing", "cx_px", "pinned = node default 319.5, used without calibration file"},
      {"stereo.range_bearing", "baseline_m", "pinned = node default 0.40, used without calibration file"},
      {"stereo.range_bearing", "sigma_disparity", "pinned = node default 0.15"},
      {"stereo.range_bearing", "max_range", "pinned = node default 40"}}},

    {"station_live.yaml",
     {{"undistort", "tractor half (graphs/tractor_live.yaml)"},
      {"vo.klt", "tractor half (graphs/tractor_live.yaml)"},
      {"vo.ground_projection", "tractor half (graphs/tractor_live.yaml)"},
      {"vo.icr", "tractor half (graphs/tractor_live.yaml)"},
      {"vo.odometry", "tractor half (graphs/tractor_live.yaml)"},
      {"fusion.ekf", "tractor half (graphs/tractor_live.yaml)"}},
     {{"stereo.range_bearing", "calibration", "live pair: the file stereo.rectify writes, not a dataset's"},
      {"stereo.range_bearing", "sigma_disparity", "real cameras: conservative 0.25 px (docs/fusion.md)"},
      {"stereo.range_bearing", "sigma_u", "real cameras: conservative 0.5 px"},
      {"stereo.range_bearing", "sigma_pan", "the tracker's estimated pan angle: servo error 0.005 rad"},
      {"stereo.range_bearing", "max_range", "pinned = node default 40, as graphs/station.yaml"}}},

    // field_test.yaml's own comment: its VO chain is "graphs/vo_klt_icr.yaml's chain".
    {"vo_klt_icr.yaml",
     {{"stereo.tag_detect", "VO only"},
      {"stereo.match", "VO only"},
      {"stereo.range_bearing", "VO only"},
      {"fusion.ekf", "VO only"}},
     {{"undistort", "calibration", "dataset var default: small_default recording, not field_test"},
      {"vo.ground_projection", "calibration", "dataset var default: small_default, not field_test"},
      // The VO graphs read the whole mounting from dataset.yaml (issue 15); field_test.yaml
      // leaves these three at the node's defaults, which are the values read without a dataset.
      {"vo.ground_projection", "lateral", "from dataset.yaml cameras.down (default 0 = node's)"},
      {"vo.ground_projection", "tilt", "from dataset.yaml cameras.down (default pi/2 = node's)"},
      {"vo.ground_projection", "yaw", "from dataset.yaml cameras.down (default 0 = node's)"}}},
};

// Graphs that hold chain node types but are not copies of field_test.yaml's chain: the VO method
// comparisons, which descend from graphs/vo_klt_icr.yaml. A new graph with a chain node type must
// be added to kCopies or here (GraphsWithChainNodesAreListed).
const std::map<std::string, std::string> kNotCopies = {
    {"vo_klt_homography.yaml", "VO method variant (vo.homography) of vo_klt_icr.yaml"},
    {"vo_klt_rigid.yaml", "VO method variant (vo.rigid_motion) of vo_klt_icr.yaml"},
    {"vo_phase_correlation.yaml", "VO method variant (phase correlation, tiles) of vo_klt_icr.yaml"},
    {"vo_phase_correlation_arc.yaml", "VO method variant (phase correlation, arc model) of vo_klt_icr.yaml"},
    {"vo_klt_homography.yaml", "VO method variant (vo.homography) of vo_klt_icr.yaml"},
    {"vo_two_camera.yaml", "two-camera VO (down + front), its own per-camera tuning"},
    {"vo_opencv_baseline.yaml", "the plain OpenCV VO baseline (docs/vo.md), not the thesis chain"},
    {"vo_klt_homography.yaml", "VO method variant (homography) of vo_klt_icr.yaml"},
    {"thesis_method_field_test.yaml",
     "the thesis's own method, none of Furrow's improvements (issue 16 replication)"},
    {"thesis_method_vo_two_camera.yaml",
     "the thesis's own two-camera VO, none of Furrow's improvements (issue 16 replication)"},
    {"thesis_rig_field_test.yaml",
     "field_test.yaml with stereo.rectify in front of the station for raw (unrectified) pairs"},
};
// clang-format on

fs::path graphs_dir() {
  if (const char* env = std::getenv("FURROW_GRAPHS_DIR")) return env;
  return furrow::test::source_dir() / "graphs";
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool same_scalar(const std::string& a, const std::string& b) {
  if (a == b) return true;
  // Numbers by value: "0.60" and "0.6" are the same parameter value.
  auto number = [](const std::string& s, double& v) {
    if (s.empty()) return false;
    char* end = nullptr;
    v = std::strtod(s.c_str(), &end);
    return end == s.c_str() + s.size() && std::isfinite(v);
  };
  double x = 0, y = 0;
  return number(a, x) && number(b, y) && x == y;
}

bool same_setting(const ParamSetting* a, const ParamSetting* b) {
  if (!a || !b) return a == b;
  if (a->is_list != b->is_list) return false;
  if (!a->is_list) return same_scalar(a->raw, b->raw);
  if (a->items.size() != b->items.size()) return false;
  for (std::size_t i = 0; i < a->items.size(); ++i) {
    if (!same_scalar(a->items[i], b->items[i])) return false;
  }
  return true;
}

std::string show(const ParamSetting* s) {
  if (!s) return "<not set>";
  if (!s->is_list) return "'" + s->raw + "'";
  std::string out = "[";
  for (std::size_t i = 0; i < s->items.size(); ++i) out += (i ? ", " : "") + s->items[i];
  return out + "]";
}

std::vector<const NodeSpec*> nodes_of_type(const GraphSpec& g, const std::string& type) {
  std::vector<const NodeSpec*> out;
  for (const auto& n : g.nodes) {
    if (n.type == type) out.push_back(&n);
  }
  return out;
}

// Every problem of `copy` (shown as `copy_name`) against the reference `ref`, as one message each;
// empty when the copy is in step.
std::vector<std::string> compare_chain(const GraphSpec& ref, const std::string& ref_name,
                                       const GraphSpec& copy, const std::string& copy_name,
                                       const Copy& rules) {
  std::vector<std::string> problems;
  std::map<std::string, std::string> absent;
  for (const auto& a : rules.absent) absent[a.type] = a.reason;
  std::map<std::pair<std::string, std::string>, bool> allowed;  // -> actually differs
  for (const auto& d : rules.differs) allowed[{d.type, d.param}] = false;

  for (const auto& type : kChainTypes) {
    const auto refs = nodes_of_type(ref, type);
    if (refs.size() != 1) {
      problems.push_back(ref_name + ": expected exactly one node of type " + type + ", found " +
                         std::to_string(refs.size()));
      continue;
    }
    const NodeSpec& r = *refs[0];
    auto candidates = nodes_of_type(copy, type);
    const bool listed_absent = absent.count(type) > 0;
    if (candidates.empty()) {
      if (!listed_absent) {
        problems.push_back(copy_name + ": no node of type " + type + " (" + ref_name +
                           " has '" + r.id + "'); add it, or list the type as absent with a reason");
      }
      continue;
    }
    if (listed_absent) {
      problems.push_back(copy_name + ": node type " + type + " is listed as absent (" +
                         absent[type] + ") but the graph has it: remove the entry");
      continue;
    }
    const NodeSpec* c = candidates[0];
    if (candidates.size() > 1) {  // several: the one with the reference's id
      c = nullptr;
      for (const NodeSpec* n : candidates) {
        if (n->id == r.id) c = n;
      }
      if (!c) {
        problems.push_back(copy_name + ": several nodes of type " + type + ", none with id '" +
                           r.id + "' as in " + ref_name);
        continue;
      }
    }
    std::set<std::string> keys;
    for (const auto& [k, v] : r.params) keys.insert(k);
    for (const auto& [k, v] : c->params) keys.insert(k);
    for (const auto& k : keys) {
      const auto ri = r.params.find(k);
      const auto ci = c->params.find(k);
      const ParamSetting* rv = ri == r.params.end() ? nullptr : &ri->second;
      const ParamSetting* cv = ci == c->params.end() ? nullptr : &ci->second;
      if (same_setting(rv, cv)) continue;
      const auto a = allowed.find({type, k});
      if (a != allowed.end()) {
        a->second = true;
        continue;
      }
      const std::string where = cv ? " (line " + std::to_string(cv->where.line) + ")" : "";
      problems.push_back(copy_name + ": node '" + c->id + "' (" + type + ") parameter '" + k +
                         "'" + where + " is " + show(cv) + ", but " + ref_name + " node '" + r.id +
                         "' has " + show(rv) +
                         "; keep them equal or allow-list the difference with its reason");
    }
  }
  for (const auto& [key, differs] : allowed) {
    if (!differs && !absent.count(key.first)) {
      problems.push_back(copy_name + ": allow-listed difference " + key.first + " '" + key.second +
                         "' no longer differs from " + ref_name + ": remove the entry");
    }
  }
  return problems;
}

std::string join(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& l : lines) out += "  " + l + "\n";
  return out;
}

const Copy& rules_for(const std::string& file) {
  for (const auto& c : kCopies) {
    if (c.file == file) return c;
  }
  throw std::runtime_error("no rules for " + file);
}

class ChainCopyTest : public ::testing::TestWithParam<Copy> {};

TEST_P(ChainCopyTest, SameParametersAsFieldTest) {
  const Copy& rules = GetParam();
  const std::string ref_name = std::string("graphs/") + kReference;
  const std::string copy_name = "graphs/" + rules.file;
  GraphSpec ref, copy;
  try {
    ref = furrow::parse_graph_file(graphs_dir() / kReference);
    copy = furrow::parse_graph_file(graphs_dir() / rules.file);
  } catch (const std::exception& e) {
    FAIL() << e.what();
  }
  for (const auto& p : compare_chain(ref, ref_name, copy, copy_name, rules)) ADD_FAILURE() << p;
}

INSTANTIATE_TEST_SUITE_P(Graphs, ChainCopyTest, ::testing::ValuesIn(kCopies),
                         [](const ::testing::TestParamInfo<Copy>& info) {
                           std::string name = fs::path(info.param.file).stem().string();
                           for (char& ch : name) {
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           }
                           return name;
                         });

// Every graph in graphs/ with a node of a chain type is either compared or says why not.
TEST(ChainCopies, GraphsWithChainNodesAreListed) {
  const std::set<std::string> chain(kChainTypes.begin(), kChainTypes.end());
  std::set<std::string> listed = {kReference};
  for (const auto& c : kCopies) listed.insert(c.file);
  for (const auto& [f, why] : kNotCopies) listed.insert(f);
  std::set<std::string> seen;
  for (const auto& entry : fs::directory_iterator(graphs_dir())) {
    if (entry.path().extension() != ".yaml") continue;
    const std::string file = entry.path().filename().string();
    seen.insert(file);
    GraphSpec g;
    try {
      g = furrow::parse_graph_file(entry.path());
    } catch (const std::exception& e) {
      ADD_FAILURE() << e.what();
      continue;
    }
    std::string types;
    for (const auto& n : g.nodes) {
      if (chain.count(n.type)) types += " " + n.type;
    }
    if (!types.empty() && !listed.count(file)) {
      ADD_FAILURE() << "graphs/" << file << " has chain node types (" << types
                    << " ) but is in neither kCopies nor kNotCopies of " << __FILE__;
    }
  }
  for (const auto& f : listed) {
    EXPECT_TRUE(seen.count(f)) << "graphs/" << f << " is listed in " << __FILE__
                               << " but does not exist";
  }
}

// The checker itself: a tuned parameter in a copy is reported with the graph, node id and type,
// parameter and both values; a difference that disappears is reported as a stale entry.
// Always on the repository's graphs (not FURROW_GRAPHS_DIR's): it tests the checker, not the graphs.
TEST(ChainCopies, ReportsATunedParameter) {
  const fs::path dir = furrow::test::source_dir() / "graphs";
  const GraphSpec ref = furrow::parse_graph_file(dir / kReference);
  std::string text = read_text(dir / "field_test_no_gate.yaml");
  const std::string from = "max_features: 200";
  const auto at = text.find(from);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, from.size(), "max_features: 250");
  const GraphSpec tuned = furrow::parse_graph_string(text, "tuned.yaml");
  const auto problems = compare_chain(ref, "graphs/field_test.yaml", tuned, "tuned.yaml",
                                      rules_for("field_test_no_gate.yaml"));
  ASSERT_EQ(problems.size(), 1u) << join(problems);
  for (const char* part : {"tuned.yaml", "'flow'", "vo.klt", "'max_features'", "'250'", "'200'",
                           "graphs/field_test.yaml"}) {
    EXPECT_NE(problems[0].find(part), std::string::npos) << part << " not in: " << problems[0];
  }

  // The reference against itself with the no-gate rules: both allow-list entries are stale.
  const auto stale = compare_chain(ref, "graphs/field_test.yaml", ref, "graphs/field_test.yaml",
                                   rules_for("field_test_no_gate.yaml"));
  ASSERT_EQ(stale.size(), 2u) << join(stale);
  EXPECT_NE(stale[0].find("no longer differs"), std::string::npos) << stale[0];
}

}  // namespace
