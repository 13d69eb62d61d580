// SPDX-License-Identifier: Apache-2.0
// Bad input through the nodes: no tag, two red objects, saturated images, a pair of different
// sizes, disparity <= 0, NaN pixels. Never a crash, never a range with false confidence.
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "furrow/testing.hpp"
#include "stereo/match_node.hpp"
#include "stereo/range_bearing_node.hpp"
#include "stereo/tag_detect_node.hpp"

namespace furrow::stereo {
namespace {

using furrow::testing::NodeHarness;

// Textured grey-green background with red discs at the given right-image positions; the left
// image shows them shifted by `disparity`.
msg::ImagePair scene(std::vector<std::pair<cv::Point, int>> discs, int disparity = 20,
                     cv::Size size = {640, 480}) {
  cv::Mat bg(size, CV_8UC3);
  cv::randu(bg, cv::Scalar(40, 60, 40), cv::Scalar(110, 140, 110));
  cv::GaussianBlur(bg, bg, cv::Size(3, 3), 0);
  msg::ImagePair p;
  p.right.image = bg.clone();
  p.left.image = bg.clone();
  for (const auto& [c, r] : discs) {
    cv::circle(p.right.image, c, r, cv::Scalar(20, 20, 200), cv::FILLED, cv::LINE_AA);
    cv::circle(p.left.image, c + cv::Point(disparity, 0), r, cv::Scalar(20, 20, 200), cv::FILLED, cv::LINE_AA);
  }
  return p;
}

msg::TagObservation detect(const msg::ImagePair& p, const std::string& params = "") {
  NodeHarness<TagDetectNode> h(params);
  EXPECT_TRUE(h.open());
  h.push(TagDetectNode::kStereo, Packet::make(1, p));
  EXPECT_TRUE(h.run());
  return h.values(TagDetectNode::kTag).at(0);
}

msg::TagObservation match(const msg::ImagePair& p, const msg::TagObservation& t) {
  NodeHarness<MatchNode> h;
  EXPECT_TRUE(h.open());
  h.push(MatchNode::kStereo, Packet::make(1, p));
  h.push(MatchNode::kTagIn, Packet::make(1, t));
  EXPECT_TRUE(h.run());
  const auto v = h.values(MatchNode::kTagOut);
  EXPECT_EQ(v.size(), 1u);
  return v.empty() ? msg::TagObservation{} : v[0];
}

msg::RangeBearing range(const msg::TagObservation& t) {
  NodeHarness<RangeBearingNode> h;
  EXPECT_TRUE(h.open());
  h.push(RangeBearingNode::kTag, Packet::make(1, t));
  EXPECT_TRUE(h.run());
  return h.values(RangeBearingNode::kRange).at(0);
}

void expect_no_false_range(const msg::RangeBearing& r) {
  EXPECT_FALSE(r.valid);
  EXPECT_EQ(r.covariance, Eigen::Matrix2d::Zero());
  EXPECT_TRUE(std::isfinite(r.range) && std::isfinite(r.bearing));
}

TEST(StereoBadInput, SingleDiscIsFoundMatchedAndRanged) {
  const msg::ImagePair p = scene({{{300, 200}, 8}}, 28);
  const auto t = detect(p);
  ASSERT_TRUE(t.found);
  EXPECT_NEAR(t.right_px.x, 300, 0.5);
  EXPECT_GT(t.confidence, 0.9);
  const auto m = match(p, t);
  ASSERT_TRUE(m.found);
  EXPECT_NEAR(m.disparity, 28, 0.3);
  const auto r = range(m);
  ASSERT_TRUE(r.valid);
  EXPECT_NEAR(r.range, 700 * 0.4 / 28, 0.2);
}

TEST(StereoBadInput, NoTag) {
  const msg::ImagePair p = scene({});
  const auto t = detect(p);
  EXPECT_FALSE(t.found);
  EXPECT_EQ(t.confidence, 0.0);
  EXPECT_FALSE(match(p, t).found);
  expect_no_false_range(range(match(p, t)));
}

TEST(StereoBadInput, TwoRedObjectsPickLargestWithLowerConfidence) {
  const double single = detect(scene({{{300, 200}, 10}})).confidence;
  const auto equal = detect(scene({{{150, 200}, 10}, {{450, 300}, 10}}));
  ASSERT_TRUE(equal.found);
  // Equal radii rasterize to areas a few pixels apart, so "about halved", not exactly.
  EXPECT_LE(equal.confidence, 0.55 * single);
  EXPECT_GE(equal.confidence, 0.45 * single);
  const auto unequal = detect(scene({{{150, 200}, 6}, {{450, 300}, 12}}));
  ASSERT_TRUE(unequal.found);
  EXPECT_NEAR(unequal.right_px.x, 450, 1.0);  // rule: the largest blob
  EXPECT_LT(unequal.confidence, single);
  EXPECT_GT(unequal.confidence, equal.confidence);
  // Too many candidates: not found.
  EXPECT_FALSE(detect(scene({{{100, 100}, 6}, {{200, 100}, 6}, {{300, 100}, 6}}), "max_blob_count: 2").found);
}

TEST(StereoBadInput, SaturatedImages) {
  msg::ImagePair white;
  white.left.image = cv::Mat(480, 640, CV_8UC3, cv::Scalar(255, 255, 255));
  white.right.image = white.left.image.clone();
  EXPECT_FALSE(detect(white).found);
  msg::ImagePair red;  // a red wall fills the frame: no tag
  red.left.image = cv::Mat(480, 640, CV_8UC3, cv::Scalar(0, 0, 255));
  red.right.image = red.left.image.clone();
  const auto t = detect(red);
  EXPECT_FALSE(t.found);
  // Even if a tag is claimed on a flat frame, the matcher refuses a textureless template.
  msg::TagObservation claim;
  claim.found = true;
  claim.confidence = 1;
  claim.right_px = {320, 240};
  EXPECT_FALSE(match(white, claim).found);
  expect_no_false_range(range(match(white, claim)));
  msg::ImagePair black;
  black.left.image = cv::Mat(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  black.right.image = black.left.image.clone();
  EXPECT_FALSE(detect(black).found);
}

TEST(StereoBadInput, PairOfDifferentSizesAndEmptyOrGreyImages) {
  msg::ImagePair p = scene({{{300, 200}, 8}});
  cv::resize(p.left.image, p.left.image, cv::Size(320, 240));
  const auto t = detect(p);  // the right image alone is fine
  ASSERT_TRUE(t.found);
  const auto m = match(p, t);
  EXPECT_FALSE(m.found);
  expect_no_false_range(range(m));
  msg::ImagePair empty;
  EXPECT_FALSE(detect(empty).found);
  EXPECT_FALSE(match(empty, t).found);
  msg::ImagePair grey;
  grey.left.image = cv::Mat(480, 640, CV_8UC1, cv::Scalar(90));
  grey.right.image = grey.left.image.clone();
  EXPECT_FALSE(detect(grey).found);
}

TEST(StereoBadInput, TagAtTheBorderOrNotFiniteIsNotMatched) {
  const msg::ImagePair p = scene({{{3, 240}, 8}});
  const auto t = detect(p);
  EXPECT_FALSE(t.found);  // the template would not fit
  msg::TagObservation nan_tag;
  nan_tag.found = true;
  nan_tag.confidence = 1;
  nan_tag.right_px = {std::nan(""), 100};
  EXPECT_FALSE(match(scene({{{300, 200}, 8}}), nan_tag).found);
}

TEST(StereoBadInput, DisparityNotPositiveOrNotFinite) {
  for (double d : {0.0, -4.0, std::nan(""), double(INFINITY)}) {
    msg::TagObservation t;
    t.found = true;
    t.confidence = 1.0;
    t.match_score = 1.0;
    t.right_px = {300, 200};
    t.left_px = {300 + (std::isfinite(d) ? d : 0), 200};
    t.disparity = d;
    expect_no_false_range(range(t));
  }
  // A match that is too far for max_range is rejected too.
  msg::TagObservation far;
  far.found = true;
  far.confidence = 1.0;
  far.match_score = 1.0;
  far.disparity = 1.0;  // 280 m
  expect_no_false_range(range(far));
}

TEST(StereoBadInput, MissingCalibrationFileIsAnErrorNamingTheParameter) {
  NodeHarness<RangeBearingNode> h("calibration: /nonexistent/stereo.yaml");
  const Status s = h.open();
  EXPECT_TRUE(s.is_error());
  EXPECT_NE(s.message().find("calibration"), std::string::npos);
  EXPECT_NE(s.message().find("/nonexistent/stereo.yaml"), std::string::npos);
}


// The predicted-region search gives exactly the whole-image search's observations (bitwise) on a
// tag moving across the image, including past a region side and the image edge, and searches the
// whole image only when needed: once at the start, when the tag jumps out of the region, and
// every full_search_period pairs.
std::vector<msg::TagObservation> detect_sequence(const std::vector<msg::ImagePair>& pairs,
                                                 const std::string& params,
                                                 std::map<std::string, std::int64_t>* counters) {
  NodeHarness<TagDetectNode> h(params);
  EXPECT_TRUE(h.open());
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    h.push(TagDetectNode::kStereo, Packet::make(static_cast<Timestamp>(i + 1), pairs[i]));
  }
  EXPECT_TRUE(h.run());
  if (counters) *counters = h.counters();
  return h.values(TagDetectNode::kTag);
}

std::int64_t counter(const std::map<std::string, std::int64_t>& c, const std::string& name) {
  const auto it = c.find(name);
  return it == c.end() ? 0 : it->second;
}

TEST(TagDetectNode, PredictedSearchGivesTheWholeImageResult) {
  std::vector<msg::ImagePair> pairs;
  cv::Point2d at(100.3, 240.0);
  for (int i = 0; i < 60; ++i) {
    const int r = 9 + (i % 5);  // the disc's size changes too
    if (i == 30) at = cv::Point2d(520.0, 90.0);  // a jump far out of the region: lost, full search
    pairs.push_back(scene({{cv::Point(static_cast<int>(at.x), static_cast<int>(at.y)), r}}));
    at += cv::Point2d(i < 30 ? 7.9 : 3.1, i < 30 ? 2.3 : 12.7);  // the second run leaves the image
  }
  std::map<std::string, std::int64_t> full_c, pred_c;
  const auto full = detect_sequence(pairs, "search: full", &full_c);
  const auto pred = detect_sequence(pairs, "search: predicted\nfull_search_period: 20", &pred_c);
  ASSERT_EQ(full.size(), pairs.size());
  ASSERT_EQ(pred.size(), pairs.size());
  int found = 0;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(pred[i].found, full[i].found);
    EXPECT_EQ(pred[i].confidence, full[i].confidence);
    EXPECT_EQ(pred[i].right_px.x, full[i].right_px.x);
    EXPECT_EQ(pred[i].right_px.y, full[i].right_px.y);
    found += full[i].found;
  }
  EXPECT_GT(found, 40);
  EXPECT_EQ(counter(full_c, "full_searches"), 60);
  // Start, the jump (a region miss), the periodic checks, and the pairs after the tag left the
  // image: far fewer than 60.
  EXPECT_GE(counter(pred_c, "region_misses"), 1);
  EXPECT_LE(counter(pred_c, "full_searches"), 20);
  EXPECT_EQ(counter(pred_c, "not_found"), counter(full_c, "not_found"));
}

TEST(TagDetectNode, PredictedSearchSeesARivalAtTheNextWholeImageSearch) {
  // A second red disc appears far from the tag at pair 5: the whole-image search lowers the
  // confidence at once; the predicted search only at its next whole-image search (period 4), and
  // from then on searches the whole image every pair while the rival is there.
  std::vector<msg::ImagePair> pairs;
  for (int i = 0; i < 12; ++i) {
    std::vector<std::pair<cv::Point, int>> discs{{cv::Point(200 + 3 * i, 200), 12}};
    if (i >= 5) discs.push_back({cv::Point(560, 420), 9});  // smaller: the tag stays the pick
    pairs.push_back(scene(discs));
  }
  std::map<std::string, std::int64_t> pred_c;
  const auto full = detect_sequence(pairs, "search: full", nullptr);
  const auto pred = detect_sequence(pairs, "full_search_period: 4", &pred_c);
  ASSERT_EQ(pred.size(), pairs.size());
  EXPECT_LT(full[5].confidence, pred[5].confidence);
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_TRUE(pred[i].found);
    EXPECT_EQ(pred[i].right_px.x, full[i].right_px.x);
    if (i < 5 || i >= 8) EXPECT_EQ(pred[i].confidence, full[i].confidence);
  }
  EXPECT_EQ(pred[5].confidence, pred[4].confidence);  // not seen yet: inside the period
  EXPECT_GE(counter(pred_c, "full_searches"), 2 + 4);  // pair 0, pair 4 (period) and 8..11
}

}  // namespace
}  // namespace furrow::stereo
