// SPDX-License-Identifier: Apache-2.0
#include "sim/manoeuvre.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace furrow::sim {
namespace {

constexpr double kNanosPerSecond = 1e9;
// Longest accepted segment; beyond it int64 nanoseconds would be at risk and no field run is
// that long (about 11.6 days).
constexpr double kMaxSegmentSeconds = 1e6;

std::int64_t to_ns(double seconds) {
  return static_cast<std::int64_t>(std::llround(seconds * kNanosPerSecond));
}

class Parser {
 public:
  Parser(std::string file, const PowerTillerParams& params)
      : file_(std::move(file)), params_(params) {}

  ManoeuvreLoadResult run(const std::string& text) {
    YAML::Node root;
    try {
      root = YAML::Load(text);
    } catch (const YAML::ParserException& ex) {
      add(ex.mark, "YAML syntax error: " + ex.msg);
      return finish();
    }
    if (!root.IsMap()) {
      add(root.IsDefined() && !root.IsNull() ? root.Mark() : YAML::Mark(),
          "a manoeuvre file must be a map with keys 'name' and 'segments'");
      return finish();
    }
    YAML::Node segments;
    bool has_segments = false;  // a default YAML::Node is a defined null, so track presence
    check_keys(root, {"name", "segments"});
    for (const auto& kv : root) {
      const std::string key = kv.first.Scalar();
      if (key == "name") {
        if (!kv.second.IsScalar()) {
          add(kv.second.Mark(), "'name' must be a string");
        } else {
          manoeuvre_.name = kv.second.Scalar();
        }
      } else if (key == "segments") {
        segments = kv.second;
        has_segments = true;
      }
    }
    if (!has_segments) {
      add(root.Mark(), "missing required key 'segments'");
    } else if (!segments.IsSequence() || segments.size() == 0) {
      add(segments.Mark(), "'segments' must be a non-empty list of segments");
    } else {
      ActuatorCommand cmd = initial_command();
      for (const auto& seg : segments) parse_segment(seg, cmd);
    }
    return finish();
  }

 private:
  void add(const YAML::Mark& mark, std::string message) {
    ManoeuvreDiagnostic d;
    d.file = file_;
    d.line = mark.is_null() ? 0 : mark.line + 1;
    d.column = mark.is_null() ? 0 : mark.column + 1;
    d.message = std::move(message);
    errors_.push_back(std::move(d));
  }

  void check_keys(const YAML::Node& map, const std::vector<std::string>& allowed) {
    std::set<std::string> seen;
    for (const auto& kv : map) {
      const std::string key = kv.first.Scalar();
      if (!seen.insert(key).second) {
        add(kv.first.Mark(), "duplicate key '" + key + "'");
      }
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        add(kv.first.Mark(), "unknown key '" + key + "' (allowed: " + list + ")");
      }
    }
  }

  std::optional<double> number(const YAML::Node& node, const std::string& key) {
    if (node.IsScalar()) {
      try {
        const double value = node.as<double>();
        if (std::isfinite(value)) return value;
      } catch (const YAML::Exception&) {
      }
    }
    add(node.Mark(), "'" + key + "' must be a finite number");
    return std::nullopt;
  }

  void unit_interval(const YAML::Node& node, const std::string& key, double& out) {
    const auto value = number(node, key);
    if (!value) return;
    if (*value < 0.0 || *value > 1.0) {
      add(node.Mark(),
          "'" + key + "' must be in [0, 1] (1 = engaged / full), got " + node.Scalar());
      return;
    }
    out = *value;
  }

  void parse_segment(const YAML::Node& seg, ActuatorCommand& cmd) {
    if (!seg.IsMap()) {
      add(seg.Mark(), "a segment must be a map with at least 'duration'");
      return;
    }
    check_keys(seg, {"duration", "gear", "throttle", "main_clutch", "left_clutch", "right_clutch",
                     "brake", "note"});
    // A plain double + flag: GCC 12 warns about std::optional<double> here (false positive).
    double duration = 0.0;
    bool has_duration = false;
    std::string note;
    for (const auto& kv : seg) {
      const std::string key = kv.first.Scalar();
      const YAML::Node& value = kv.second;
      if (key == "duration") {
        if (const auto parsed = number(value, key)) {
          if (!(*parsed > 0.0)) {
            add(value.Mark(), "'duration' must be > 0 seconds, got " + value.Scalar());
          } else if (*parsed > kMaxSegmentSeconds) {
            add(value.Mark(), "'duration' is longer than 1e6 s");
          } else {
            duration = *parsed;
            has_duration = true;
          }
        }
        if (!has_duration) bad_segment_ = true;
      } else if (key == "gear") {
        int gear = 0;
        bool parsed = false;
        if (value.IsScalar()) {
          try {
            gear = value.as<int>();
            parsed = true;
          } catch (const YAML::Exception&) {
          }
        }
        if (!parsed) {
          add(value.Mark(), "'gear' must be an integer, got '" + value.Scalar() + "'");
        } else if (!params_.is_valid_gear(gear)) {
          add(value.Mark(), "'gear' must be in [-" +
                                std::to_string(params_.reverse_gear_ratios.size()) + ", " +
                                std::to_string(params_.forward_gear_ratios.size()) +
                                "] (0 = neutral), got " + std::to_string(gear));
        } else {
          cmd.gear = gear;
        }
      } else if (key == "throttle") {
        unit_interval(value, key, cmd.throttle);
      } else if (key == "main_clutch") {
        unit_interval(value, key, cmd.main_clutch);
      } else if (key == "left_clutch") {
        unit_interval(value, key, cmd.left_clutch);
      } else if (key == "right_clutch") {
        unit_interval(value, key, cmd.right_clutch);
      } else if (key == "brake") {
        unit_interval(value, key, cmd.brake);
      } else if (key == "note") {
        if (value.IsScalar()) {
          note = value.Scalar();
        } else {
          add(value.Mark(), "'note' must be a string");
        }
      }
    }
    if (!seg["duration"]) {
      add(seg.Mark(), "segment is missing required key 'duration'");
      bad_segment_ = true;
    }
    if (has_duration && !bad_segment_) manoeuvre_.then(duration, cmd, note);
  }

  ManoeuvreLoadResult finish() {
    ManoeuvreLoadResult result;
    result.errors = std::move(errors_);
    if (result.errors.empty()) result.manoeuvre = std::move(manoeuvre_);
    return result;
  }

  std::string file_;
  const PowerTillerParams& params_;
  Manoeuvre manoeuvre_;
  std::vector<ManoeuvreDiagnostic> errors_;
  bool bad_segment_ = false;  // a missing duration makes later start times meaningless
};

}  // namespace

const ActuatorCommand& Manoeuvre::command_at(std::int64_t t_ns) const {
  if (segments.empty()) throw std::logic_error("Manoeuvre::command_at on an empty manoeuvre");
  auto it =
      std::upper_bound(segments.begin(), segments.end(), t_ns,
                       [](std::int64_t t, const CommandSegment& s) { return t < s.start_ns; });
  if (it == segments.begin()) return segments.front().command;
  return std::prev(it)->command;
}

Manoeuvre& Manoeuvre::then(double duration_s, const ActuatorCommand& command, std::string note) {
  if (!(duration_s > 0.0) || !std::isfinite(duration_s)) {
    throw std::invalid_argument("Manoeuvre::then: duration must be finite and > 0");
  }
  CommandSegment seg;
  seg.start_ns = end_ns;
  seg.command = command;
  segments.push_back(seg);
  notes.push_back(std::move(note));
  end_ns += to_ns(duration_s);
  return *this;
}

std::string ManoeuvreDiagnostic::to_string() const {
  std::ostringstream out;
  out << file;
  if (line > 0) out << ":" << line << ":" << column;
  out << ": " << message;
  return out.str();
}

std::string ManoeuvreLoadResult::error_text() const {
  std::string text;
  for (const auto& e : errors) text += e.to_string() + "\n";
  return text;
}

ManoeuvreLoadResult parse_manoeuvre(const std::string& yaml_text, const std::string& source_name,
                                    const PowerTillerParams& params) {
  return Parser(source_name, params).run(yaml_text);
}

ManoeuvreLoadResult load_manoeuvre_file(const std::string& path, const PowerTillerParams& params) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    ManoeuvreLoadResult result;
    result.errors.push_back({path, 0, 0, "cannot open manoeuvre file"});
    return result;
  }
  std::ostringstream text;
  text << in.rdbuf();
  return parse_manoeuvre(text.str(), path, params);
}

Manoeuvre thesis_validation_manoeuvre(const ValidationManoeuvreOptions& o) {
  ActuatorCommand straight;
  straight.gear = o.gear;
  straight.throttle = o.throttle;
  straight.main_clutch = 1.0;
  straight.left_clutch = 1.0;
  straight.right_clutch = 1.0;
  straight.brake = 0.0;
  ActuatorCommand turn = straight;
  turn.right_clutch = 0.0;  // 3.3.5.2 step 2: right clutch out, left engaged
  turn.brake = o.turn_brake;

  Manoeuvre m;
  m.name = "thesis_3_3_5_2";
  m.then(o.straight_before_s, straight, "straight, both clutches engaged")
      .then(o.turn_s, turn, "right clutch disengaged")
      .then(o.straight_after_s, straight, "straight, right clutch engaged again");
  return m;
}

std::vector<std::int64_t> regular_stamps(std::int64_t end_ns, std::int64_t period_ns) {
  if (period_ns <= 0) throw std::invalid_argument("regular_stamps: period must be > 0");
  std::vector<std::int64_t> stamps;
  for (std::int64_t t = 0; t <= end_ns; t += period_ns) stamps.push_back(t);
  return stamps;
}

}  // namespace furrow::sim
