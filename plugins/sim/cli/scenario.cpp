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
  ActuatorCommand cmd;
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
    if (c.keys(rl, "realism",
               {"vibration", "exposure_time_s", "read_noise_dn", "gain_drift", "vignetting",
                "cloud_cover", "cloud_opacity", "shadow_strength", "ambient_fraction",
                "sun_azimuth_rad", "sun_elevation_rad", "white_level_dn"})) {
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

// ------------------------------------------------------------------------------------------------
// Generator

namespace {

io::CameraCalibration calibration_of(const CameraModel& c) {
  io::CameraCalibration k;
  k.width = c.width();
  k.height = c.height();
  const Eigen::Matrix3d m = c.camera_matrix();
  for (int r = 0; r < 3; ++r)
    for (int q = 0; q < 3; ++q) k.camera_matrix(r, q) = m(r, q);
  const Distortion& d = c.distortion();
  k.distortion = {d.k1, d.k2, d.p1, d.p2, d.k3};
  return k;
}

io::CameraMounting mounting_of(const Eigen::Isometry3d& body_T_camera) {
  io::CameraMounting m;
  const Eigen::Vector3d t = body_T_camera.translation();
  const Eigen::Vector3d axis = body_T_camera.linear().col(2);
  m.x = t.x();
  m.y = t.y();
  m.z = t.z();
  m.pitch_down_rad = std::asin(std::clamp(-axis.z(), -1.0, 1.0));
  const double horiz = std::hypot(axis.x(), axis.y());
  m.yaw_rad = horiz > 1e-9 ? std::atan2(axis.y(), axis.x()) : 0.0;
  return m;
}

// Independent seeds for each random source, from the scenario seed.
std::uint64_t sub_seed(std::uint64_t seed, std::uint64_t stream) {
  return detail::hash64(seed, stream, 0x5eed);
}

struct StreamClock {
  double rate_hz = 0;
  std::int64_t k = 0;
  std::int64_t next() const { return from_seconds(static_cast<double>(k) / rate_hz); }
};

class Progress {
 public:
  Progress(std::ostream& os, bool on) : os_(os), on_(on) {}
  void update(double fraction, double t_s) {
    if (!on_) return;
    const int pct = static_cast<int>(std::clamp(fraction, 0.0, 1.0) * 100.0);
    if (pct == last_) return;
    last_ = pct;
    const int bar = pct * 30 / 100;
    os_ << "\r[" << std::string(bar, '#') << std::string(30 - bar, '.') << "] " << pct
        << "%  t = " << static_cast<int>(t_s * 10) / 10.0 << " s   " << std::flush;
  }
  void finish() {
    if (on_ && last_ >= 0) os_ << "\n";
  }

 private:
  std::ostream& os_;
  bool on_;
  int last_ = -1;
};

}  // namespace

Status generate_dataset(const Scenario& sc, const std::string& out_dir,
                        const GenerateOptions& options, std::ostream& progress_os,
                        GenerateResult* result) {
  const PowerTillerParams params;
  PowerTillerModel model(params);
  model.reset(state_at_axle_pose(params, sc.start));

  // Sensors.
  std::string err;
  std::shared_ptr<const GroundTexture> texture;
  if (sc.down.enabled || sc.front.enabled) {
    texture = make_texture(sc.texture, sub_seed(sc.seed, 1), sc.texel_size_m, &err);
    if (!texture) return Status::error("texture: " + err);
  }
  std::unique_ptr<GroundCameraRenderer> down, front;
  CameraSetup down_setup, front_setup;
  if (sc.down.enabled) {
    if (!make_camera_setup(sc.down.preset, sc.down.width, sc.down.height, down_setup, &err))
      return Status::error(err);
    down = std::make_unique<GroundCameraRenderer>(down_setup, texture, sc.realism,
                                                  sub_seed(sc.seed, 2));
  }
  if (sc.front.enabled) {
    if (!make_camera_setup(sc.front.preset, sc.front.width, sc.front.height, front_setup, &err))
      return Status::error(err);
    front = std::make_unique<GroundCameraRenderer>(front_setup, texture, sc.realism,
                                                   sub_seed(sc.seed, 3));
  }
  std::optional<VibrationGenerator> vibration;
  if (sc.vibration) vibration.emplace(VibrationParams{}, sub_seed(sc.seed, 4));
  std::optional<StereoStation> station;
  LaggedPanTracker tracker(sc.station.lag_s);
  if (sc.station.enabled) {
    StationParams sp;
    sp.width = sc.station.width;
    sp.height = sc.station.height;
    sp.focal_px = sc.station.focal_px;
    sp.baseline_m = sc.station.baseline_m;
    sp.mount_height_m = sc.station.mount_height_m;
    sp.seed = sub_seed(sc.seed, 5);
    station.emplace(sp);
  }

  // Clocks.
  double gt_rate = sc.groundtruth_rate_hz;
  if (gt_rate <= 0) {
    gt_rate = std::max(sc.down.enabled ? sc.down.rate_hz : 0.0,
                       sc.front.enabled ? sc.front.rate_hz : 0.0);
    if (gt_rate <= 0) gt_rate = 30.0;
  }
  StreamClock gt_clock{gt_rate},
      act_clock{sc.actuators_rate_hz > 0 ? sc.actuators_rate_hz : gt_rate};
  StreamClock down_clock{sc.down.rate_hz}, front_clock{sc.front.rate_hz},
      station_clock{sc.station.rate_hz};
  std::optional<PathFollower> follower;
  StreamClock control_clock{sc.controller.rate_hz};
  if (!sc.path.empty()) follower.emplace(sc.path, sc.controller);

  std::int64_t end_ns = sc.duration_s > 0 ? from_seconds(sc.duration_s) : 0;
  std::int64_t limit_ns = end_ns;
  if (end_ns == 0 && sc.manoeuvre) end_ns = limit_ns = sc.manoeuvre->end_ns;
  if (end_ns == 0 && follower) {
    // Ends `settle_s` after the stop; the limit catches a vehicle that never gets there.
    limit_ns = from_seconds(follower->length() / 0.3 + 60.0);
  }

  io::DatasetWriter writer;
  Status st = writer.open(out_dir, options.force);
  if (!st) return st;
  auto fail = [&](const Status& s) {
    writer.abort();
    return s;
  };
  if (sc.down.enabled) st = writer.write_calibration("down", calibration_of(down_setup.camera));
  if (st && sc.front.enabled)
    st = writer.write_calibration("front", calibration_of(front_setup.camera));
  if (st && station) {
    io::CameraCalibration k = calibration_of(station->camera());
    k.stereo = true;
    k.baseline_m = sc.station.baseline_m;
    k.T = cv::Vec3d(-sc.station.baseline_m, 0, 0);
    st = writer.write_calibration("stereo", k);
  }
  if (!st) return fail(st);

  Progress bar(progress_os, options.progress);
  GenerateResult res;
  ActuatorCommand cmd = sc.manoeuvre ? sc.manoeuvre->command_at(0) : ActuatorCommand{};
  std::int64_t t = 0;
  std::optional<std::int64_t> stop_ns;
  std::int64_t tracker_last = -1;
  double best_along = -1.0;
  std::int64_t best_along_ns = 0;
  std::size_t next_switch = 1;
  cv::Mat img;
  try {
    for (;;) {
      const std::int64_t horizon = end_ns > 0 ? end_ns : limit_ns;
      std::int64_t next = INT64_MAX;
      auto consider = [&](bool on, const StreamClock& c) {
        if (on && c.next() <= horizon) next = std::min(next, c.next());
      };
      consider(true, gt_clock);
      consider(true, act_clock);
      consider(sc.down.enabled, down_clock);
      consider(sc.front.enabled, front_clock);
      consider(sc.station.enabled, station_clock);
      consider(follower.has_value(), control_clock);
      if (sc.manoeuvre && next_switch < sc.manoeuvre->segments.size()) {
        const std::int64_t s = sc.manoeuvre->segments[next_switch].start_ns;
        if (s <= horizon) next = std::min(next, s);
      }
      if (next == INT64_MAX) break;
      if (next > t) model.step(cmd, to_seconds(next - t));
      t = next;
      if (sc.manoeuvre) {
        while (next_switch < sc.manoeuvre->segments.size() &&
               sc.manoeuvre->segments[next_switch].start_ns <= t)
          ++next_switch;
        cmd = sc.manoeuvre->command_at(t);
      }
      const State& s = model.state();
      if (!std::isfinite(s.x) || !std::isfinite(s.y) || !std::isfinite(s.theta)) {
        return fail(Status::error(
            "vehicle model state is not finite at t = " + std::to_string(to_seconds(t)) + " s"));
      }
      const PlanarPose pose = axle_pose(params, s);
      if (follower && control_clock.next() == t) {
        cmd = follower->update(pose);
        ++control_clock.k;
        // Watchdog: a vehicle circling a point it cannot reach makes no progress along the path.
        const double along = follower->progress() * follower->length();
        if (along > best_along + 0.1) {
          best_along = along;
          best_along_ns = t;
        } else if (!follower->done() && t - best_along_ns > from_seconds(20.0)) {
          bar.finish();
          return fail(Status::error(
              "the vehicle made no progress along the planned path for 20 s (stuck at x = " +
              std::to_string(pose.x) + ", y = " + std::to_string(pose.y) +
              " m, t = " + std::to_string(to_seconds(t)) + " s); check the controller settings"));
        }
        if (follower->done() && !stop_ns) {
          stop_ns = t;
          if (end_ns == 0) end_ns = t + from_seconds(sc.controller.settle_s);
        }
      }
      if (gt_clock.next() == t) {
        msg::Pose2D p;
        p.x = pose.x;
        p.y = pose.y;
        p.theta = pose.theta;
        st = writer.write_groundtruth(t, p);
        if (!st) return fail(st);
        ++gt_clock.k;
        ++res.poses;
        tracker.add(t, pose.x, pose.y);
        tracker_last = t;
      }
      if (act_clock.next() == t) {
        msg::ActuatorCommand m;
        m.left_clutch = cmd.left_clutch;
        m.right_clutch = cmd.right_clutch;
        m.main_clutch = cmd.main_clutch;
        m.brake = cmd.brake;
        m.throttle = cmd.throttle;
        m.gear = cmd.gear;
        st = writer.write_actuators(t, m);
        if (!st) return fail(st);
        ++act_clock.k;
      }
      auto frame_state = [&](std::int64_t index) {
        FrameState f;
        f.index = index;
        f.time_s = to_seconds(t);
        f.world_T_body = world_T_body_from_planar(pose.x, pose.y, pose.theta);
        if (vibration) f.perturbation = vibration->at(f.time_s);
        axle_twist(params, s, f.forward_speed_m_s, f.lateral_speed_m_s, f.yaw_rate_rad_s);
        return f;
      };
      if (sc.down.enabled && down_clock.next() == t) {
        down->render(frame_state(down_clock.k), img);
        st = writer.write_image(io::kDown, t, img);
        if (!st) return fail(st);
        ++down_clock.k;
        ++res.frames_down;
      }
      if (sc.front.enabled && front_clock.next() == t) {
        front->render(frame_state(front_clock.k), img);
        st = writer.write_image(io::kFront, t, img);
        if (!st) return fail(st);
        ++front_clock.k;
        ++res.frames_front;
      }
      if (station && station_clock.next() == t) {
        if (tracker_last != t) tracker.add(t, pose.x, pose.y);
        tracker_last = t;
        StationFrame f;
        f.index = station_clock.k;
        f.time_s = to_seconds(t);
        f.pan_rad = tracker.applied_pan(t);
        f.world_T_body = world_T_body_from_planar(pose.x, pose.y, pose.theta);
        StereoImages pair = station->render(f);
        st = writer.write_stereo(t, pair.left, pair.right);
        if (!st) return fail(st);
        msg::ServoCommand servo;
        servo.pan_angle = tracker.commanded_pan();
        servo.applied_pan_angle = f.pan_rad;
        st = writer.write_servo(t, servo);
        if (!st) return fail(st);
        ++station_clock.k;
        ++res.pairs;
      }
      const double frac =
          follower && sc.duration_s <= 0
              ? follower->progress()
              : static_cast<double>(t) / static_cast<double>(std::max<std::int64_t>(horizon, 1));
      bar.update(frac, to_seconds(t));
    }
  } catch (const std::exception& e) {
    bar.finish();
    return fail(Status::error(std::string("simulation failed at t = ") +
                              std::to_string(to_seconds(t)) + " s: " + e.what()));
  }
  bar.finish();
  if (follower && !follower->done() && sc.duration_s <= 0) {
    return fail(Status::error("the vehicle did not reach the end of the planned path within " +
                              std::to_string(to_seconds(limit_ns)) + " s (controller settings?)"));
  }
  res.simulated_s = to_seconds(t);

  io::DatasetInfo info;
  info.name = sc.name;
  info.scenario = sc.file;
  info.seed = sc.seed;
  info.generator = "furrow sim";
  if (sc.down.enabled) info.cameras["down"] = mounting_of(down_setup.body_T_camera);
  if (sc.front.enabled) info.cameras["front"] = mounting_of(front_setup.body_T_camera);
  if (station) {
    io::StationInfo si;
    si.mount_height_m = sc.station.mount_height_m;
    si.baseline_m = sc.station.baseline_m;
    info.station = si;
  }
  st = writer.finish(info);
  if (!st) return st;
  if (result) *result = res;
  return Status::ok();
}

}  // namespace furrow::sim
