// SPDX-License-Identifier: Apache-2.0
#pragma once
// stereo.match (thesis 5.3, eq. 5.7-5.12): matches the template around the detected tag (right
// image) along the same scan line of the left image with normalized cross-correlation (on the
// colour-filtered "redness" image by default, or on intensity), checks
// the scan line (|row offset| <= row_tolerance, eq. 5.8), refines the peak to sub-pixel with a
// parabola and reports the disparity d = x_left - x_right. Optionally the disparity is refined on
// the tag-coloured blob centroids of both images (more precise than NCC on a small far ball,
// whose template is mostly background at another depth).
//
// Inputs (sync: equal stamps) `stereo` ImagePair (rectified) and `tag` TagObservation from
// stereo.tag_detect. Output `tag` TagObservation with left_px, disparity (px), match_score (NCC)
// and confidence = detection confidence * NCC; found = false when no match passes the checks.
//
//   - id: match
//     type: stereo.match
//     params: {max_disparity: 160, row_tolerance: 1, refine_centroid: true}
//     inputs: {stereo: camera.stereo, tag: detect.tag}
#include <string>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "stereo/scanline_matcher.hpp"
#include "stereo/tag_detector.hpp"

namespace furrow::stereo {

class MatchNode : public Node {
 public:
  struct Params {
    int template_size = 20;
    double min_disparity = 1.0;
    double max_disparity = 160.0;
    int row_tolerance = 1;
    int row_margin = 2;
    double min_score = 0.6;
    double min_template_stddev = 2.0;
    bool subpixel = true;
    std::string feature = "redness";
    bool refine_centroid = true;
    double refine_max_shift = 3.0;
    bool grow_template = true;
    double hue_min = 345.0;
    double hue_max = 10.0;
    double sat_min = 0.80;
    double val_min = 0.12;
  };
  static constexpr Input<msg::ImagePair> kStereo{"stereo", "rectified stereo pair"};
  static constexpr Input<msg::TagObservation> kTagIn{"tag", "detected tag (right_px) of the same pair"};
  static constexpr Output<msg::TagObservation> kTagOut{
      "tag", "tag with left_px, disparity (px) and match_score"};

  static void declare(Contract<Params>& c);
  explicit MatchNode(const Params& p);
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

  // The full correspondence step on one pair (also used by the benchmark).
  static msg::TagObservation match(const Params& p, const TagDetector& colour,
                                   const msg::ImagePair& pair, const msg::TagObservation& tag,
                                   std::string* reason = nullptr);
  static ScanlineMatchParams matcher_params(const Params& p);
  static TagDetectorParams colour_params(const Params& p);

 private:
  Params p_;
  TagDetector colour_;
  Context* ctx_ = nullptr;
};

}  // namespace furrow::stereo
