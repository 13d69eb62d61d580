// SPDX-License-Identifier: Apache-2.0
#pragma once
// Helpers for the simulated stereo station tests: renders of the red ball (furrow_sim_render) as
// ImagePair packets, and the stereo nodes chained through single-node harnesses.
#include <cmath>
#include <memory>
#include <optional>

#include <Eigen/Core>

#include "furrow/messages.hpp"
#include "furrow/testing.hpp"
#include "sim/render/stereo_station.hpp"
#include "stereo/match_node.hpp"
#include "stereo/range_bearing_node.hpp"
#include "stereo/tag_detect_node.hpp"

namespace furrow::stereo::test {

inline const sim::StereoStation& station() {
  static const sim::StereoStation s;  // builds the ground texture once
  return s;
}

// The tractor placed so that its ball is at world (x, y).
inline sim::StationFrame frame_with_ball_at(double x, double y, double heading, double pan,
                                            std::int64_t index) {
  sim::StationFrame f;
  f.index = index;
  f.time_s = 0.2 * static_cast<double>(index);
  f.pan_rad = pan;
  const Eigen::Vector3d b = station().ball().position_body;
  // world_T_body * b = (x, y, .): the body origin is the ball minus the rotated mast offset.
  const double c = std::cos(heading), s = std::sin(heading);
  f.world_T_body = sim::world_T_body_from_planar(x - (c * b.x() - s * b.y()), y - (s * b.x() + c * b.y()), heading);
  return f;
}

inline msg::ImagePair render_pair(const sim::StationFrame& f) {
  const sim::StereoImages im = station().render(f);
  msg::ImagePair p;
  p.left.camera = "left";
  p.right.camera = "right";
  p.left.index = p.right.index = f.index;
  p.left.image = im.left;
  p.right.image = im.right;
  return p;
}

// tag_detect -> match -> range_bearing, one harness per node, one call per pair.
class StationPipeline {
 public:
  explicit StationPipeline(const std::string& detect_params = "", const std::string& match_params = "",
                           const std::string& range_params = "")
      : detect_(detect_params), match_(match_params), range_(range_params) {
    ok_ = detect_.open() && match_.open() && range_.open();
  }
  bool ok() const { return ok_; }

  struct Out {
    msg::TagObservation detected, matched;
    msg::RangeBearing range;
  };
  Out run(Timestamp stamp, const msg::ImagePair& pair, double pan) {
    Out o;
    const Packet pp = Packet::make(stamp, pair);
    detect_.push(TagDetectNode::kStereo, pp);
    detect_.run();
    o.detected = detect_.values(TagDetectNode::kTag).back();
    match_.push(MatchNode::kStereo, pp);
    match_.push(MatchNode::kTagIn, Packet::make(stamp, o.detected));
    match_.run();
    o.matched = match_.values(MatchNode::kTagOut).back();
    range_.push(RangeBearingNode::kServo, Packet::make(stamp - 1, msg::ServoCommand{pan, pan}));
    range_.push(RangeBearingNode::kTag, Packet::make(stamp, o.matched));
    range_.run();
    o.range = range_.values(RangeBearingNode::kRange).back();
    return o;
  }
  furrow::testing::NodeHarness<TagDetectNode>& detect() { return detect_; }
  furrow::testing::NodeHarness<MatchNode>& match() { return match_; }
  furrow::testing::NodeHarness<RangeBearingNode>& range() { return range_; }

 private:
  furrow::testing::NodeHarness<TagDetectNode> detect_;
  furrow::testing::NodeHarness<MatchNode> match_;
  furrow::testing::NodeHarness<RangeBearingNode> range_;
  bool ok_ = false;
};

}  // namespace furrow::stereo::test
