// SPDX-License-Identifier: Apache-2.0
#include "control/path.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include <yaml-cpp/yaml.h>

namespace furrow::control {

namespace {
double sign_of(double v) { return v < 0 ? -1.0 : 1.0; }
}  // namespace

double Segment::end_heading() const { return heading_at(length); }
Eigen::Vector2d Segment::end() const { return point_at(length); }

Eigen::Vector2d Segment::point_at(double s) const {
  if (kind == Kind::kLine) {
    return start + s * Eigen::Vector2d(std::cos(start_heading), std::sin(start_heading));
  }
  const Eigen::Vector2d r0 = start - center;
  const double phi = std::atan2(r0.y(), r0.x()) + sign_of(sweep) * s / radius;
  return center + radius * Eigen::Vector2d(std::cos(phi), std::sin(phi));
}

double Segment::heading_at(double s) const {
  if (kind == Kind::kLine) return start_heading;
  return wrap_angle(start_heading + sign_of(sweep) * s / radius);
}

Projection Segment::project(const Eigen::Vector2d& p) const {
  Projection r;
  if (kind == Kind::kLine) {
    const Eigen::Vector2d dir(std::cos(start_heading), std::sin(start_heading));
    const Eigen::Vector2d d = p - start;
    r.along = d.dot(dir);
    r.cross_track = dir.x() * d.y() - dir.y() * d.x();
    r.heading = start_heading;
    return r;
  }
  const double sg = sign_of(sweep);
  const Eigen::Vector2d r0 = start - center, rp = p - center;
  const double phi0 = std::atan2(r0.y(), r0.x());
  const double phi = std::atan2(rp.y(), rp.x());
  // Angular progress in the direction of travel, unambiguous within +-pi of the arc's middle.
  const double half = 0.5 * std::abs(sweep);
  const double progress = sg * wrap_angle(phi - phi0 - sg * half) + half;
  r.along = progress * radius;
  r.cross_track = sg * (radius - rp.norm());
  r.heading = wrap_angle(start_heading + sg * progress);
  return r;
}

double Path::length() const {
  double l = 0;
  for (const auto& s : segments) l += s.length;
  return l;
}

int Path::passes() const {
  int n = 0;
  for (const auto& s : segments) n += s.pass ? 1 : 0;
  return n;
}

PathBuilder::PathBuilder(double x, double y, double heading)
    : at_(x, y), heading_(wrap_angle(heading)) {}

PathBuilder& PathBuilder::line(double length, bool pass) {
  Segment s;
  s.kind = Segment::Kind::kLine;
  s.pass = pass;
  s.pass_index = pass ? next_pass_++ : -1;
  s.start = at_;
  s.start_heading = heading_;
  s.length = length;
  path_.segments.push_back(s);
  at_ = s.end();
  return *this;
}

PathBuilder& PathBuilder::arc(double sweep_rad, double radius) {
  Segment s;
  s.kind = Segment::Kind::kArc;
  s.start = at_;
  s.start_heading = heading_;
  s.radius = radius;
  s.sweep = sweep_rad;
  s.length = std::abs(sweep_rad) * radius;
  const double sg = sign_of(sweep_rad);
  s.center = at_ + sg * radius * Eigen::Vector2d(-std::sin(heading_), std::cos(heading_));
  path_.segments.push_back(s);
  at_ = s.end();
  heading_ = s.end_heading();
  return *this;
}

std::vector<std::string> validate(const TillingSpec& spec) {
  std::vector<std::string> e;
  if (!std::isfinite(spec.start_x) || !std::isfinite(spec.start_y) ||
      !std::isfinite(spec.start_theta))
    e.push_back("start_pose must be finite");
  if (!(spec.pass_length > 0)) e.push_back("pass_length must be > 0 m");
  if (spec.passes < 1) e.push_back("passes must be >= 1");
  if (spec.first_turn != 1 && spec.first_turn != -1) e.push_back("turn must be left or right");
  if (!(spec.turn_radius > 0)) e.push_back("turn_radius must be > 0 m");
  if (spec.passes > 1 && !(spec.pass_spacing >= 2.0 * spec.turn_radius - 1e-9)) {
    std::ostringstream os;
    os << "pass_spacing (" << spec.pass_spacing << " m) must be at least 2 x turn_radius ("
       << 2.0 * spec.turn_radius << " m): a U-turn is arc + straight + arc";
    e.push_back(os.str());
  }
  return e;
}

Path plan_tilling(const TillingSpec& spec) {
  PathBuilder b(spec.start_x, spec.start_y, spec.start_theta);
  int turn = spec.first_turn;
  const double link = std::max(0.0, spec.pass_spacing - 2.0 * spec.turn_radius);
  for (int i = 0; i < spec.passes; ++i) {
    b.line(spec.pass_length, true);
    if (i + 1 == spec.passes) break;
    b.arc(turn * M_PI / 2, spec.turn_radius);
    if (link > 1e-9) b.line(link, false);
    b.arc(turn * M_PI / 2, spec.turn_radius);
    turn = -turn;
  }
  return b.build();
}

namespace {
std::string where(const std::string& name, const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  std::ostringstream os;
  os << name << ":" << m.line + 1 << ":" << m.column + 1 << ": ";
  return os.str();
}

bool number(const YAML::Node& n, double& v) {
  try {
    v = n.as<double>();
    return std::isfinite(v);
  } catch (const std::exception&) {
    return false;
  }
}
}  // namespace

PathLoad parse_path(const std::string& yaml_text, const std::string& name) {
  PathLoad r;
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    std::ostringstream os;
    os << name << ":" << e.mark.line + 1 << ":" << e.mark.column + 1 << ": " << e.msg;
    r.errors.push_back(os.str());
    return r;
  }
  if (!root.IsMap()) {
    r.errors.push_back(name + ": a path file is a mapping with 'start' and 'segments'");
    return r;
  }
  for (const auto& kv : root) {
    const auto key = kv.first.as<std::string>();
    if (key != "start" && key != "segments" && key != "name")
      r.errors.push_back(where(name, kv.first) + "unknown key '" + key +
                         "' (allowed: name, start, segments)");
  }
  double start[3] = {0, 0, 0};
  const YAML::Node s = root["start"];
  if (!s || !s.IsSequence() || s.size() != 3 || !number(s[0], start[0]) ||
      !number(s[1], start[1]) || !number(s[2], start[2])) {
    r.errors.push_back((s ? where(name, s) : name + ": ") +
                       "'start' must be [x m, y m, heading rad]");
  }
  PathBuilder b(start[0], start[1], start[2]);
  const YAML::Node segs = root["segments"];
  if (!segs || !segs.IsSequence() || segs.size() == 0) {
    r.errors.push_back((segs ? where(name, segs) : name + ": ") +
                       "'segments' must be a non-empty list");
  } else {
    for (const auto& seg : segs) {
      if (!seg.IsMap()) {
        r.errors.push_back(where(name, seg) + "a segment is {line: m} or {arc: deg, radius: m}");
        continue;
      }
      bool ok = true;
      for (const auto& kv : seg) {
        const auto key = kv.first.as<std::string>();
        if (key != "line" && key != "arc" && key != "radius" && key != "pass") {
          r.errors.push_back(where(name, kv.first) + "unknown key '" + key +
                             "' (allowed: line, pass, arc, radius)");
          ok = false;
        }
      }
      if (!ok) continue;
      if (seg["line"] && !seg["arc"] && !seg["radius"]) {
        double len = 0;
        if (!number(seg["line"], len) || !(len > 0)) {
          r.errors.push_back(where(name, seg["line"]) + "'line' must be a length > 0 m");
          continue;
        }
        bool pass = true;
        if (seg["pass"]) {
          try {
            pass = seg["pass"].as<bool>();
          } catch (const std::exception&) {
            r.errors.push_back(where(name, seg["pass"]) + "'pass' must be true or false");
            continue;
          }
        }
        b.line(len, pass);
      } else if (seg["arc"] && seg["radius"] && !seg["line"] && !seg["pass"]) {
        double deg = 0, radius = 0;
        if (!number(seg["arc"], deg) || deg == 0 || std::abs(deg) >= 360) {
          r.errors.push_back(where(name, seg["arc"]) +
                             "'arc' must be a sweep in degrees, 0 < |arc| < 360 (+ = left)");
          continue;
        }
        if (!number(seg["radius"], radius) || !(radius > 0)) {
          r.errors.push_back(where(name, seg["radius"]) + "'radius' must be > 0 m");
          continue;
        }
        b.arc(deg * M_PI / 180.0, radius);
      } else {
        r.errors.push_back(where(name, seg) +
                           "a segment is {line: m[, pass: bool]} or {arc: deg, radius: m}");
      }
    }
  }
  if (r.errors.empty()) r.path = b.build();
  return r;
}

PathLoad load_path_file(const std::string& file) {
  std::ifstream f(file);
  if (!f) {
    PathLoad r;
    r.errors.push_back(file + ": cannot read path file");
    return r;
  }
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_path(ss.str(), file);
}

}  // namespace furrow::control
