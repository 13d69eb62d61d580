// SPDX-License-Identifier: Apache-2.0
#pragma once
// stereo.tag_detect (thesis 5.3): finds the colour tag (red ball) in the right image of a stereo
// pair: HSV colour filter (hue range wraps through 0 for red), box smoothing, connected blobs, the
// strongest blob (largest, or nearest the previous detection) and the 20 x 20 px template window
// around its centroid. "Not found" is an output (found = false), not an error.
// search: predicted (default) looks first in a region around the last detection (the servo keeps
// the tag there); the whole image is searched when the tag was lost, when the region's result
// could differ from a whole-image search's (something tag-coloured at the region's side), when
// the last whole-image search saw rival blobs, and every full_search_period pairs (counted:
// full_searches, region_misses).
//
// Input  `stereo` ImagePair (BGR, rectified). Output `tag` TagObservation: found, confidence
// (0..1; lowered when a second tag-coloured blob competes), right_px = blob centroid (px).
// left_px / disparity are filled later by stereo.match.
//
//   - id: detect
//     type: stereo.tag_detect
//     params: {hue_min: 345, hue_max: 10, sat_min: 0.8, template_size: 20}
//     inputs: {stereo: camera.stereo}
#include <optional>
#include <string>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "stereo/tag_detector.hpp"

namespace furrow::stereo {

class TagDetectNode : public Node {
 public:
  struct Params {
    double hue_min = 345.0;
    double hue_max = 10.0;
    double sat_min = 0.80;
    double val_min = 0.12;
    double val_max = 1.0;
    int smooth_size = 5;
    double smooth_threshold = 0.5;
    int template_size = 20;
    int min_blob_area = 10;
    double max_blob_fraction = 0.05;
    int max_blob_count = 4;
    std::string selection = "largest";
    double ambiguity_penalty = 0.5;
    std::string position = "centroid";
    std::string search = "predicted";
    int search_margin = 48;
    int full_search_period = 25;
  };
  static constexpr Input<msg::ImagePair> kStereo{"stereo", "rectified BGR stereo pair"};
  static constexpr Output<msg::TagObservation> kTag{
      "tag", "tag in the right image (found, confidence, right_px); same stamp as the pair"};

  static void declare(Contract<Params>& c);
  explicit TagDetectNode(const Params& p);
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;

  static TagDetectorParams detector_params(const Params& p);

 private:
  Params p_;
  TagDetector detector_;
  Context* ctx_ = nullptr;
  std::optional<cv::Point2d> previous_;
  // Predicted search: the last whole-image search found exactly one candidate, and where the tag
  // was in the last pair; pairs since the last whole-image search.
  std::optional<cv::Rect> last_box_;
  bool single_candidate_ = false;
  int since_full_ = 0;
};

}  // namespace furrow::stereo
