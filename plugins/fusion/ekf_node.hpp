// SPDX-License-Identifier: Apache-2.0
#pragma once
// fusion.ekf: the thesis's localization filter (chapter 6) as a graph node.
//
// Fuses visual-odometry increments (time propagation, eq. 6.1-6.3, 6.7-6.8, 6.11) with
// range-bearing fixes from the stereo station (measurement update, eq. 6.4-6.6, 6.9, 6.12-6.14),
// each fix checked by a validation gate on its normalized innovation squared (6.0.4, eq. 6.10).
// It wraps fusion::LaggedEkf, so a fix older than the filter time (stereo matching is slower than
// odometry; in live mode fixes arrive late) is applied at its own stamp and the later increments
// are replayed; a fix older than `history_window` is rejected and counted.
//
// Inputs (policy `merge`: one packet at a time in timestamp order across all inputs):
//   start      Pose2D           optional known start pose: the first packet before any motion or
//                               fix restarts the filter there (declared first so it wins ties)
//   increment  MotionIncrement  dD (m) and dtheta (rad) with 2x2 covariance, body frame; one with
//                               no information (confidence 0, all zero: VO lost track) is applied
//                               as zero motion with blind_speed / blind_yaw_rate uncertainty
//   fix        RangeBearing     range (m) and bearing (rad, world frame), 2x2 R; valid = false
//                               (tag not seen) is skipped
// Outputs:
//   pose         Pose2D       world_T_body after every increment (odometry rate), 3x3 covariance,
//                             `degraded` set by the library's rule (docs/fusion.md)
//   nis          Scalar       NIS of each fix that reached the gate (accepted or gate-rejected)
//   diagnostics  Diagnostics  on every fix and every `diagnostics_period` s of odometry time
//
// Why the gate is inside this node: the gate needs the prediction at the fix's own time, which
// only the filter has (it splits the increment spanning the fix, and re-gates fixes it replays).
// A separate gate node would have to receive the prediction over a feedback edge, which the
// replay executor delivers at the next epoch, so it would always judge a fix against a pose one
// epoch stale. `gate: none|chi_square|mahalanobis|range_residual` makes the thesis's with/without
// gating comparison a `--set ekf.gate=none` A/B run. `fusion.gate` exists for explicit graphs.
//
//   - id: ekf
//     type: fusion.ekf
//     params: {gate: chi_square, gate_probability: 0.95, init: first_fix}
//     inputs: {increment: odometry.increment, fix: range_bearing.range}
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "furrow/msg/estimate.hpp"
#include "furrow/node.hpp"
#include "fusion/gate.hpp"
#include "fusion/lagged_ekf.hpp"

namespace furrow::fusion {

// Gate parameters shared by fusion.ekf and fusion.gate (names as in YAML).
struct GateParams {
  std::string gate = "chi_square";
  double gate_probability = 0.95;
  double gate_max_mahalanobis = 3.0;
  double gate_max_range_residual = 1.0;
};
// Builds the gate; on bad values returns null and sets *error.
std::shared_ptr<const Gate> make_gate_from_params(const GateParams& p, std::string* error);

// The four gate parameters of a node whose Params derives from GateParams (fusion.ekf,
// fusion.gate): declared once, so both nodes document and bound them alike.
template <class P>
void declare_gate_params(Contract<P>& c) {
  c.param(&P::gate, "gate",
          "validation gate (6.0.4): none (thesis Figure 7.6), chi_square (NIS <= quantile), "
          "mahalanobis (sqrt NIS <= sigmas), range_residual (|range innovation| <= metres)")
      .choices({"none", "chi_square", "mahalanobis", "range_residual"});
  c.param(&P::gate_probability, "gate_probability",
          "chi_square: probability of the quantile (0.95 -> NIS 5.991 for 2 dof)")
      .range(1e-6, 0.999999999);
  c.param(&P::gate_max_mahalanobis, "gate_max_mahalanobis", "mahalanobis: sigmas")
      .range(1e-3, 1e3);
  c.param(&P::gate_max_range_residual, "gate_max_range_residual",
          "range_residual: largest |range innovation| accepted")
      .unit("m")
      .range(1e-6, 1e4);
}

// Fills fusion types from messages. `station_from_message` takes the station pose carried by the
// RangeBearing instead of `station`.
RangeBearingMeasurement to_measurement(const msg::RangeBearing& fix, const StationPose& station,
                                       bool station_from_message);
OdometryIncrement to_increment(const msg::MotionIncrement& increment);
// One counter name per library outcome ("accepted_fixes", "gate_rejected", "too_old", ...).
const char* fix_counter_name(Status status);
const char* increment_counter_name(Status status);

class EkfNode : public Node {
 public:
  // The filter's options (LaggedEkfOptions, with the EKF's and the degraded rule's inside) and the
  // gate's are the parameters, their defaults written once there; the node adds its own below.
  // init_mode's heading (initial_heading) is initial_pose[2].
  struct Params : LaggedEkfOptions, GateParams {
    // Stereo station (world origin in the thesis).
    double station_x = 0.0;
    double station_y = 0.0;
    double station_theta = 0.0;
    std::string station_source = "params";
    double diagnostics_period = 1.0;
    // Increments that carry no information (confidence 0, zero motion and covariance: the
    // odometry lost track) are applied as zero motion with this much uncertainty per second.
    double blind_speed = 1.0;
    double blind_yaw_rate = 0.5;
  };

  static constexpr Input<msg::MotionIncrement> kIncrement{
      "increment", "odometry increment dD (m), dtheta (rad) over (previous stamp, stamp]"};
  static constexpr Input<msg::RangeBearing> kFix{
      "fix", "stereo-station range (m) and bearing (rad) at the packet stamp", true};
  static constexpr Input<msg::Pose2D> kStart{
      "start",
      "known start pose (e.g. the dataset's groundtruth): the first packet before any motion or "
      "fix replaces initial_pose; later packets are ignored",
      true};
  static constexpr Output<msg::Pose2D> kPose{
      "pose", "world_T_body after each increment, 3x3 covariance, degraded flag"};
  static constexpr Output<msg::Scalar> kNis{
      "nis", "normalized innovation squared (eq. 6.10) of each gated fix, at the fix stamp"};
  static constexpr Output<msg::Diagnostics> kDiagnostics{
      "diagnostics", "NIS consistency, sigmas, time since fix, rejections"};

  static void declare(Contract<Params>& c);

  explicit EkfNode(const Params& p) : p_(p) {}
  furrow::Status open(Context& ctx) override;
  furrow::Status process(const InputSet& in, OutputSet& out) override;
  furrow::Status close(Context& ctx) override;

  // For tests: the filter (valid after open()).
  const LaggedEkf& filter() const { return *filter_; }

 private:
  furrow::Status on_increment(Timestamp stamp, const msg::MotionIncrement& inc, OutputSet& out);
  furrow::Status on_fix(Timestamp stamp, const msg::RangeBearing& fix, OutputSet& out);
  void on_start(const msg::Pose2D& start);
  void emit_diagnostics(Timestamp stamp, const FusionDiagnostics& d, OutputSet& out);
  // Counts a fix's final outcome and emits its NIS (finite) and a diagnostics packet.
  void report_fix(Timestamp stamp, Status status, double nis, const FusionDiagnostics& d,
                  OutputSet& out);
  void count_fix(Status status);

  Params p_;
  Context* ctx_ = nullptr;
  std::unique_ptr<LaggedEkf> filter_;
  std::shared_ptr<const Gate> gate_;
  bool moved_ = false;    // an increment with motion or a fix reached the filter
  bool started_ = false;  // a `start` packet was used
  bool has_increment_ = false;
  Timestamp last_increment_ = 0;
  StationPose station_;
  bool station_from_message_ = false;
  bool has_diagnostics_stamp_ = false;
  Timestamp last_diagnostics_ = 0;
  bool was_degraded_ = false;
  std::int64_t fixes_ = 0, accepted_ = 0, gate_rejected_ = 0, other_rejected_ = 0;
  std::int64_t replayed_ = 0;
};

}  // namespace furrow::fusion
