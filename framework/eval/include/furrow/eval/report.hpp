// SPDX-License-Identifier: Apache-2.0
#pragma once
// One evaluation of an estimate against ground truth, and its reports: JSON (for tools, `furrow
// ab`) and a text table (for people). Thread safety: reentrant, no global state.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "furrow/eval/metrics.hpp"
#include "furrow/eval/trajectory.hpp"

namespace furrow::eval {

struct EvalOptions {
  AssociationOptions association;
  AlignMode align = AlignMode::kSe2;  // which variant is the headline and is plotted
  SegmentOptions segments;
  // Heading-increment errors over these intervals (heading_increment_error), s.
  std::vector<double> heading_intervals_s = {1.0};
};

// Metrics in one frame (unaligned = as written, or after SE(2) alignment).
struct FrameMetrics {
  Alignment alignment;
  ErrorStats ate;      // position error, m
  ErrorStats heading;  // |heading error|, rad
  FinalError final;    // loop-closure error
  ErrorCdf cdf;        // of the position error
};

struct EvalResult {
  std::string est_name;  // file names (or labels) for the reports
  std::string gt_name;
  EvalOptions options;
  std::size_t est_count = 0;
  std::size_t gt_count = 0;
  std::size_t matched = 0;
  std::size_t interpolated = 0;
  std::size_t unmatched_outside = 0;
  std::size_t unmatched_gap = 0;
  double max_gap_s = 0.0;
  double duration_s = 0.0;  // of the associated part
  double distance_m = 0.0;  // ground-truth path length of the associated part
  FrameMetrics unaligned;
  FrameMetrics aligned;                     // SE(2), always computed
  RelativeError relative;                   // alignment-invariant
  std::vector<HeadingIncrementError> heading_increments;  // one per options.heading_intervals_s
  TurnError turn;                                          // alignment-free
  std::vector<PathErrorSample> along_path;  // aligned columns use aligned.alignment

  const FrameMetrics& primary() const {
    return options.align == AlignMode::kSe2 ? aligned : unaligned;
  }
};

// Minimum number of associated pairs for an evaluation.
inline constexpr std::size_t kMinMatchedPairs = 2;

// Associates, aligns and computes every metric. Throws EvalError when fewer than kMinMatchedPairs
// estimate poses match the ground truth, with both time spans in the message.
EvalResult evaluate(const Trajectory& est, const Trajectory& gt, const EvalOptions& options = {},
                    const std::string& est_name = "estimate",
                    const std::string& gt_name = "ground truth");

struct JsonOptions {
  bool include_samples = true;   // the per-pair error along the path
  std::size_t cdf_points = 101;  // quantiles 0, 1, ..., 100 % of the CDF
};

// The result as a JSON document (UTF-8, numbers in shortest round-trip form, non-finite as null).
std::string to_json(const EvalResult& result, const JsonOptions& options = {});

// A human-readable table (fixed width, units in the labels).
std::string to_text(const EvalResult& result);

// The along-path samples as CSV with a header line (the plot script reads it).
std::string to_csv(const EvalResult& result);

}  // namespace furrow::eval
