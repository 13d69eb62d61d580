// SPDX-License-Identifier: Apache-2.0
#include "scenario.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "furrow/graph.hpp"
#include "io/dataset.hpp"
#include "sim/render/stereo_station.hpp"
#include "sim/render/terrain.hpp"

namespace fs = std::filesystem;

namespace furrow::sim {

// ------------------------------------------------------------------------------------------------
// Parsing

namespace {

class Checker {
 public:
  explicit Checker(std::string file) : file_(std::move(file)) {}

  std::string at(const YAML::Node& n) const {
    const YAML::Mark m = n.Mark();
    if (m.line < 0) return file_;
    return file_ + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1);
  }
  void error(const YAML::Node& n, const std::string& msg) { errors.push_back(at(n) + ": " + msg); }
  void error_at(const YAML::Mark& m, const std::string& msg) {
    errors.push_back(file_ + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1) +
                     ": " + msg);
  }

  // True if `n` is a map; reports every key not in `allowed`.
  bool keys(const YAML::Node& n, const std::string& what, const std::vector<std::string>& allowed) {
    if (!n.IsMap()) {
      error(n, what + " must be a map");
      return false;
    }
    for (auto it = n.begin(); it != n.end(); ++it) {
      const std::string k = it->first.Scalar();
      if (std::find(allowed.begin(), allowed.end(), k) == allowed.end()) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        error_at(it->first.Mark(),
                 "unknown key '" + k + "' in " + what + " (expected: " + list + ")");
      }
    }
    return true;
  }

  double number(const YAML::Node& map, const char* key, double def, double lo, double hi,
                bool lo_open = false) {
    const YAML::Node n = map[key];
    if (!n) return def;
    double v = def;
    try {
      v = n.as<double>();
    } catch (const std::exception&) {
      error(n, std::string("'") + key + "' must be a number, got '" + n.Scalar() + "'");
      return def;
    }
    // Every "*_s" value becomes int64 nanoseconds (from_seconds): beyond kMaxStampSeconds it
    // cannot, whatever range the caller allows.
    const std::string k = key;
    if (k.size() > 2 && k.compare(k.size() - 2, 2, "_s") == 0 && std::isfinite(v) &&
        std::abs(v) > furrow::kMaxStampSeconds) {
      std::ostringstream os;
      os << "'" << key << "' = " << n.Scalar() << " s does not fit a time stamp (int64 ns; at most "
         << furrow::kMaxStampSeconds << " s)";
      error(n, os.str());
      return def;
    }
    if (!std::isfinite(v) || v < lo || v > hi || (lo_open && v == lo)) {
      std::ostringstream os;
      os << "'" << key << "' = " << n.Scalar() << " is out of range " << (lo_open ? "(" : "[") << lo
         << ", " << hi << "]";
      error(n, os.str());
      return def;
    }
    return v;
  }
  int integer(const YAML::Node& map, const char* key, int def, int lo, int hi) {
    const YAML::Node n = map[key];
    if (!n) return def;
    int v = def;
    try {
      v = n.as<int>();
    } catch (const std::exception&) {
      error(n, std::string("'") + key + "' must be an integer, got '" + n.Scalar() + "'");
      return def;
    }
    if (v < lo || v > hi) {
      error(n, std::string("'") + key + "' = " + n.Scalar() + " is out of range [" +
                   std::to_string(lo) + ", " + std::to_string(hi) + "]");
      return def;
    }
    return v;
  }
  std::string string(const YAML::Node& map, const char* key, const std::string& def) {
    const YAML::Node n = map[key];
    if (!n) return def;
    if (!n.IsScalar()) {
      error(n, std::string("'") + key + "' must be a string");
      return def;
    }
    return n.Scalar();
  }
  bool boolean(const YAML::Node& map, const char* key, bool def) {
    const YAML::Node n = map[key];
    if (!n) return def;
    try {
      return n.as<bool>();
    } catch (const std::exception&) {
      error(n, std::string("'") + key + "' must be true or false, got '" + n.Scalar() + "'");
      return def;
    }
  }

  std::vector<std::string> errors;

 private:
  std::string file_;
};

void parse_camera(Checker& c, const YAML::Node& n, const std::string& what, CameraSpec& cam,
                  const std::string& default_preset) {
  cam.enabled = true;
  cam.preset = default_preset;
  if (n.IsScalar()) {
    // `down: true` / `down: false`: the preset at its defaults.
    try {
      cam.enabled = n.as<bool>();
    } catch (const std::exception&) {
      c.error(n, what + " must be a map or true/false");
    }
    return;
  }
  if (!c.keys(n, what, {"enabled", "preset", "rate_hz", "width", "height"})) return;
  cam.enabled = c.boolean(n, "enabled", true);
  cam.preset = c.string(n, "preset", default_preset);
  if (cam.preset != "tractor" && cam.preset != "rover" && cam.preset != "forward") {
    c.error(n["preset"],
            "unknown preset '" + cam.preset + "' (expected tractor, rover or forward)");
  }
  cam.rate_hz = c.number(n, "rate_hz", cam.rate_hz, 0.0, 1000.0, true);
  cam.width = c.integer(n, "width", 0, 16, 4096);
  cam.height = c.integer(n, "height", 0, 16, 4096);
}

void parse_segments(Checker& c, const YAML::Node& segs, Manoeuvre& m,
                    const PowerTillerParams& params) {
  if (!segs.IsSequence() || segs.size() == 0) {
    c.error(segs, "'segments' must be a non-empty list");
    return;
  }
  ActuatorCommand cmd = initial_command();
  for (const auto& s : segs) {
    if (!c.keys(s, "segment",
                {"duration", "gear", "throttle", "main_clutch", "left_clutch", "right_clutch",
                 "brake", "note"})) {
      continue;
    }
    if (!s["duration"]) {
      c.error(s, "segment has no 'duration'");
      continue;
    }
    const double d = c.number(s, "duration", 1.0, 0.0, 1e5, true);
    cmd.gear = c.integer(s, "gear", cmd.gear, -10, 10);
    if (s["gear"] && !params.is_valid_gear(cmd.gear))
      c.error(s["gear"], "gear " + std::to_string(cmd.gear) + " does not exist");
    cmd.throttle = c.number(s, "throttle", cmd.throttle, 0, 1);
    cmd.main_clutch = c.number(s, "main_clutch", cmd.main_clutch, 0, 1);
    cmd.left_clutch = c.number(s, "left_clutch", cmd.left_clutch, 0, 1);
    cmd.right_clutch = c.number(s, "right_clutch", cmd.right_clutch, 0, 1);
    cmd.brake = c.number(s, "brake", cmd.brake, 0, 1);
    if (d > 0) m.then(d, cmd, c.string(s, "note", ""));
  }
}

std::vector<Eigen::Vector2d> rotate_path(const std::vector<Eigen::Vector2d>& local,
                                         const PlanarPose& start) {
  const double c = std::cos(start.theta), s = std::sin(start.theta);
  std::vector<Eigen::Vector2d> out;
  for (const auto& p : local)
    out.emplace_back(start.x + c * p.x() - s * p.y(), start.y + s * p.x() + c * p.y());
  return out;
}

// One source of the error budget: `name: true|false`, or a map of its magnitudes (which switches
// it on unless `enabled: false`).
struct Field {
  const char* key;
  double* value;
  double lo, hi;
};
void parse_source(Checker& c, const YAML::Node& rl, const char* name, bool& on,
                  std::vector<Field> fields, std::string* text = nullptr,
                  const char* text_key = nullptr) {
  const YAML::Node n = rl[name];
  if (!n) return;
  if (n.IsScalar()) {
    try {
      on = n.as<bool>();
    } catch (const std::exception&) {
      c.error(n, std::string("'") + name + "' must be true, false or a map of its magnitudes");
    }
    return;
  }
  std::vector<std::string> keys = {"enabled"};
  for (const Field& f : fields) keys.push_back(f.key);
  if (text_key) keys.push_back(text_key);
  if (!c.keys(n, std::string("realism.") + name, keys)) return;
  on = c.boolean(n, "enabled", true);
  for (const Field& f : fields) *f.value = c.number(n, f.key, *f.value, f.lo, f.hi);
  if (text_key && text) *text = c.string(n, text_key, *text);
}

void parse_error_budget(Checker& c, const YAML::Node& rl, ErrorBudget& b) {
  StereoCalibrationSource& sc = b.stereo_calibration;
  parse_source(c, rl, "stereo_calibration", sc.on,
               {{"focal_spread", &sc.focal_spread, 0, 0.2},
                {"principal_point_std_px", &sc.principal_point_std_px, 0, 100},
                {"k1", &sc.k1, -1, 1},
                {"k2", &sc.k2, -1, 1},
                {"k1_spread", &sc.k1_spread, 0, 0.5},
                {"rotation_std_rad", &sc.rotation_std_rad, 0, 0.1},
                {"baseline_std_m", &sc.baseline_std_m, 0, 0.05},
                {"alignment_std_px", &sc.alignment_std_px, 0, 50},
                {"calib_focal_std", &sc.calib_focal_std, 0, 0.1},
                {"calib_row_std_rad", &sc.calib_row_std_rad, 0, 0.05},
                {"calib_disparity_std_rad", &sc.calib_disparity_std_rad, 0, 0.05},
                {"calib_baseline_std", &sc.calib_baseline_std, 0, 0.1},
                {"curve_min_m", &sc.curve_min_m, 0.5, 100},
                {"curve_max_m", &sc.curve_max_m, 0.5, 100},
                {"curve_step_m", &sc.curve_step_m, 0.05, 50},
                {"tape_std_m", &sc.tape_std_m, 0, 1}},
               &sc.curve_model, "curve_model");
  if (sc.curve_model != "poly2" && sc.curve_model != "inverse")
    c.error(rl["stereo_calibration"], "curve_model must be poly2 or inverse");
  if (sc.curve_max_m < sc.curve_min_m + 2 * sc.curve_step_m)
    c.error(rl["stereo_calibration"], "the range calibration needs at least 3 ranges");
  StereoSyncSource& sy = b.stereo_sync;
  parse_source(c, rl, "stereo_sync", sy.on,
               {{"camera_fps", &sy.camera_fps, 1, 240},
                {"clock_ppm_std", &sy.clock_ppm_std, 0, 1e4},
                {"transfer_s", &sy.transfer_s, 0, 1}});
  {
    bool on = b.rolling_shutter_readout_s > 0;
    double readout = on ? b.rolling_shutter_readout_s : 0.030;
    parse_source(c, rl, "rolling_shutter", on, {{"readout_s", &readout, 0, 0.2}});
    b.rolling_shutter_readout_s = on ? readout : 0.0;
  }
  AutoExposureSource& ae = b.auto_exposure;
  parse_source(c, rl, "auto_exposure", ae.on,
               {{"time_constant_s", &ae.time_constant_s, 0.01, 60},
                {"awb_std", &ae.awb_std, 0, 0.5},
                {"awb_time_s", &ae.awb_time_s, 0.1, 1e3}});
  BallOcclusionSource& bo = b.ball_occlusion;
  parse_source(c, rl, "ball_occlusion", bo.on,
               {{"behind_m", &bo.behind_m, 0, 10},
                {"radius_m", &bo.radius_m, 0.01, 2},
                {"height_m", &bo.height_m, 0.1, 3}});
  parse_source(c, rl, "ball_highlight", b.ball_highlight, {});
  ServoSource& sv = b.servo;
  parse_source(c, rl, "servo", sv.on,
               {{"max_rate_rad_s", &sv.max_rate_rad_s, 0.01, 100},
                {"deadband_rad", &sv.deadband_rad, 0, 0.5},
                {"backlash_rad", &sv.backlash_rad, 0, 0.5},
                {"readback_std_rad", &sv.readback_std_rad, 0, 0.5},
                {"tracker_gain", &sv.tracker_gain, 0, 2},
                {"tracker_deadband_rad", &sv.tracker_deadband_rad, 0, 0.5},
                {"processing_s", &sv.processing_s, 0, 5}});
  parse_source(c, rl, "rig_level", b.rig_level.on,
               {{"tilt_std_rad", &b.rig_level.tilt_std_rad, 0, 0.2}});
  ClockSource& ck = b.clock;
  parse_source(c, rl, "clock", ck.on,
               {{"offset_std_s", &ck.offset_std_s, 0, 10},
                {"drift_ppm_std", &ck.drift_ppm_std, 0, 1e5},
                {"resolution_s", &ck.resolution_s, 0, 1}});
  TerrainSource& te = b.terrain;
  parse_source(c, rl, "terrain", te.on,
               {{"ridge_amplitude_m", &te.ridge_amplitude_m, 0, 0.2},
                {"ridge_spacing_m", &te.ridge_spacing_m, 0.05, 10},
                {"clod_rms_m", &te.clod_rms_m, 0, 0.2},
                {"clod_size_m", &te.clod_size_m, 0.01, 1}});
  SinkageSource& sk = b.sinkage;
  parse_source(c, rl, "sinkage", sk.on,
               {{"mean_m", &sk.mean_m, 0, 0.3}, {"std_m", &sk.std_m, 0, 0.2},
                {"patch_m", &sk.patch_m, 0.1, 100}});
  EngineVibrationSource& ev = b.engine_vibration;
  parse_source(c, rl, "engine_vibration", ev.on,
               {{"frequency_hz", &ev.frequency_hz, 1, 200},
                {"pitch_rad", &ev.pitch_rad, 0, 0.1},
                {"roll_rad", &ev.roll_rad, 0, 0.1},
                {"height_m", &ev.height_m, 0, 0.05}});
  DustSource& du = b.dust;
  double spots = du.spots;
  parse_source(c, rl, "dust", du.on,
               {{"spots", &spots, 0, 200}, {"opacity", &du.opacity, 0, 1},
                {"radius_px", &du.radius_px, 1, 500}});
  du.spots = static_cast<int>(spots);
  GrassMotionSource& gm = b.grass_motion;
  parse_source(c, rl, "grass_motion", gm.on,
               {{"sway_m", &gm.sway_m, 0, 0.1}, {"gust_hz", &gm.gust_hz, 0, 50},
                {"size_m", &gm.size_m, 0.005, 10}});
  parse_source(c, rl, "illumination", b.illumination.on, {});
  FrameTimingSource& ft = b.frame_timing;
  parse_source(c, rl, "frame_timing", ft.on,
               {{"drop_probability", &ft.drop_probability, 0, 0.9},
                {"jitter_std_s", &ft.jitter_std_s, 0, 0.1},
                {"latency_s", &ft.latency_s, 0, 1},
                {"resolution_s", &ft.resolution_s, 0, 0.1}});
  CameraCalibrationSource& cc = b.camera_calibration;
  parse_source(c, rl, "camera_calibration", cc.on,
               {{"k1", &cc.k1, -1, 1}, {"k2", &cc.k2, -1, 1},
                {"calib_focal_std", &cc.calib_focal_std, 0, 0.1},
                {"calib_k1_std", &cc.calib_k1_std, 0, 0.2},
                {"height_std_m", &cc.height_std_m, 0, 0.2},
                {"yaw_std_rad", &cc.yaw_std_rad, 0, 0.5},
                {"tilt_std_rad", &cc.tilt_std_rad, 0, 0.5}});
}

// Deep merge: maps key by key (recursively), anything else replaced by `over`.
YAML::Node merge_yaml(const YAML::Node& base, const YAML::Node& over) {
  if (!base.IsMap() || !over.IsMap()) return YAML::Clone(over);
  YAML::Node out = YAML::Clone(base);
  for (auto it = over.begin(); it != over.end(); ++it) {
    const std::string k = it->first.Scalar();
    out[k] = out[k] ? merge_yaml(out[k], it->second) : YAML::Clone(it->second);
  }
  return out;
}

// Loads `path` (following its own `base`) after checking it alone, so that an error in a base
// file is reported with that file's name and line.
bool load_base_scenario(const std::string& path, YAML::Node& out, std::vector<std::string>& errors) {
  std::ifstream f(path);
  if (!f) {
    errors.push_back(path + ": cannot read base scenario file");
    return false;
  }
  std::stringstream ss;
  ss << f.rdbuf();
  ScenarioLoad alone = parse_scenario(ss.str(), path, fs::path(path).parent_path().string());
  if (!alone.ok()) {
    errors.insert(errors.end(), alone.errors.begin(), alone.errors.end());
    return false;
  }
  try {
    out = YAML::Load(ss.str());
  } catch (const YAML::Exception&) {
    return false;  // reported by parse_scenario above
  }
  if (const YAML::Node b = out["base"]) {
    fs::path bp = b.Scalar();
    if (bp.is_relative()) bp = fs::path(path).parent_path() / bp;
    YAML::Node parent;
    if (!load_base_scenario(bp.string(), parent, errors)) return false;
    const bool own_name = static_cast<bool>(out["name"]);
    out = merge_yaml(parent, out);
    out.remove("base");
    if (!own_name) out.remove("name");
  }
  return true;
}

}  // namespace

ScenarioLoad parse_scenario(const std::string& text, const std::string& source,
                            const std::string& base_dir) {
  ScenarioLoad r;
  Checker c(source);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    r.errors.push_back(source + ":" + std::to_string(e.mark.line + 1) + ":" +
                       std::to_string(e.mark.column + 1) + ": YAML syntax error: " + e.msg);
    return r;
  }
  if (!root || !root.IsMap()) {
    r.errors.push_back(source + ": a scenario must be a YAML map");
    return r;
  }
  // A key given twice (`seed` twice) is an error, not a silent first-one-wins (shared check).
  for (const furrow::Diagnostic& d : furrow::duplicate_yaml_keys(text, source)) {
    c.errors.push_back(d.where.str() + ": " + d.message);
  }
  if (const YAML::Node b = root["base"]) {
    // `base: other.yaml`: that scenario, with this file's keys on top (maps merged key by key).
    if (!b.IsScalar()) {
      c.error(b, "'base' must be a scenario file name");
      r.errors = std::move(c.errors);
      return r;
    }
    fs::path bp = b.Scalar();
    if (bp.is_relative()) bp = fs::path(base_dir) / bp;
    // A chain of bases is followed at most 8 deep (this also stops a cycle).
    static thread_local int depth = 0;
    if (depth >= 8) {
      c.error(b, "'base' nested deeper than 8 files (a cycle?)");
      r.errors = std::move(c.errors);
      return r;
    }
    ++depth;
    YAML::Node base_root;
    const bool ok = load_base_scenario(bp.string(), base_root, r.errors);
    --depth;
    if (!ok) {
      // This file's line first (the base file's own errors follow), so every error list starts
      // with the scenario the user named.
      c.error(b, "base scenario '" + b.Scalar() + "' cannot be used (" + bp.string() + ")");
      r.errors.insert(r.errors.begin(), c.errors.begin(), c.errors.end());
      return r;
    }
    const bool own_name = static_cast<bool>(root["name"]);
    root = merge_yaml(base_root, root);
    root.remove("base");
    if (!own_name) root.remove("name");  // the default name is this file's, not the base's
  }
  Scenario sc;
  sc.file = source;
  c.keys(root, "scenario",
         {"name", "description", "seed", "duration_s", "vehicle", "sensors", "texture",
          "texel_size_m", "realism"});
  sc.name = c.string(root, "name", fs::path(source).stem().string());
  sc.seed = static_cast<std::uint64_t>(c.number(root, "seed", 1, 0, 9.0e15));
  sc.duration_s = c.number(root, "duration_s", 0.0, 0.0, 1e5);
  if (root["duration_s"] && sc.duration_s == 0.0)
    c.error(root["duration_s"], "'duration_s' must be > 0 (omit it for automatic)");
  const PowerTillerParams params;

  // --- vehicle ---
  std::optional<PlanarPose> start;
  if (const YAML::Node v = root["vehicle"]) {
    if (c.keys(v, "vehicle", {"start", "manoeuvre", "controller"})) {
      if (const YAML::Node s = v["start"]) {
        if (c.keys(s, "vehicle.start", {"x", "y", "theta"})) {
          start = PlanarPose{c.number(s, "x", 0, -1e4, 1e4), c.number(s, "y", 0, -1e4, 1e4),
                             c.number(s, "theta", 0, -100, 100)};
        }
      }
      if (const YAML::Node k = v["controller"]) {
        ControllerSpec& cs = sc.controller;
        if (c.keys(k, "vehicle.controller",
                   {"gear", "throttle", "lookahead_m", "rate_hz", "deadband_deg", "sharp_turn_deg",
                    "stop_tolerance_m", "settle_s"})) {
          cs.gear =
              c.integer(k, "gear", cs.gear, 1, static_cast<int>(params.forward_gear_ratios.size()));
          cs.throttle = c.number(k, "throttle", cs.throttle, 0, 1);
          cs.lookahead_m = c.number(k, "lookahead_m", cs.lookahead_m, 0.1, 20);
          cs.rate_hz = c.number(k, "rate_hz", cs.rate_hz, 1, 1000);
          cs.deadband_deg = c.number(k, "deadband_deg", cs.deadband_deg, 0.1, 45);
          cs.sharp_turn_deg = c.number(k, "sharp_turn_deg", cs.sharp_turn_deg, 1, 180);
          cs.stop_tolerance_m = c.number(k, "stop_tolerance_m", cs.stop_tolerance_m, 0.01, 10);
          cs.settle_s = c.number(k, "settle_s", cs.settle_s, 0, 100);
        }
      }
      const YAML::Node m = v["manoeuvre"];
      if (!m) {
        c.error(v, "vehicle needs a 'manoeuvre' (segments, file, builtin or pattern)");
      } else if (c.keys(m, "vehicle.manoeuvre",
                        {"segments", "file", "builtin", "pattern", "length_m", "side_m", "laps",
                         "turn", "field_m", "margin_m", "pass_spacing_m"})) {
        int kinds = (m["segments"] ? 1 : 0) + (m["file"] ? 1 : 0) + (m["builtin"] ? 1 : 0) +
                    (m["pattern"] ? 1 : 0);
        if (kinds != 1)
          c.error(m, "give exactly one of 'segments', 'file', 'builtin' or 'pattern'");
        if (m["segments"]) {
          Manoeuvre man;
          man.name = sc.name;
          parse_segments(c, m["segments"], man, params);
          sc.manoeuvre = man;
        } else if (m["file"]) {
          fs::path p = c.string(m, "file", "");
          if (p.is_relative()) p = fs::path(base_dir) / p;
          ManoeuvreLoadResult lr = load_manoeuvre_file(p.string(), params);
          if (!lr.ok()) {
            c.error(m["file"], "manoeuvre file '" + p.string() + "' is invalid:");
            for (const auto& d : lr.errors) c.errors.push_back("  " + d.to_string());
          } else {
            sc.manoeuvre = *lr.manoeuvre;
          }
        } else if (m["builtin"]) {
          const std::string b = c.string(m, "builtin", "");
          if (b == "thesis_3_3_5_2") {
            sc.manoeuvre = thesis_validation_manoeuvre();
          } else {
            c.error(m["builtin"],
                    "unknown builtin manoeuvre '" + b + "' (expected thesis_3_3_5_2)");
          }
        } else if (m["pattern"]) {
          sc.pattern = c.string(m, "pattern", "");
          const PlanarPose s0 = start.value_or(PlanarPose{});
          if (sc.pattern == "straight") {
            const double len = c.number(m, "length_m", 10.0, 0.0, 1e4, true);
            sc.path = rotate_path({{0, 0}, {len, 0}}, s0);
          } else if (sc.pattern == "square_loop") {
            const double side = c.number(m, "side_m", 10.0, 0.0, 1e4, true);
            const int laps = c.integer(m, "laps", 1, 1, 100);
            const std::string turn = c.string(m, "turn", "left");
            if (turn != "left" && turn != "right")
              c.error(m["turn"], "'turn' must be left or right");
            const double sy = turn == "right" ? -side : side;
            std::vector<Eigen::Vector2d> local{{0, 0}};
            for (int l = 0; l < laps; ++l) {
              local.push_back({side, 0});
              local.push_back({side, sy});
              local.push_back({0, sy});
              local.push_back({0, 0});
            }
            sc.path = rotate_path(local, s0);
          } else if (sc.pattern == "tilling") {
            double fx = 10, fy = 10;
            if (const YAML::Node f = m["field_m"]) {
              if (!f.IsSequence() || f.size() != 2) {
                c.error(f, "'field_m' must be [size_x, size_y]");
              } else {
                try {
                  fx = f[0].as<double>();
                  fy = f[1].as<double>();
                } catch (const std::exception&) {
                  c.error(f, "'field_m' must hold two numbers");
                }
                // Bounded like length_m and side_m: a huge field made the pass loop below run
                // (and allocate) for ever (found by fuzz_scenario).
                if (!(fx > 0 && fx <= 1e4) || !(fy > 0 && fy <= 1e4)) {
                  c.error(f, "'field_m' sizes must be > 0 and <= 10000 m");
                  fx = fy = 10;
                }
              }
            }
            const double margin = c.number(m, "margin_m", 1.0, 0.0, 1e3);
            const double spacing = c.number(m, "pass_spacing_m", 1.0, 0.0, 1e3, true);
            if (2 * margin >= std::min(fx, fy))
              c.error(m, "'margin_m' leaves no room inside the field");
            const bool too_many = (fy - 2 * margin) / spacing > 10000;
            if (too_many) {
              c.error(m["pass_spacing_m"] ? m["pass_spacing_m"] : m,
                      "'pass_spacing_m' gives more than 10000 passes across the field");
            }
            // Passes along world x inside [0, fx] x [0, fy] (the field's corner is the world
            // origin, where the station stands), headland turns at both ends.
            std::vector<Eigen::Vector2d> path;
            bool forward = true;
            for (double y = margin; !too_many && y <= fy - margin + 1e-9; y += spacing) {
              const double xa = forward ? margin : fx - margin, xb = forward ? fx - margin : margin;
              path.push_back({xa, y});
              path.push_back({xb, y});
              forward = !forward;
            }
            sc.path = path;
            if (!start && path.size() >= 2) start = PlanarPose{path[0].x(), path[0].y(), 0.0};
          } else {
            c.error(m["pattern"], "unknown pattern '" + sc.pattern +
                                      "' (expected straight, square_loop or tilling)");
          }
          if (sc.pattern != "tilling" && (m["field_m"] || m["margin_m"] || m["pass_spacing_m"])) {
            c.error(m, "field_m, margin_m and pass_spacing_m only apply to pattern: tilling");
          }
        }
      }
    }
  } else {
    c.error(root, "scenario needs a 'vehicle' section");
  }
  sc.start = start.value_or(PlanarPose{});

  // --- sensors ---
  if (const YAML::Node s = root["sensors"]) {
    if (c.keys(s, "sensors", {"down", "front", "station", "groundtruth", "actuators"})) {
      if (s["down"]) parse_camera(c, s["down"], "sensors.down", sc.down, "tractor");
      if (s["front"]) parse_camera(c, s["front"], "sensors.front", sc.front, "forward");
      if (const YAML::Node st = s["station"]) {
        StationSpec& ss = sc.station;
        ss.enabled = true;
        if (c.keys(st, "sensors.station",
                   {"enabled", "rate_hz", "width", "height", "focal_px", "baseline_m",
                    "mount_height_m", "lag_s"})) {
          ss.enabled = c.boolean(st, "enabled", true);
          ss.rate_hz = c.number(st, "rate_hz", ss.rate_hz, 0, 100, true);
          ss.width = c.integer(st, "width", ss.width, 64, 4096);
          ss.height = c.integer(st, "height", ss.height, 48, 4096);
          ss.focal_px = c.number(st, "focal_px", ss.focal_px * ss.width / 640.0, 10, 1e5);
          ss.baseline_m = c.number(st, "baseline_m", ss.baseline_m, 0.01, 5);
          ss.mount_height_m = c.number(st, "mount_height_m", ss.mount_height_m, 0.1, 10);
          ss.lag_s = c.number(st, "lag_s", ss.lag_s, 0, 10);
        }
      }
      if (const YAML::Node g = s["groundtruth"]) {
        if (c.keys(g, "sensors.groundtruth", {"rate_hz"}))
          sc.groundtruth_rate_hz = c.number(g, "rate_hz", 0, 0, 1000, true);
      }
      if (const YAML::Node a = s["actuators"]) {
        if (c.keys(a, "sensors.actuators", {"rate_hz"}))
          sc.actuators_rate_hz = c.number(a, "rate_hz", 0, 0, 1000, true);
      }
    }
  } else {
    c.error(root, "scenario needs a 'sensors' section");
  }

  // --- ground and realism ---
  if (const YAML::Node t = root["texture"]) {
    const std::string tex = c.string(root, "texture", "procedural");
    if (tex == "procedural" || tex == "soil" || tex == "cut_grass") {
      sc.texture = tex;
    } else {
      fs::path p = tex;
      if (p.is_relative()) p = fs::path(base_dir) / p;
      std::error_code ec;
      if (!fs::is_regular_file(p, ec)) {
        c.error(t,
                "texture file '" + p.string() + "' does not exist (or use procedural / cut_grass)");
      }
      sc.texture = p.string();
    }
  }
  sc.texel_size_m = c.number(root, "texel_size_m", sc.texel_size_m, 1e-4, 0.1);
  if (const YAML::Node rl = root["realism"]) {
    RealismParams& r = sc.realism;
    std::vector<std::string> allowed = {
        "preset", "vibration", "exposure_time_s", "read_noise_dn", "gain_drift", "vignetting",
        "cloud_cover", "cloud_opacity", "shadow_strength", "ambient_fraction", "sun_azimuth_rad",
        "sun_elevation_rad", "white_level_dn"};
    for (const auto& n : ErrorBudget::source_names()) allowed.push_back(n);
    if (c.keys(rl, "realism", allowed)) {
      if (const YAML::Node pr = rl["preset"]) {
        const std::string preset = c.string(rl, "preset", "");
        if (preset == "thesis") {
          sc.errors = ErrorBudget::thesis();
          sc.preset = preset;
        } else if (preset != "clean") {
          c.error(pr, "unknown realism preset '" + preset + "' (expected thesis or clean)");
        }
      }
      sc.vibration = c.boolean(rl, "vibration", true);
      r.exposure_time_s = c.number(rl, "exposure_time_s", r.exposure_time_s, 0, 0.1);
      r.read_noise_dn = c.number(rl, "read_noise_dn", r.read_noise_dn, 0, 50);
      r.gain_drift = c.number(rl, "gain_drift", r.gain_drift, 0, 1);
      r.vignetting = c.number(rl, "vignetting", r.vignetting, 0, 1);
      r.cloud_cover = c.number(rl, "cloud_cover", r.cloud_cover, 0, 1);
      r.cloud_opacity = c.number(rl, "cloud_opacity", r.cloud_opacity, 0, 1);
      r.shadow_strength = c.number(rl, "shadow_strength", r.shadow_strength, 0, 1);
      r.ambient_fraction = c.number(rl, "ambient_fraction", r.ambient_fraction, 0, 1);
      r.sun_azimuth_rad = c.number(rl, "sun_azimuth_rad", r.sun_azimuth_rad, -10, 10);
      r.sun_elevation_rad = c.number(rl, "sun_elevation_rad", r.sun_elevation_rad, 0.01, 1.5707);
      r.white_level_dn = c.number(rl, "white_level_dn", r.white_level_dn, 1, 10000);
      parse_error_budget(c, rl, sc.errors);
    }
  }
  if (c.errors.empty() && !sc.down.enabled && !sc.front.enabled && !sc.station.enabled) {
    c.error(root["sensors"], "no sensor enabled (down, front or station)");
  }
  if (c.errors.empty() && !sc.manoeuvre && sc.path.empty())
    c.error(root, "the vehicle has nothing to do");
  r.errors = std::move(c.errors);
  if (r.errors.empty()) r.scenario = std::move(sc);
  return r;
}

ScenarioLoad load_scenario(const std::string& path) {
  std::ifstream f(path);
  if (!f) {
    ScenarioLoad r;
    r.errors.push_back(path + ": cannot read scenario file");
    return r;
  }
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_scenario(ss.str(), path, fs::path(path).parent_path().string());
}

// ------------------------------------------------------------------------------------------------
// Path follower

PathFollower::PathFollower(std::vector<Eigen::Vector2d> path, ControllerSpec spec)
    : path_(std::move(path)), spec_(spec) {
  cum_.assign(path_.size(), 0.0);
  for (std::size_t i = 1; i < path_.size(); ++i)
    cum_[i] = cum_[i - 1] + (path_[i] - path_[i - 1]).norm();
  total_ = cum_.empty() ? 0.0 : cum_.back();
}

double PathFollower::progress() const { return done_ ? 1.0 : total_ > 0 ? s_ / total_ : 1.0; }

ActuatorCommand PathFollower::update(const PlanarPose& pose) {
  ActuatorCommand stop;
  stop.main_clutch = 0;
  stop.left_clutch = 0;
  stop.right_clutch = 0;
  stop.brake = 1;
  stop.throttle = 0;
  stop.gear = spec_.gear;
  if (done_ || path_.size() < 2) {
    done_ = true;
    return stop;
  }
  const Eigen::Vector2d p(pose.x, pose.y);
  // Advance along the path: move to the next segment once past the end of this one.
  double t = 0;
  for (;;) {
    const Eigen::Vector2d a = path_[seg_], b = path_[seg_ + 1];
    const double len = (b - a).norm();
    t = len > 0 ? (p - a).dot(b - a) / (len * len) : 1.0;
    if (seg_ + 2 < path_.size()) {
      // Past the end, or already closer to the next segment (a corner cut short by the
      // look-ahead never reaches t = 1 on this one).
      const Eigen::Vector2d c = path_[seg_ + 2];
      const double len2 = (c - b).squaredNorm();
      const double t2 = len2 > 0 ? std::clamp((p - b).dot(c - b) / len2, 0.0, 1.0) : 0.0;
      const double d_this = (p - (a + std::clamp(t, 0.0, 1.0) * (b - a))).norm();
      const double d_next = (p - (b + t2 * (c - b))).norm();
      if (t >= 1.0 || d_next < d_this) {
        ++seg_;
        continue;
      }
    }
    s_ = cum_[seg_] + std::clamp(t, 0.0, 1.0) * len;
    break;
  }
  if (seg_ + 2 == path_.size() && (total_ - s_ <= spec_.stop_tolerance_m || t >= 1.0)) {
    done_ = true;
    return stop;
  }
  // Look-ahead point on the path.
  const double target_s = std::min(s_ + spec_.lookahead_m, total_);
  std::size_t j = seg_;
  while (j + 2 < path_.size() && cum_[j + 1] < target_s) ++j;
  const double seg_len = cum_[j + 1] - cum_[j];
  const double w = seg_len > 0 ? std::clamp((target_s - cum_[j]) / seg_len, 0.0, 1.0) : 1.0;
  const Eigen::Vector2d target = path_[j] + w * (path_[j + 1] - path_[j]);
  const double err = wrap_angle(std::atan2(target.y() - p.y(), target.x() - p.x()) - pose.theta);
  const double dead = spec_.deadband_deg * M_PI / 180.0;
  const double sharp = spec_.sharp_turn_deg * M_PI / 180.0;
  if (turning_ == 0 && std::abs(err) > dead) turning_ = err > 0 ? 1 : -1;
  if (turning_ != 0 && (err * turning_ < 0.5 * dead)) turning_ = 0;

  ActuatorCommand cmd;
  cmd.gear = spec_.gear;
  cmd.throttle = spec_.throttle;
  cmd.main_clutch = 1;
  cmd.left_clutch = 1;
  cmd.right_clutch = 1;
  cmd.brake = 0;
  if (turning_ != 0) {
    // Thesis 3.1: for a right turn release the right clutch (left wheel drives); 3.2: the brake
    // on the released wheel sharpens the turn.
    if (turning_ < 0) {
      cmd.right_clutch = 0;
    } else {
      cmd.left_clutch = 0;
    }
    if (std::abs(err) > sharp) cmd.brake = 1;
  }
  return cmd;
}

}  // namespace furrow::sim
