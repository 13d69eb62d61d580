// SPDX-License-Identifier: Apache-2.0
#pragma once
// io.tum_sink: writes poses as TUM trajectory lines `t x y z qx qy qz qw` (t in seconds with 9
// decimals, z = 0, yaw quaternion) so evo and `furrow eval` read them. Creates folders. Written
// through furrow::OutputFile: `<path>.partial` while running (whole lines on disk within a
// fraction of a second), renamed to `<path>` when the run ends well; a failed run keeps the
// .partial and leaves an earlier `<path>` alone (docs/graph_yaml.md, "Output files").
//
//   - id: traj
//     type: io.tum_sink
//     params: {path: "${out}/trajectory.tum"}
//     inputs: {pose: ekf.pose}
#include <string>

#include "furrow/msg/estimate.hpp"
#include "furrow/node.hpp"
#include "furrow/output_file.hpp"

namespace furrow::io {

class TumSink : public Node {
 public:
  struct Params {
    std::string path;
    bool header = false;
  };
  static constexpr Input<msg::Pose2D> kPose{"pose", "world_T_body to write"};

  static void declare(Contract<Params>& c);
  explicit TumSink(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;
  Status close(Context& ctx) override;

 private:
  Params p_;
  OutputFile file_;
};

}  // namespace furrow::io
