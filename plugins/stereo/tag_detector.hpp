// SPDX-License-Identifier: Apache-2.0
#pragma once
// Colour-tag detection for the stereo station (thesis 5.3): colour filter for the tag colour in
// HSV, smoothing, the strongest blob of the smoothed mask, and the template window around it.
//
// The thesis takes "the point Pmax with maximum intensity of the smoothed image on the right
// image" and assumes no other object has the tag's colour. A real field has red-ish clutter (rust,
// autumn leaves, flowers), so this detector keeps the thesis' steps but looks at connected blobs of
// the smoothed mask: tiny blobs (noise) and huge ones (a red wall, a saturated frame) are dropped,
// and when several blobs remain the choice follows a documented rule and lowers the confidence.
//
// No framework types. Thread safety: detect() is const and reentrant.
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace furrow::stereo {

// Hue in degrees [0, 360); when hue_min > hue_max the range wraps through 0 (red: 345 .. 10).
// Saturation and value in [0, 1].
struct HsvRange {
  double hue_min_deg = 345.0;
  double hue_max_deg = 10.0;
  double sat_min = 0.80;
  double val_min = 0.12;
  double val_max = 1.0;
  bool wraps() const { return hue_min_deg > hue_max_deg; }
};

enum class BlobSelection {
  kLargest,  // the blob with the largest area
  kNearest,  // the blob nearest the previous detection (falls back to kLargest without one)
};

struct TagDetectorParams {
  HsvRange colour;
  int smooth_size = 5;          // odd box-filter size applied to the colour mask, px
  double smooth_threshold = 0.5;  // share of a smoothing window that must pass the colour filter
  int min_blob_area = 10;       // px, after smoothing; smaller blobs are noise
  double max_blob_fraction = 0.05;  // blobs covering more of the image are not a tag (red wall)
  int max_blob_count = 4;       // more candidate blobs than this: the scene is too ambiguous
  BlobSelection selection = BlobSelection::kLargest;
  // Confidence with a competing blob: multiplied by 1 - ambiguity_penalty * area2 / area1, so two
  // equally large red objects give (1 - penalty) of the single-blob confidence.
  double ambiguity_penalty = 0.5;
};

struct Blob {
  cv::Point2d centroid;  // px, mean of the blob's mask pixels
  cv::Point peak;        // px, maximum of the smoothed mask inside the blob (the thesis' Pmax)
  cv::Rect box;
  int area = 0;
};

struct TagDetection {
  bool found = false;
  cv::Point2d center;  // px: blob centroid (sub-pixel); the template is centred here
  cv::Point peak;      // px: thesis' Pmax
  double confidence = 0.0;  // 0..1
  int area = 0;             // px of the chosen blob
  int candidates = 0;       // blobs that passed the size filter
  cv::Rect box;             // px: bounding box of the chosen blob (full-image coordinates)
  // Searched inside a region only: something tag-coloured comes within the smoothing reach of a
  // region side that is not the image's own edge, so a blob may be cut or differ from a
  // whole-image search's; the caller should search the whole image instead.
  bool region_edge_contact = false;
  std::string reason;       // why not found ("" when found)
};

// Binary mask (CV_8UC1, 0/255) of the pixels inside `range`. Precondition: bgr is CV_8UC3.
cv::Mat colour_mask(const cv::Mat& bgr, const HsvRange& range);

class TagDetector {
 public:
  explicit TagDetector(TagDetectorParams params = {});

  // Finds the tag in a BGR image (CV_8UC3). Other types or an empty image: found = false with a
  // reason, never an exception. `previous` is the last detection for BlobSelection::kNearest.
  TagDetection detect(const cv::Mat& bgr, std::optional<cv::Point2d> previous = {}) const;
  // The same inside `region` (clipped to the image; empty = the whole image). Blobs found there,
  // away from the region's inner sides (region_edge_contact false), have the same pixels, area,
  // centroid and peak as in a whole-image search; only blobs outside the region are not seen.
  TagDetection detect_in(const cv::Mat& bgr, const cv::Rect& region,
                         std::optional<cv::Point2d> previous = {}) const;

  // All blobs passing the size filters, largest first (for tests and the match refinement).
  // With a roi inside the image and region_edge_contact given: set when a tag-coloured pixel of
  // the smoothed mask lies within the smoothing reach of a side of the roi that is not the image's
  // edge (then a blob may differ from the whole-image search's); false means every blob returned
  // is exactly the one a whole-image search finds (centroids are then summed in image
  // coordinates, so they are the same bits too).
  std::vector<Blob> blobs(const cv::Mat& bgr, const cv::Rect& roi = cv::Rect(),
                          bool* region_edge_contact = nullptr) const;

  // The largest tag-coloured blob inside `roi` (clipped to the image); nullopt if none.
  // touches_border: the blob reaches the edge of the roi, so its centroid is biased.
  struct RoiBlob {
    cv::Point2d centroid;
    int area = 0;
    int extent = 0;  // px, larger side of the blob's bounding box
    bool touches_border = false;
  };
  std::optional<RoiBlob> blob_in(const cv::Mat& bgr, const cv::Rect& roi) const;

  const TagDetectorParams& params() const { return params_; }

 private:
  TagDetectorParams params_;
};

// The template window of `size` x `size` px centred on `center` (rounded), clipped to the image;
// empty when it would not fit entirely.
cv::Rect template_window(cv::Size image, cv::Point2d center, int size);

}  // namespace furrow::stereo
