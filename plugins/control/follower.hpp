// SPDX-License-Identifier: Apache-2.0
#pragma once
// Path following by clutch-and-brake steering (thesis 3.1-3.2): the power tiller has no steering
// wheel, only two on/off steering clutches and a brake. To turn towards a side the operator
// disengages that side's steering clutch (the wheel is no longer driven: a gentle turn, radius
// ~3.4 m in third gear) and brakes it (the wheel stops: a pivot about it, radius Tf / 2).
//
// The law (docs/control.md):
//  - Lines (and wide arcs): pure-pursuit heading error alpha to the point `lookahead` ahead of the
//    projection, on the segment's own line or circle (continued past its end, so a corner is not
//    cut). Bang-bang with hysteresis and minimum on/off times: a turn towards sign(alpha) starts
//    when |alpha| > turn_on and may stop once alpha, in the turn's direction, has fallen below
//    turn_off, but not before it has lasted min_on (and a new one starts at least min_off after the
//    last ended), so the clutches never chatter at the pose rate. Beyond brake_on the released
//    wheel is also braked (a pivot) to recover a large heading error quickly.
//  - Pivot arcs (radius <= pivot_radius, the headland turns): stop on the arc's start (brake both
//    wheels for pivot_stop), then release and brake the inner wheel and drive the outer one until
//    the heading still to turn is below yaw rate x pivot_anticipation, then stop again (both wheels
//    braked, pivot_stop: re-engaging the clutch at 120 deg/s would let the body yaw on by ~30 deg)
//    and drive on. From standstill
//    the axle centre moves on the circle of radius Tf / 2 about the held wheel, which is the
//    planned arc; at speed the braked wheel needs ~0.3 s to stop and the turn would drift ~0.4 m
//    forward. The previous line ends early by the stopping distance v (anticipation + v / 2 a)
//    (a = braking_decel), so the vehicle comes to rest on the arc's start.
//  - The last segment ends by the same stopping distance before its end: from then on the command
//    is safe() (main clutch out, both steering clutches out, brake on) and stays so.
//  - A degraded pose gives safe() and freezes the progress along the path until a good pose comes.
//
// No framework types; one instance per vehicle, not thread safe.
#include <cstdint>
#include <vector>

#include "control/path.hpp"
#include "furrow/msg/plain.hpp"

namespace furrow::control {

// The actuator command (plain message type, 1 = engaged); Command::safe() = main clutch out, both
// steering clutches out (so the brake holds both wheels), brake on, idle, neutral.
using Command = msg::ActuatorCommand;

struct FollowerParams {
  int gear = 3;
  double throttle = 0.8;
  double lookahead_m = 1.0;
  double turn_on_rad = 1.5 * M_PI / 180.0;
  double turn_off_rad = 0.3 * M_PI / 180.0;
  double brake_on_rad = 25.0 * M_PI / 180.0;
  double min_on_s = 0.1;
  double min_off_s = 0.1;
  double anticipation_s = 0.05;
  double pivot_radius_m = 0.45;
  double braking_decel_mps2 = 4.0;
  double pivot_stop_s = 0.4;
  double pivot_anticipation_s = 0.27;
  double rate_window_s = 0.2;
};

enum class FollowerMode { kTrack, kStop, kPivot, kDegraded, kDone };
const char* to_string(FollowerMode m);

struct FollowerStep {
  Command command;
  FollowerMode mode = FollowerMode::kTrack;
  int segment = 0;  // current segment; == number of segments once done
  bool on_pass = false;
  int pass = -1;
  double cross_track_m = 0.0;     // against the current segment, + = left of it
  double along_m = 0.0;           // along the current segment
  double heading_error_rad = 0.0; // pure-pursuit alpha (lines) or heading still to turn (pivots)
  int turning = 0;                // +1 left clutch out, -1 right clutch out, 0 straight
  bool finished_now = false;      // true on the step the pattern completed
};

// Cross-track of a point against a segment (the planned pass when it is one).
double cross_track(const Segment& s, double x, double y);

class PathFollower {
 public:
  // Precondition: path has at least one segment; params finite and positive where it matters
  // (the node validates them through its contract).
  PathFollower(Path path, FollowerParams params);

  // One control step at time t (s, increasing) for the estimated pose.
  FollowerStep update(double t_s, double x, double y, double theta, bool degraded);

  bool done() const { return done_; }
  int segment() const { return seg_; }
  const Path& path() const { return path_; }
  const FollowerParams& params() const { return p_; }
  // Speed (m/s) and yaw rate (rad/s) from the poses of the last rate_window (0 until two poses).
  double speed() const { return speed_; }
  double yaw_rate() const { return yaw_rate_; }

  // Poses per second up to which the whole rate_window is kept (the ring is sized for it).
  static constexpr double kMaxPoseRateHz = 200.0;

 private:
  bool is_pivot(const Segment& s) const;
  void enter_segment(int i, double t);
  double stopping_distance() const;
  bool at_rest(double t) const;
  Command drive() const;

  Path path_;
  FollowerParams p_;
  int seg_ = 0;
  bool done_ = false;
  // Speed and yaw rate from the good poses of the last rate_window (a ring sized from it at
  // construction, rate_window x kMaxPoseRateHz poses and at least 64; no allocation per pose):
  // differences over ~0.2 s keep an estimator's step noise (fix updates) out of the rates.
  struct Sample {
    double t, x, y, theta;  // theta unwrapped
  };
  std::vector<Sample> ring_;
  int ring_count_ = 0, ring_head_ = 0;
  double speed_ = 0, yaw_rate_ = 0;
  void add_sample(double t, double x, double y, double theta);
  // Pivot arcs: phase 0 stopping, 1 turning, 2 stopping again; when the phase began; heading
  // turned since the turn began.
  int pivot_phase_ = 0;
  double phase_at_ = 0;
  double turned_ = 0;
  // Bang-bang state.
  int turning_ = 0;
  bool braking_ = false;
  double switched_at_ = -1e9;
};

}  // namespace furrow::control
