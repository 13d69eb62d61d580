// SPDX-License-Identifier: Apache-2.0
#include "control/follower.hpp"

#include <algorithm>
#include <cmath>

namespace furrow::control {

const char* to_string(FollowerMode m) {
  switch (m) {
    case FollowerMode::kTrack: return "track";
    case FollowerMode::kStop: return "stop";
    case FollowerMode::kPivot: return "pivot";
    case FollowerMode::kDegraded: return "degraded";
    case FollowerMode::kDone: return "done";
  }
  return "?";
}

double cross_track(const Segment& s, double x, double y) {
  return s.project(Eigen::Vector2d(x, y)).cross_track;
}

namespace {
// Ring size for a rate window: every pose of the window at kMaxPoseRateHz (floor(w * rate) + 1)
// with a margin; at least the 64 of the former fixed ring, at most 2^16 (a 5 s window: 1002).
int ring_size(double window_s) {
  constexpr int kMin = 64, kMax = 1 << 16;
  const double n = std::ceil(window_s * PathFollower::kMaxPoseRateHz) + 2.0;
  if (!(n > kMin)) return kMin;  // also NaN
  return n < kMax ? static_cast<int>(n) : kMax;
}
}  // namespace

PathFollower::PathFollower(Path path, FollowerParams params)
    : path_(std::move(path)), p_(params), ring_(ring_size(p_.rate_window_s)) {
  if (path_.segments.empty()) done_ = true;
  enter_segment(0, 0.0);
}

bool PathFollower::is_pivot(const Segment& s) const {
  return s.kind == Segment::Kind::kArc && s.radius <= p_.pivot_radius_m;
}

void PathFollower::enter_segment(int i, double t) {
  seg_ = i;
  turned_ = 0.0;
  pivot_phase_ = 0;
  phase_at_ = t;
}

void PathFollower::add_sample(double t, double x, double y, double theta) {
  const int cap = static_cast<int>(ring_.size());
  if (ring_count_ > 0) {
    const Sample& last = ring_[(ring_head_ + cap - 1) % cap];
    if (!(t > last.t)) return;  // not newer: ignored for the rates
    const double dtheta = wrap_angle(theta - last.theta);
    turned_ += dtheta;
    theta = last.theta + dtheta;
  }
  ring_[ring_head_] = Sample{t, x, y, theta};
  ring_head_ = (ring_head_ + 1) % cap;
  ring_count_ = std::min(ring_count_ + 1, cap);
  // Oldest sample still within the window (at least the previous one).
  const Sample& now = ring_[(ring_head_ + cap - 1) % cap];
  const Sample* from = nullptr;
  for (int k = 2; k <= ring_count_; ++k) {
    const Sample& s = ring_[(ring_head_ + cap - k) % cap];
    if (from && now.t - s.t > p_.rate_window_s) break;
    from = &s;
  }
  if (!from) return;
  const double dt = now.t - from->t;
  speed_ = std::hypot(now.x - from->x, now.y - from->y) / dt;
  yaw_rate_ = (now.theta - from->theta) / dt;
}

bool PathFollower::at_rest(double t) const {
  // At least pivot_stop, then until the pose stops moving (at most 3 x pivot_stop: a noisy pose
  // must not hold the vehicle forever).
  const double since = t - phase_at_;
  if (since < p_.pivot_stop_s) return false;
  if (since >= 3.0 * p_.pivot_stop_s) return true;
  return speed_ < 0.05 && std::abs(yaw_rate_) < 0.05;
}

double PathFollower::stopping_distance() const {
  return speed_ * p_.anticipation_s + speed_ * speed_ / (2.0 * p_.braking_decel_mps2);
}

Command PathFollower::drive() const {
  Command c;
  c.left_clutch = 1.0;
  c.right_clutch = 1.0;
  c.main_clutch = 1.0;
  c.brake = 0.0;
  c.throttle = p_.throttle;
  c.gear = p_.gear;
  return c;
}

FollowerStep PathFollower::update(double t, double x, double y, double theta, bool degraded) {
  FollowerStep out;
  const int n = static_cast<int>(path_.segments.size());
  const Eigen::Vector2d p(x, y);
  const bool finite = std::isfinite(x) && std::isfinite(y) && std::isfinite(theta);
  auto describe = [&](FollowerStep& o) {
    o.segment = seg_;
    if (seg_ >= n || !finite) return;
    const Segment& s = path_.segments[seg_];
    const Projection pr = s.project(p);
    o.on_pass = s.pass;
    o.pass = s.pass_index;
    o.cross_track_m = pr.cross_track;
    o.along_m = pr.along;
  };
  if (done_) {
    out.command = Command::safe();
    out.mode = FollowerMode::kDone;
    out.segment = n;
    return out;
  }
  if (degraded || !finite) {
    // Stop and hold; the progress along the path is frozen and the rate estimates restart.
    out.command = Command::safe();
    out.mode = FollowerMode::kDegraded;
    ring_count_ = 0;
    speed_ = yaw_rate_ = 0.0;
    turning_ = 0;
    braking_ = false;
    switched_at_ = t;
    describe(out);
    return out;
  }
  add_sample(t, x, y, theta);

  // Advance along the path.
  for (;;) {
    const Segment& s = path_.segments[seg_];
    const bool last = seg_ + 1 == n;
    bool finished = false;
    if (is_pivot(s)) {
      const double sg = s.sweep < 0 ? -1.0 : 1.0;
      if (pivot_phase_ == 0 && at_rest(t)) {
        pivot_phase_ = 1;
        phase_at_ = t;
        turned_ = 0.0;
      }
      if (pivot_phase_ == 1) {
        double remaining = std::abs(s.sweep) - sg * turned_;
        // Near the end, against the planned end heading (absorbs a heading error at entry).
        if (remaining < 0.75 * M_PI) remaining = sg * wrap_angle(s.end_heading() - theta);
        if (remaining <= std::abs(yaw_rate_) * p_.pivot_anticipation_s) {
          pivot_phase_ = 2;
          phase_at_ = t;
        }
      }
      finished = pivot_phase_ == 2 && at_rest(t);
    } else {
      double end = s.length;
      if (last || is_pivot(path_.segments[seg_ + 1])) end -= stopping_distance();
      finished = s.project(p).along >= end;
    }
    if (!finished) break;
    const bool was_pivot = is_pivot(s);
    if (last) {
      done_ = true;
      out.command = Command::safe();
      out.mode = FollowerMode::kDone;
      out.segment = n;
      out.finished_now = true;
      return out;
    }
    enter_segment(seg_ + 1, t);
    if (was_pivot) {
      // Drive straight out of a pivot; no counter-steer before min_off.
      turning_ = 0;
      braking_ = false;
      switched_at_ = t;
    }
  }

  const Segment& s = path_.segments[seg_];
  describe(out);
  Command c = drive();
  if (is_pivot(s) && pivot_phase_ != 1) {
    // Come to rest (on the arc's start, or after the turn): both wheels braked, no drive.
    out.mode = FollowerMode::kStop;
    c = Command::safe();
    turning_ = 0;
    braking_ = false;
    switched_at_ = t;
    out.command = c;
    return out;
  }
  if (is_pivot(s)) {
    const double sg = s.sweep < 0 ? -1.0 : 1.0;
    out.mode = FollowerMode::kPivot;
    out.heading_error_rad = sg * wrap_angle(s.end_heading() - theta);
    turning_ = static_cast<int>(sg);
    braking_ = true;
    switched_at_ = t;
  } else {
    out.mode = FollowerMode::kTrack;
    const Projection pr = s.project(p);
    const Eigen::Vector2d target = s.point_at(pr.along + p_.lookahead_m);
    const double alpha =
        wrap_angle(std::atan2(target.y() - y, target.x() - x) - theta);
    out.heading_error_rad = alpha;
    const double since = t - switched_at_;
    if (turning_ == 0) {
      if (std::abs(alpha) > p_.turn_on_rad && since >= p_.min_off_s) {
        turning_ = alpha > 0 ? 1 : -1;
        switched_at_ = t;
      }
    } else if (turning_ * alpha < p_.turn_off_rad && since >= p_.min_on_s) {
      turning_ = 0;
      braking_ = false;
      switched_at_ = t;
    }
    if (turning_ == 0) {
      braking_ = false;
    } else if (std::abs(alpha) > p_.brake_on_rad) {
      braking_ = true;
    } else if (std::abs(alpha) < 0.5 * p_.brake_on_rad) {
      braking_ = false;
    }
  }
  // Thesis 3.1: to turn left release the left clutch (the right wheel drives), to turn right the
  // right one; 3.2: the brake on the released wheel makes the sharp turn.
  if (turning_ > 0) c.left_clutch = 0.0;
  if (turning_ < 0) c.right_clutch = 0.0;
  if (turning_ != 0 && braking_) c.brake = 1.0;
  out.turning = turning_;
  out.command = c;
  return out;
}

}  // namespace furrow::control
