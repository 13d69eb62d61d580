// SPDX-License-Identifier: Apache-2.0
#pragma once
// control.cross_track: scores how well a pose stream keeps to the planned passes (thesis 7.1's
// tilling pattern; issue #9): the cross-track error of each pose against the pass the controller
// is on, and at the end its RMS and maximum over all pass poses.
//
// Inputs (policy sync: one call per pose that has the controller's segment at the same stamp):
// `pose` (Pose2D: the ground truth to measure the real error, or the EKF pose for what the
// controller saw) and `segment` (Scalar, control.path_follower's `segment`). The node plans the
// same path from the same parameters as the follower (give both the same ${vars}). Output
// `cross_track` (Scalar, m, + = left of the pass) for poses on a pass; at close a one-line summary
// on stderr and, with `summary_path`, a YAML file (passes_rms_m, passes_max_m, pass_samples,
// per-pass RMS, completed: whether the controller reported the end of the path).
//
//   - id: cross_track_true
//     type: control.cross_track
//     params: {passes: 3, pass_length: 8, summary_path: "${out}/cross_track_true.yaml"}
//     inputs: {pose: tiller.groundtruth, segment: controller.segment}
#include <string>
#include <vector>

#include "control/follower.hpp"
#include "control/path_params.hpp"
#include "furrow/msg/estimate.hpp"
#include "furrow/node.hpp"

namespace furrow::control {

// Running RMS / max of the cross-track error per pass and over all passes.
struct CrossTrackStats {
  explicit CrossTrackStats(int passes = 0) : sum2(passes, 0.0), count(passes, 0) {}
  void add(int pass, double error);
  double rms() const;
  double rms(int pass) const;
  double max_abs = 0.0;
  std::int64_t samples = 0;
  double total_sum2 = 0.0;
  std::vector<double> sum2;
  std::vector<std::int64_t> count;
};

class CrossTrackNode : public Node {
 public:
  struct Params : PathParams {
    std::string summary_path;
  };
  static constexpr Input<msg::Pose2D> kPose{"pose", "pose to score (ground truth or estimate)"};
  static constexpr Input<msg::Scalar> kSegment{"segment",
                                               "control.path_follower's current segment"};
  static constexpr Output<msg::Scalar> kCrossTrack{"cross_track",
                                                   "m, + = left of the pass, poses on passes only"};

  static void declare(Contract<Params>& c);
  explicit CrossTrackNode(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;
  Status close(Context& ctx) override;

 private:
  Params p_;
  Path path_;
  CrossTrackStats stats_;
  bool completed_ = false;
  std::string summary_file_;
};

}  // namespace furrow::control
