// SPDX-License-Identifier: Apache-2.0
#include "stereo/tag_detect_node.hpp"

#include <algorithm>

#include "furrow/plugin.hpp"

namespace furrow::stereo {

void TagDetectNode::declare(Contract<Params>& c) {
  c.summary("Finds the colour tag (red ball) in the right image: HSV filter, smoothing, strongest blob")
      .description(
          "Thesis 5.3 steps 2-5: colour filter, smoothing, strongest point, 20x20 template. Blobs "
          "smaller than min_blob_area or larger than max_blob_fraction of the image are ignored; "
          "with several candidates the `selection` rule picks one and the confidence is multiplied "
          "by 1 - ambiguity_penalty * (rival area / chosen area). More than max_blob_count "
          "candidates, no candidate, a grey image or a template window that does not fit give "
          "found = false (counted as not_found).")
      .thesis("5.3")
      .example(
          "- id: detect\n  type: stereo.tag_detect\n  params: {hue_min: 345, hue_max: 10}\n"
          "  inputs: {stereo: camera.stereo}");
  c.input(kStereo);
  c.output(kTag);
  c.param(&Params::hue_min, "hue_min", "lower hue of the tag colour; hue_min > hue_max wraps through 0 (red)")
      .unit("deg").range(0, 360);
  c.param(&Params::hue_max, "hue_max", "upper hue of the tag colour").unit("deg").range(0, 360);
  c.param(&Params::sat_min, "sat_min", "minimum HSV saturation").range(0, 1);
  c.param(&Params::val_min, "val_min", "minimum HSV value (brightness); shadowed tag pixels fall below")
      .range(0, 1);
  c.param(&Params::val_max, "val_max", "maximum HSV value").range(0, 1);
  c.param(&Params::smooth_size, "smooth_size", "box filter size on the colour mask (odd; 1 = off)")
      .unit("px").range(1, 31);
  c.param(&Params::smooth_threshold, "smooth_threshold",
          "share of a smoothing window that must be tag-coloured for the pixel to stay")
      .range(0.05, 1);
  c.param(&Params::template_size, "template_size",
          "side of the square template window around the tag (thesis: 20); the tag must fit")
      .unit("px").range(5, 200);
  c.param(&Params::min_blob_area, "min_blob_area", "smaller blobs are noise").unit("px").range(1, 1e6);
  c.param(&Params::max_blob_fraction, "max_blob_fraction",
          "blobs covering more than this share of the image are not a tag (red wall, saturated frame)")
      .range(1e-5, 1);
  c.param(&Params::max_blob_count, "max_blob_count",
          "more candidate blobs than this: too ambiguous, found = false").range(1, 1000);
  c.param(&Params::selection, "selection",
          "which blob: largest, or nearest the previous detection (falls back to largest)")
      .choices({"largest", "nearest"});
  c.param(&Params::ambiguity_penalty, "ambiguity_penalty",
          "confidence loss when a rival blob is as large as the chosen one").range(0, 1);
  c.param(&Params::position, "position",
          "where the tag is: centroid (sub-pixel mean of the blob) or peak (the thesis' Pmax, the "
          "first maximum of the smoothed mask, whole pixels)")
      .choices({"centroid", "peak"});
  c.param(&Params::search, "search",
          "where to look: predicted (a region around the last detection first, the whole image "
          "when the tag is lost, the region's result is not certain or rivals were seen) or full "
          "(the whole image every pair)")
      .choices({"predicted", "full"});
  c.param(&Params::search_margin, "search_margin",
          "predicted search: the region is the last blob's box grown by this much on each side "
          "(at least the blob's own size)")
      .unit("px").range(4, 10000);
  c.param(&Params::full_search_period, "full_search_period",
          "predicted search: the whole image at least every this many pairs, so that a rival blob "
          "appearing outside the region lowers the confidence (0 = only when needed)")
      .unit("pairs").range(0, 1e6);
}

TagDetectorParams TagDetectNode::detector_params(const Params& p) {
  TagDetectorParams d;
  d.colour.hue_min_deg = p.hue_min;
  d.colour.hue_max_deg = p.hue_max;
  d.colour.sat_min = p.sat_min;
  d.colour.val_min = p.val_min;
  d.colour.val_max = p.val_max;
  d.smooth_size = p.smooth_size;
  d.smooth_threshold = p.smooth_threshold;
  d.min_blob_area = p.min_blob_area;
  d.max_blob_fraction = p.max_blob_fraction;
  d.max_blob_count = p.max_blob_count;
  d.selection = p.selection == "nearest" ? BlobSelection::kNearest : BlobSelection::kLargest;
  d.ambiguity_penalty = p.ambiguity_penalty;
  return d;
}

TagDetectNode::TagDetectNode(const Params& p) : p_(p), detector_(detector_params(p)) {}

Status TagDetectNode::open(Context& ctx) {
  ctx_ = &ctx;
  if (p_.smooth_size % 2 == 0) return Status::error("parameter smooth_size must be odd");
  return Status::ok();
}

Status TagDetectNode::process(const InputSet& in, OutputSet& out) {
  const msg::ImagePair* pair = in.get(kStereo);
  msg::TagObservation tag;
  TagDetection d;
  if (pair) {
    const cv::Mat& image = pair->right.image;
    bool done = false;
    const bool due = p_.full_search_period > 0 && since_full_ + 1 >= p_.full_search_period;
    if (p_.search == "predicted" && last_box_ && single_candidate_ && !due) {
      const cv::Rect& b = *last_box_;
      const int m = std::max(p_.search_margin, std::max(b.width, b.height));
      const cv::Rect region(b.x - m, b.y - m, b.width + 2 * m, b.height + 2 * m);
      d = detector_.detect_in(image, region, previous_);
      // A region result is used only when it is certainly the whole image's one (apart from
      // blobs outside the region) and still a single candidate.
      done = d.found && !d.region_edge_contact && d.candidates == 1;
      if (!done) ctx_->count("region_misses");
    }
    if (done) {
      ++since_full_;
    } else {
      d = detector_.detect(image, previous_);
      ctx_->count("full_searches");
      since_full_ = 0;
      single_candidate_ = d.found && d.candidates == 1;
    }
    if (d.found) {
      last_box_ = d.box;
    } else {
      last_box_.reset();
    }
  }
  if (d.found) {
    const cv::Point2d at = p_.position == "peak" ? cv::Point2d(d.peak.x, d.peak.y) : d.center;
    if (template_window(pair->right.image.size(), at, p_.template_size).area() == 0) {
      ctx_->count("template_outside");
    } else {
      tag.found = true;
      tag.confidence = d.confidence;
      tag.right_px = at;
      previous_ = d.center;
      if (d.candidates > 1) ctx_->count("ambiguous");
    }
  }
  if (!tag.found) ctx_->count("not_found");
  out.emit(kTag, in.stamp(), tag);
  return Status::ok();
}

}  // namespace furrow::stereo

FURROW_REGISTER_NODE(furrow::stereo::TagDetectNode, "stereo.tag_detect")
