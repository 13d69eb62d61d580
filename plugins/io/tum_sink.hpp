#pragma once
// io.tum_sink: writes poses as TUM trajectory lines `t x y z qx qy qz qw` (t in seconds with 9
// decimals, z = 0, yaw quaternion) so evo and `furrow eval` read them. Creates folders; flushes at
// close, also when the graph stops on an error elsewhere.
//
//   - id: traj
//     type: io.tum_sink
//     params: {path: "${out}/trajectory.tum"}
//     inputs: {pose: ekf.pose}
#include <fstream>
#include <string>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"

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
  std::ofstream file_;
  std::int64_t lines_ = 0;
};

}  // namespace furrow::io
