// SPDX-License-Identifier: Apache-2.0
// The parameters that give the thesis's own stereo processing (graphs/thesis_method_field_test.yaml):
// the tag at Pmax, a fixed 20x20 template, the pan angle as commanded.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "furrow/testing.hpp"
#include "stereo/match_node.hpp"
#include "stereo/range_bearing_node.hpp"
#include "stereo/tag_detect_node.hpp"

namespace furrow::stereo {
namespace {

using furrow::testing::NodeHarness;

// A red disc of radius r at `c` in the right image, `disparity` further right in the left one, on
// a textured background.
msg::ImagePair disc_pair(cv::Point2d c, int r, int disparity) {
  cv::Mat bg(480, 640, CV_8UC3);
  cv::randu(bg, cv::Scalar(40, 60, 40), cv::Scalar(110, 140, 110));
  cv::GaussianBlur(bg, bg, cv::Size(3, 3), 0);
  msg::ImagePair p;
  p.right.image = bg.clone();
  p.left.image = bg.clone();
  cv::circle(p.right.image, cv::Point(c), r, cv::Scalar(20, 20, 200), cv::FILLED);
  cv::circle(p.left.image, cv::Point(c) + cv::Point(disparity, 0), r, cv::Scalar(20, 20, 200),
             cv::FILLED);
  return p;
}

msg::TagObservation detect(const msg::ImagePair& p, const std::string& params) {
  NodeHarness<TagDetectNode> h(params);
  EXPECT_TRUE(h.open());
  h.push(TagDetectNode::kStereo, Packet::make(1, p));
  EXPECT_TRUE(h.run());
  return h.values(TagDetectNode::kTag).at(0);
}

// Pmax is the first maximum of the smoothed mask in raster order: the top-left of the disc's
// plateau, whole pixels; the centroid is the disc's centre.
TEST(StereoThesisParams, PeakPositionIsThePlateausFirstPixel) {
  const msg::ImagePair p = disc_pair({320, 240}, 25, 30);
  const msg::TagObservation c = detect(p, "position: centroid");
  const msg::TagObservation k = detect(p, "position: peak");
  ASSERT_TRUE(c.found && k.found);
  EXPECT_NEAR(c.right_px.x, 320, 0.5);
  EXPECT_NEAR(c.right_px.y, 240, 0.5);
  EXPECT_LT(k.right_px.y, 240 - 15);  // near the top of the disc
  EXPECT_EQ(k.right_px.x, std::round(k.right_px.x));
  EXPECT_EQ(k.right_px.y, std::round(k.right_px.y));
}

// With grow_template off a large tag is matched with the 20x20 template alone: inside a 70 px
// uniform disc that template is flat and refused; grown, it holds the disc's outline.
TEST(StereoThesisParams, FixedTemplateInsideALargeTagIsFlat) {
  const msg::ImagePair p = disc_pair({320, 240}, 35, 40);
  const msg::TagObservation t = detect(p, "");
  ASSERT_TRUE(t.found);
  auto run_match = [&](const std::string& params) {
    NodeHarness<MatchNode> h(params);
    EXPECT_TRUE(h.open());
    h.push(MatchNode::kStereo, Packet::make(1, p));
    h.push(MatchNode::kTagIn, Packet::make(1, t));
    EXPECT_TRUE(h.run());
    return h.values(MatchNode::kTagOut).at(0);
  };
  const msg::TagObservation grown = run_match("refine_centroid: false");
  ASSERT_TRUE(grown.found);
  EXPECT_NEAR(grown.disparity, 40, 0.5);
  const msg::TagObservation fixed = run_match("{refine_centroid: false, grow_template: false}");
  EXPECT_FALSE(fixed.found);
}

// pan: commanded takes the servo packet's target, applied (default) the angle it reached.
TEST(StereoThesisParams, PanAngleCommandedOrApplied) {
  msg::TagObservation t;
  t.found = true;
  t.confidence = 1;
  t.match_score = 1;
  t.right_px = {305.5, 239.5};  // symmetric about cx: the tag on the rig's axis (x = 0)
  t.left_px = {333.5, 239.5};
  t.disparity = 28;
  msg::ServoCommand s;
  s.pan_angle = -0.5;
  s.applied_pan_angle = -0.7;
  auto bearing = [&](const std::string& params) {
    NodeHarness<RangeBearingNode> h(params);
    EXPECT_TRUE(h.open());
    h.push(RangeBearingNode::kServo, Packet::make(1, s));
    h.push(RangeBearingNode::kTag, Packet::make(1, t));
    EXPECT_TRUE(h.run());
    return h.values(RangeBearingNode::kRange).at(0).bearing;
  };
  // The tag on the optical axis: bearing = pan + 90 deg (eq. 5.13, pan 0 looks along +y).
  EXPECT_NEAR(bearing(""), -0.7 + M_PI / 2, 1e-9);
  EXPECT_NEAR(bearing("pan: commanded"), -0.5 + M_PI / 2, 1e-9);
}

}  // namespace
}  // namespace furrow::stereo
