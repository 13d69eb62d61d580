// SPDX-License-Identifier: Apache-2.0
#include "stereo/match_node.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "furrow/plugin.hpp"

namespace furrow::stereo {

void MatchNode::declare(Contract<Params>& c) {
  c.summary("Matches the tag template along the scan line of the left image: NCC, sub-pixel disparity")
      .description(
          "Thesis 5.3 steps 6-8 and eq. 5.7-5.12. The template (template_size^2 around right_px, "
          "grown to the tag's blob plus 8 px when the tag is larger, i.e. near) is correlated on "
          "`feature` and searched in the left image for d in [min_disparity, max_disparity] over "
          "+-(row_tolerance + row_margin) rows; a best match more than row_tolerance rows off "
          "fails the scan-line check. With refine_centroid the disparity becomes the difference of "
          "the tag-coloured blob centroids around both matched windows, if that moves it by at "
          "most refine_max_shift px. Failures give found = false, counted by reason.")
      .thesis("5.3, eq. 5.7-5.12")
      .input_policy(InputPolicy::kSync)
      .example(
          "- id: match\n  type: stereo.match\n  params: {max_disparity: 160}\n"
          "  inputs: {stereo: camera.stereo, tag: detect.tag}");
  c.input(kStereo);
  c.input(kTagIn);
  c.output(kTagOut);
  c.param(&Params::template_size, "template_size", "side of the square template (thesis: 20)")
      .unit("px").range(5, 200);
  c.param(&Params::min_disparity, "min_disparity", "smallest disparity searched (farthest range)")
      .unit("px").range(0, 2000);
  c.param(&Params::max_disparity, "max_disparity", "largest disparity searched (nearest range)")
      .unit("px").range(1, 2000);
  c.param(&Params::row_tolerance, "row_tolerance",
          "scan-line check: accepted row offset of the match (rectified pair: 0-1)").unit("px").range(0, 50);
  c.param(&Params::row_margin, "row_margin",
          "rows searched beyond row_tolerance to detect a failed scan-line check").unit("px").range(0, 50);
  c.param(&Params::min_score, "min_score", "minimum normalized cross-correlation").range(-1, 1);
  c.param(&Params::min_template_stddev, "min_template_stddev",
          "templates flatter than this (grey levels) are not matched").unit("DN").range(0, 255);
  c.param(&Params::subpixel, "subpixel", "parabola fit of the correlation peak");
  c.param(&Params::feature, "feature",
          "what is correlated: redness = max(0, R - max(G, B)) (the colour-filtered image; a far "
          "ball's template is mostly background otherwise), or intensity")
      .choices({"redness", "intensity"});
  c.param(&Params::refine_centroid, "refine_centroid",
          "refine the disparity on the tag-coloured blob centroids of both images");
  c.param(&Params::grow_template, "grow_template",
          "a tag larger than the template grows the template to the tag plus 8 px (false: always "
          "template_size, as the thesis)");
  c.param(&Params::refine_max_shift, "refine_max_shift",
          "largest change of disparity the centroid refinement may make").unit("px").range(0, 50);
  c.param(&Params::hue_min, "hue_min", "tag colour for the template size and the refinement (keep equal to tag_detect)")
      .unit("deg").range(0, 360);
  c.param(&Params::hue_max, "hue_max", "tag colour for the refinement").unit("deg").range(0, 360);
  c.param(&Params::sat_min, "sat_min", "tag colour for the refinement").range(0, 1);
  c.param(&Params::val_min, "val_min", "tag colour for the refinement").range(0, 1);
}

ScanlineMatchParams MatchNode::matcher_params(const Params& p) {
  ScanlineMatchParams m;
  m.template_width = m.template_height = p.template_size;
  m.min_disparity = p.min_disparity;
  m.max_disparity = p.max_disparity;
  m.row_tolerance = p.row_tolerance;
  m.row_margin = p.row_margin;
  m.min_score = p.min_score;
  m.min_template_stddev = p.min_template_stddev;
  m.subpixel = p.subpixel;
  m.feature = p.feature == "intensity" ? MatchFeature::kIntensity : MatchFeature::kRedness;
  return m;
}

TagDetectorParams MatchNode::colour_params(const Params& p) {
  TagDetectorParams d;
  d.colour.hue_min_deg = p.hue_min;
  d.colour.hue_max_deg = p.hue_max;
  d.colour.sat_min = p.sat_min;
  d.colour.val_min = p.val_min;
  d.smooth_size = 3;
  d.min_blob_area = 3;
  d.max_blob_fraction = 1.0;
  return d;
}

MatchNode::MatchNode(const Params& p) : p_(p), colour_(colour_params(p)) {}

Status MatchNode::open(Context& ctx) {
  ctx_ = &ctx;
  if (p_.max_disparity < p_.min_disparity) {
    return Status::error("parameter max_disparity (" + std::to_string(p_.max_disparity) +
                         ") is below min_disparity (" + std::to_string(p_.min_disparity) + ")");
  }
  return Status::ok();
}

msg::TagObservation MatchNode::match(const Params& p, const TagDetector& colour_detector,
                                     const msg::ImagePair& pair, const msg::TagObservation& tag,
                                     std::string* reason) {
  msg::TagObservation o = tag;
  o.found = false;
  o.disparity = 0.0;
  o.match_score = 0.0;
  const auto fail = [&](const char* why) {
    if (reason) *reason = why;
    o.confidence = 0.0;
    return o;
  };
  if (!tag.found) return fail("no_tag");
  const cv::Mat& left = pair.left.image;
  const cv::Mat& right = pair.right.image;
  const TagDetector& colour = colour_detector;
  if (left.empty() || right.empty() || left.size() != right.size() || left.type() != right.type() ||
      (p.feature != "intensity" && left.type() != CV_8UC3)) {
    return fail("bad_pair");
  }
  // The tag's blob in the right image, in a window that grows until the blob fits in it.
  const bool is_bgr = left.type() == CV_8UC3;
  const auto window = [](cv::Point2d c, int half) {
    return cv::Rect(static_cast<int>(std::lround(c.x)) - half, static_cast<int>(std::lround(c.y)) - half,
                    2 * half + 1, 2 * half + 1);
  };
  const auto fitted_blob = [&](const cv::Mat& img, cv::Point2d c, int& half) {
    std::optional<TagDetector::RoiBlob> b;
    for (half = p.template_size / 2 + 4; half <= 128; half *= 2) {
      b = colour.blob_in(img, window(c, half));
      if (!b || !b->touches_border) return b;
    }
    return std::optional<TagDetector::RoiBlob>{};
  };
  int half_r = 0;
  const auto blob_r = is_bgr && std::isfinite(tag.right_px.x) && std::isfinite(tag.right_px.y)
                          ? fitted_blob(right, tag.right_px, half_r)
                          : std::nullopt;
  // A near tag is larger than the template: the template grows to the blob plus a margin, so it
  // holds the tag's outline rather than a patch of smooth shading.
  ScanlineMatchParams mp = matcher_params(p);
  if (blob_r && p.grow_template) {
    // Largest side that still fits around right_px (the window must lie inside the image).
    const double room = std::min({tag.right_px.x, right.cols - 1 - tag.right_px.x, tag.right_px.y,
                                  right.rows - 1 - tag.right_px.y});
    const int fit = std::max(0, 2 * static_cast<int>(std::floor(room)) - 1);
    const int side = std::min({2 * half_r + 1, blob_r->extent + 8, fit, 161});
    mp.template_width = mp.template_height = std::max(p.template_size, side);
  }
  const ScanlineMatch m = match_along_scanline(left, right, tag.right_px, TemplateSide::kRight, mp);
  if (!m.valid) return fail(m.score < p.min_score ? "low_score" : "no_match");
  double disparity = m.disparity;
  cv::Point2d left_px(tag.right_px.x + disparity, tag.right_px.y + m.row_offset);
  if (p.refine_centroid && blob_r) {
    const TagDetector::RoiBlob br = *blob_r;
    // Blob centroid around the match in the left image; the shift from the right centroid is the
    // disparity when it agrees with the correlation peak.
    int half_l = 0;
    const auto blob_l = fitted_blob(left, left_px, half_l);
    if (blob_l) {
      const double d = blob_l->centroid.x - br.centroid.x;
      if (std::isfinite(d) && std::abs(d - disparity) <= p.refine_max_shift &&
          std::abs((blob_l->centroid.y - br.centroid.y) - m.row_offset) <= p.refine_max_shift) {
        disparity = d;
        left_px = blob_l->centroid;
        o.right_px = br.centroid;
      }
    }
  }
  if (!std::isfinite(disparity)) return fail("no_match");
  o.found = true;
  o.left_px = left_px;
  o.disparity = disparity;
  o.match_score = m.score;
  o.confidence = std::clamp(tag.confidence * std::max(0.0, m.score), 0.0, 1.0);
  return o;
}

Status MatchNode::process(const InputSet& in, OutputSet& out) {
  const msg::ImagePair* pair = in.get(kStereo);
  const msg::TagObservation* tag = in.get(kTagIn);
  msg::TagObservation o;
  std::string reason;
  if (pair && tag) {
    o = match(p_, colour_, *pair, *tag, &reason);
  } else {
    reason = "missing_input";
  }
  if (!o.found) ctx_->count(reason.empty() ? "no_match" : reason);
  out.emit(kTagOut, in.stamp(), o);
  return Status::ok();
}

}  // namespace furrow::stereo

FURROW_REGISTER_NODE(furrow::stereo::MatchNode, "stereo.match")
