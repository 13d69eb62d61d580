// SPDX-License-Identifier: Apache-2.0
#include "io/import/groundtruth.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace furrow::importer {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

double wrap_pi(double a) { return std::atan2(std::sin(a), std::cos(a)); }

GtColumns parse_columns(const std::string& text) {
  GtColumns c;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    item = trim(item);
    if (item.empty()) continue;
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == item.size()) {
      throw ImportError("--gt-columns: '" + item + "' is not ROLE=COLUMN (e.g. t=time_s)");
    }
    const std::string role = lower(trim(item.substr(0, eq)));
    const std::string col = trim(item.substr(eq + 1));
    std::string* slot = nullptr;
    if (role == "t" || role == "time") slot = &c.t;
    else if (role == "x") slot = &c.x;
    else if (role == "y") slot = &c.y;
    else if (role == "z") slot = &c.z;
    else if (role == "qx") slot = &c.qx;
    else if (role == "qy") slot = &c.qy;
    else if (role == "qz") slot = &c.qz;
    else if (role == "qw") slot = &c.qw;
    else if (role == "yaw") slot = &c.yaw;
    if (!slot) {
      throw ImportError("--gt-columns: unknown role '" + role +
                        "' (expected t, x, y, z, qx, qy, qz, qw, yaw)");
    }
    *slot = col;
  }
  return c;
}

Eigen::Vector3d parse_axis(const std::string& text) {
  std::string t = lower(trim(text));
  double sign = 1.0;
  if (!t.empty() && (t[0] == '+' || t[0] == '-')) {
    sign = t[0] == '-' ? -1.0 : 1.0;
    t = t.substr(1);
  }
  if (t == "x") return sign * Eigen::Vector3d::UnitX();
  if (t == "y") return sign * Eigen::Vector3d::UnitY();
  if (t == "z") return sign * Eigen::Vector3d::UnitZ();
  throw ImportError("axis '" + text + "': expected +x, -x, +y, -y, +z or -z");
}

std::vector<GtSample> read_groundtruth(const std::filesystem::path& file,
                                       const GtReadOptions& o) {
  GtColumns c = o.columns;
  std::string unit = o.time_unit;
  TextTable t;
  if (o.format == "tum") {
    t = read_table(file, "no");
    if (t.rows.front().size() < 8) {
      throw ImportError(t.where(0) + ": " + std::to_string(t.rows.front().size()) +
                        " columns; TUM ground truth has 8: t x y z qx qy qz qw");
    }
    c = GtColumns{"0", "1", "2", "3", "4", "5", "6", "7", ""};
    unit = "s";
  } else if (o.format == "euroc") {
    t = read_table(file, "auto");
    const std::size_t w = t.rows.front().size();
    if (w < 4) {
      throw ImportError(t.where(0) + ": " + std::to_string(w) +
                        " columns; EuRoC ground truth starts with timestamp [ns], p_x, p_y, p_z");
    }
    c = GtColumns{"0", "1", "2", "3", "", "", "", "", ""};
    if (w >= 8) {  // state_groundtruth_estimate0: q_RS_w, q_RS_x, q_RS_y, q_RS_z
      c.qw = "4";
      c.qx = "5";
      c.qy = "6";
      c.qz = "7";
    }
    unit = "ns";
  } else if (o.format == "csv") {
    t = read_table(file, "auto");
    if (c.t.empty() || c.x.empty() || c.y.empty()) {
      throw ImportError(file.string() +
                        ": --gt-columns must name at least t, x and y (e.g. t=time_s,x=x_m,y=y_m)");
    }
    const bool some_q = !c.qx.empty() || !c.qy.empty() || !c.qz.empty() || !c.qw.empty();
    if (some_q && (c.qx.empty() || c.qy.empty() || c.qz.empty())) {
      throw ImportError(file.string() + ": a quaternion needs qx, qy and qz (qw is optional)");
    }
    if (some_q && !c.yaw.empty()) {
      throw ImportError(file.string() + ": give either a quaternion or yaw, not both");
    }
  } else {
    throw ImportError("unknown ground-truth format '" + o.format + "' (expected tum, csv, euroc)");
  }
  auto col = [&](const std::string& spec, const char* what) -> std::optional<std::size_t> {
    if (spec.empty()) return std::nullopt;
    return t.column(spec, what);
  };
  const auto ct = col(c.t, "time"), cx = col(c.x, "x"), cy = col(c.y, "y"), cz = col(c.z, "z");
  const auto cqx = col(c.qx, "qx"), cqy = col(c.qy, "qy"), cqz = col(c.qz, "qz"),
             cqw = col(c.qw, "qw"), cyaw = col(c.yaw, "yaw");
  std::vector<GtSample> out;
  out.reserve(t.rows.size());
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    GtSample s;
    s.where = t.where(r);
    bool ok = false;
    s.t_ns = to_ns(t.rows[r][*ct], unit, &ok);
    if (!ok) {
      throw ImportError(s.where + ": time '" + t.rows[r][*ct] + "' is not a number of " + unit);
    }
    s.p = Eigen::Vector3d(t.number(r, *cx), t.number(r, *cy), cz ? t.number(r, *cz) : 0.0);
    if (cqx) {
      const Eigen::Vector3d v(t.number(r, *cqx), t.number(r, *cqy), t.number(r, *cqz));
      double w = 0.0;
      if (cqw) {
        w = t.number(r, *cqw);
      } else {
        // Only the vector part stored (the sign of w fixed to >= 0): w = sqrt(1 - |v|^2).
        const double n2 = v.squaredNorm();
        if (n2 > 1.0 + 1e-3) {
          throw ImportError(s.where + ": |(qx, qy, qz)| = " + std::to_string(std::sqrt(n2)) +
                            " > 1, so qw = sqrt(1 - |v|^2) does not exist");
        }
        w = std::sqrt(std::max(0.0, 1.0 - n2));
      }
      Eigen::Quaterniond q(w, v.x(), v.y(), v.z());
      const double n = q.norm();
      if (!(n > 0.5 && n < 1.5)) {
        throw ImportError(s.where + ": quaternion norm " + std::to_string(n) +
                          " is far from 1 (wrong columns, or scalar part first/last mixed up?)");
      }
      s.q = o.inverse_rotation ? q.normalized().conjugate() : q.normalized();
    } else if (cyaw) {
      const double y = t.number(r, *cyaw);
      s.yaw = o.yaw_unit == "deg" ? y * kPi / 180.0 : y;
    }
    if (!out.empty() && s.t_ns <= out.back().t_ns) {
      throw ImportError(s.where + ": time " + t.rows[r][*ct] + " is not after the previous row's (" +
                        out.back().where + ")");
    }
    out.push_back(s);
  }
  return out;
}

std::map<long long, std::int64_t> stamps_from_frame_log(const TextTable& log,
                                                        const std::string& time_column,
                                                        const std::string& frame_column,
                                                        const std::string& time_unit,
                                                        double latency_s,
                                                        const std::vector<long long>& wanted,
                                                        std::size_t* interpolated) {
  const std::size_t ct = log.column(time_column, "time");
  const std::size_t cf = log.column(frame_column, "frame index");
  std::map<long long, std::int64_t> first;  // index -> time of its first row
  long long last_index = 0;
  bool any = false;
  std::int64_t last_t = 0;
  for (std::size_t r = 0; r < log.rows.size(); ++r) {
    bool ok = false;
    const std::int64_t t = to_ns(log.rows[r][ct], time_unit, &ok);
    if (!ok) throw ImportError(log.where(r) + ": time '" + log.rows[r][ct] + "' is not a number");
    const long long k = log.integer(r, cf);
    if (any && k < last_index) {
      throw ImportError(log.where(r) + ": frame index " + std::to_string(k) +
                        " goes back from " + std::to_string(last_index));
    }
    if (any && t < last_t) {
      throw ImportError(log.where(r) + ": time goes backwards");
    }
    if (!first.count(k)) first[k] = t;
    last_index = k;
    last_t = t;
    any = true;
  }
  if (first.size() < 2) {
    throw ImportError(log.file.string() + ": logs fewer than two frame indices in column '" +
                      frame_column + "'");
  }
  const auto latency_ns = static_cast<std::int64_t>(std::llround(latency_s * 1e9));
  std::map<long long, std::int64_t> out;
  std::size_t filled = 0;
  for (long long k : wanted) {
    auto hi = first.lower_bound(k);
    if (hi != first.end() && hi->first == k) {
      out[k] = hi->second - latency_ns;
      continue;
    }
    // Interpolate between the logged neighbours (or extrapolate from the two nearest).
    std::map<long long, std::int64_t>::const_iterator a, b;
    if (hi == first.begin()) {
      a = first.begin();
      b = std::next(a);
    } else if (hi == first.end()) {
      b = std::prev(first.end());
      a = std::prev(b);
    } else {
      b = hi;
      a = std::prev(hi);
    }
    const double f = static_cast<double>(k - a->first) / static_cast<double>(b->first - a->first);
    const double t = static_cast<double>(a->second) + f * static_cast<double>(b->second - a->second);
    out[k] = static_cast<std::int64_t>(std::llround(t)) - latency_ns;
    ++filled;
  }
  if (interpolated) *interpolated = filled;
  return out;
}

double heading_of(const Eigen::Quaterniond& world_R_tracked, const Eigen::Vector3d& forward_axis,
                  const std::string& where) {
  const Eigen::Vector3d f = world_R_tracked * forward_axis;
  const double h = std::hypot(f.x(), f.y());
  if (h < 1e-3 * f.norm()) {
    throw ImportError(where + ": the forward axis of the tracked frame points straight up or "
                              "down, so it gives no heading (check --gt-forward)");
  }
  return std::atan2(f.y(), f.x());
}

std::vector<BodyPose> to_body_poses(const std::vector<GtSample>& samples,
                                    const BodyFrameOptions& o) {
  std::vector<BodyPose> out;
  out.reserve(samples.size());
  std::vector<double> headings(samples.size(), 0.0);
  if (o.heading_from_travel) {
    // Direction of travel over a window around each sample; held while (nearly) standing.
    const auto half = static_cast<std::int64_t>(o.travel_window_s * 1e9);
    std::size_t lo = 0, hi = 0;
    double held = 0.0;
    std::optional<std::size_t> first_moving;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      while (samples[lo].t_ns < samples[i].t_ns - half) ++lo;
      while (hi + 1 < samples.size() && samples[hi + 1].t_ns <= samples[i].t_ns + half) ++hi;
      const Eigen::Vector3d d = samples[hi].p - samples[lo].p;
      const double dt = static_cast<double>(samples[hi].t_ns - samples[lo].t_ns) * 1e-9;
      if (dt > 0 && std::hypot(d.x(), d.y()) / dt >= o.travel_min_speed) {
        held = std::atan2(d.y(), d.x());
        if (!first_moving) first_moving = i;
      }
      headings[i] = held;
    }
    if (!first_moving) {
      throw ImportError(samples.front().where + ": --gt-heading travel, but the ground truth never "
                                                "moves faster than " +
                        std::to_string(o.travel_min_speed) + " m/s");
    }
    // Before the first motion the vehicle faces where it then drives.
    for (std::size_t i = 0; i < *first_moving; ++i) headings[i] = headings[*first_moving];
  }
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const GtSample& s = samples[i];
    double h = 0.0;
    if (o.heading_from_travel) {
      h = headings[i];
    } else if (s.q) {
      h = heading_of(*s.q, o.forward_axis, s.where);
    } else if (s.yaw) {
      h = *s.yaw;
    } else {
      throw ImportError(s.where + ": no orientation in this ground truth: give quaternion or yaw "
                                  "columns, or --gt-heading travel");
    }
    h += o.yaw_offset_rad;
    BodyPose b;
    b.t_ns = s.t_ns;
    if (o.tracked_is_camera) {
      // The tracked camera's forward is the body's turned by camera_yaw; the body origin is
      // (ahead, lateral) behind/beside the point under the camera.
      b.theta = wrap_pi(h - o.camera_yaw);
      const double c = std::cos(b.theta), sn = std::sin(b.theta);
      b.x = s.p.x() - (c * o.ahead - sn * o.lateral);
      b.y = s.p.y() - (sn * o.ahead + c * o.lateral);
    } else {
      b.theta = wrap_pi(h);
      b.x = s.p.x();
      b.y = s.p.y();
    }
    out.push_back(b);
  }
  return out;
}

std::optional<BodyPose> interpolate(const std::vector<BodyPose>& poses, std::int64_t t_ns) {
  if (poses.empty() || t_ns < poses.front().t_ns || t_ns > poses.back().t_ns) return std::nullopt;
  const auto it = std::lower_bound(poses.begin(), poses.end(), t_ns,
                                   [](const BodyPose& p, std::int64_t t) { return p.t_ns < t; });
  if (it->t_ns == t_ns) return *it;
  const BodyPose& b = *it;
  const BodyPose& a = *std::prev(it);
  const double f = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  BodyPose p;
  p.t_ns = t_ns;
  p.x = a.x + f * (b.x - a.x);
  p.y = a.y + f * (b.y - a.y);
  p.theta = wrap_pi(a.theta + f * wrap_pi(b.theta - a.theta));
  return p;
}

}  // namespace furrow::importer
