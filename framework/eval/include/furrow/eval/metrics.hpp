// SPDX-License-Identifier: Apache-2.0
#pragma once
// Trajectory metrics: association by timestamp, SE(2) alignment, absolute (ATE) and relative
// (KITTI-style, % of distance) errors, final-position (loop-closure) error, heading error, error
// CDF and error along the path. Formulae and rules are in docs/evaluation.md.
//
// All functions are pure (no global state) and reentrant. Units: m, rad, s; times int64 ns.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "furrow/eval/trajectory.hpp"

namespace furrow::eval {

// ---------------------------------------------------------------------------------------------
// SE(2)

// A planar rigid transform a_T_b: p_a = R(yaw) p_b + (x, y).
struct Se2 {
  double x = 0.0;
  double y = 0.0;
  double yaw = 0.0;

  Se2 inverse() const;
  Se2 operator*(const Se2& b_T_c) const;  // a_T_b * b_T_c = a_T_c
  // Transforms a pose (position and heading; z kept, quaternion rotated about z).
  StampedPose2 apply(const StampedPose2& pose) const;
  static Se2 of(const StampedPose2& pose) { return {pose.x, pose.y, pose.yaw}; }
};

// ---------------------------------------------------------------------------------------------
// Association

struct AssociationOptions {
  // An estimate pose whose time is farther than this from every ground-truth sample is matched
  // only when it lies inside a ground-truth interval that is not a gap (see max_gap_s).
  double tolerance_s = 0.02;
  // Ground-truth intervals longer than this are gaps and are not interpolated across. 0 means
  // automatic: 5x the median ground-truth sampling period.
  double max_gap_s = 0.0;
};

// One estimate pose and the ground truth at the same instant.
struct AssociatedPair {
  StampedPose2 est;  // as read
  StampedPose2 gt;   // interpolated to est.t_ns (or the nearest sample within tolerance)
  bool gt_interpolated = false;
  double gt_distance_m = 0.0;  // ground-truth path length from the first pair to this one
};

struct Association {
  std::vector<AssociatedPair> pairs;  // in time order
  std::size_t est_count = 0;          // estimate poses in the file
  std::size_t unmatched_outside = 0;  // before / after the ground truth by more than the tolerance
  std::size_t unmatched_gap = 0;      // inside a ground-truth gap, far from both ends
  double max_gap_s = 0.0;             // the gap threshold actually used
};

// Matches every estimate pose to the ground truth at its time:
//  1. inside the ground-truth span, in an interval [g0, g1] with t1 - t0 <= max gap: linear
//     interpolation of x, y, z, yaw on the circle (shortest arc), quaternion slerp;
//  2. otherwise, the nearest ground-truth sample if it is within tolerance_s;
//  3. otherwise unmatched (counted, not an error).
// Precondition: both trajectories have strictly increasing stamps (read_tum guarantees it).
// Never throws; an empty result is for the caller to report (evaluate() throws EvalError).
Association associate(const Trajectory& est, const Trajectory& gt,
                      const AssociationOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Alignment

enum class AlignMode { kNone, kSe2 };
const char* to_string(AlignMode mode);
bool parse_align_mode(const std::string& text, AlignMode* mode);

enum class AlignmentBasis {
  kIdentity,   // no alignment requested
  kPositions,  // closed-form least squares on positions (2-D Umeyama / Horn without scale)
  kHeadings,   // positions carry no rotation (all at one point): rotation from mean heading offset
};
const char* to_string(AlignmentBasis basis);

struct Alignment {
  Se2 gt_T_est;  // maps estimate coordinates into ground-truth coordinates
  AlignmentBasis basis = AlignmentBasis::kIdentity;
};

// gt_T_est minimising sum_i |q_i - (R p_i + t)|^2 over the pairs (p = est, q = gt), in closed form:
// yaw = atan2(sum(p'_x q'_y - p'_y q'_x), sum(p'_x q'_x + p'_y q'_y)) on centred points, t from the
// centroids. Unique whenever the positions are not all at one point, which includes straight
// runs (in 2-D a line fixes the rotation, unlike 3-D Umeyama whose rotation about the line is
// free). With no spread it takes the circular mean heading offset. Precondition: !pairs.empty().
Alignment align_se2(const std::vector<AssociatedPair>& pairs);

// ---------------------------------------------------------------------------------------------
// Statistics

struct ErrorStats {
  std::size_t count = 0;
  double rmse = 0.0;
  double mean = 0.0;
  double median = 0.0;
  double stddev = 0.0;  // population standard deviation (as evo / numpy.std)
  double min = 0.0;
  double max = 0.0;
};

// Stats of the values (empty -> all zero, count 0).
ErrorStats compute_stats(std::vector<double> values);

// Per-pair errors after applying gt_T_est to the estimate.
struct PairErrors {
  std::vector<double> position_m;   // |q_i - gt_T_est p_i|
  std::vector<double> heading_rad;  // wrap(yaw_est_i + yaw(gt_T_est) - yaw_gt_i), signed
};
PairErrors pair_errors(const std::vector<AssociatedPair>& pairs, const Se2& gt_T_est);

// Empirical CDF: sorted errors and P(error <= errors[k]) = (k + 1) / n.
struct ErrorCdf {
  std::vector<double> errors;
  std::vector<double> fractions;
  // Smallest error e with P(error <= e) >= p (0 < p <= 1); 0 for an empty CDF.
  double quantile(double p) const;
  // P(error <= e).
  double fraction_below(double e) const;
};
ErrorCdf compute_cdf(std::vector<double> errors);

// ---------------------------------------------------------------------------------------------
// Relative error (KITTI-style)

struct SegmentOptions {
  std::vector<double> lengths_m = {1.0, 2.0, 5.0, 10.0, 20.0};
  std::size_t step = 1;  // start a segment at every step-th pair (KITTI uses 10 at 10 Hz)
};

struct SegmentError {
  double length_m = 0.0;
  std::size_t count = 0;                // segments of this length found
  double translation_percent_mean = 0;  // mean of 100 |t(E)| / L
  double translation_percent_rmse = 0;
  double translation_percent_median = 0;
  double translation_percent_max = 0;
  double rotation_deg_per_m_mean = 0;  // mean of |yaw(E)| / L, in degrees per metre
  double rotation_deg_per_m_max = 0;
};

struct RelativeError {
  std::vector<SegmentError> per_length;  // one per requested length, in the requested order
  std::size_t count = 0;                 // all segments of all lengths
  double translation_percent_mean = 0;   // KITTI's headline: mean over all segments
  double rotation_deg_per_m_mean = 0;
};

// For every start pair i (every step-th) and length L: j = first pair with d_j - d_i >= L (ground
// truth distance); E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j) with P the estimate and Q the ground truth as
// SE(2). Segment errors are 100 |t(E)| / L (%) and |yaw(E)| / L. Invariant to any global rigid
// transform of either trajectory, so there is no aligned / unaligned variant.
RelativeError relative_error(const std::vector<AssociatedPair>& pairs,
                             const SegmentOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Heading increments over a fixed time (the rotation drift per interval, alignment-free)

struct HeadingIncrementError {
  double interval_s = 0.0;
  std::size_t count = 0;    // increments found
  double rms_rad = 0.0;     // sqrt(mean e^2)
  double mean_rad = 0.0;    // signed mean: > 0 when the estimate turns more than the truth
  double max_abs_rad = 0.0;
};

// For every pair i, the first pair j with t_j - t_i >= interval; the increment is skipped when
// t_j - t_i exceeds 1.5 x interval (a gap in the estimate or the ground truth). The error is
// e_i = wrap(wrap(yaw_est_j - yaw_est_i) - wrap(yaw_gt_j - yaw_gt_i)): how far the estimated
// heading change over `interval` is from the true one. Invariant to any global rigid transform of
// either trajectory and to a heading error made before t_i, so one bad frame counts in the
// increments that span it only, unlike the whole-run heading RMSE. interval_s <= 0 gives count 0.
HeadingIncrementError heading_increment_error(const std::vector<AssociatedPair>& pairs,
                                              double interval_s);

// ---------------------------------------------------------------------------------------------
// Total turn (how much of the rotation an estimate reads: phase correlation under-reads turns)

struct TurnError {
  double gt_turn_rad = 0.0;   // ground truth's heading change, first to last pair, unwrapped
  double est_turn_rad = 0.0;  // the estimate's, unwrapped
  double error_rad = 0.0;     // est - gt: < 0 when the estimate turns less than the truth
  // 100 error / |gt turn|; NaN below kMinTurnForPercentRad of true turn (a straight run).
  double percent = 0.0;
};
inline constexpr double kMinTurnForPercentRad = 0.1745329251994330;  // 10 deg
// Unwrapped: the sum of the wrapped increments between consecutive pairs, so several full turns
// count as such (an increment must stay below 180 deg, which holds at any frame rate used here).
// Alignment-free, like heading_increment_error. Fewer than 2 pairs give zeros.
TurnError turn_error(const std::vector<AssociatedPair>& pairs);

// ---------------------------------------------------------------------------------------------
// Final position (loop closure) and along-path errors

struct FinalError {
  double error_m = 0.0;            // |p_last - q_last| after gt_T_est
  double distance_m = 0.0;         // ground-truth path length over the associated pairs
  double percent_of_distance = 0;  // 100 error_m / distance_m (0 when distance is 0)
  double heading_error_rad = 0;    // signed, at the last pair
};
FinalError final_error(const std::vector<AssociatedPair>& pairs, const Se2& gt_T_est);

// One point of the error along the path (thesis Fig. 7.7: path coloured by error).
struct PathErrorSample {
  double t_s = 0.0;         // seconds since the first associated pair
  double distance_m = 0.0;  // ground-truth distance travelled
  double gt_x = 0.0, gt_y = 0.0;
  double est_x = 0.0, est_y = 0.0;                  // unaligned
  double est_aligned_x = 0.0, est_aligned_y = 0.0;  // after gt_T_est
  double error_unaligned_m = 0.0;
  double error_aligned_m = 0.0;
  double heading_error_unaligned_rad = 0.0;  // signed
  double heading_error_aligned_rad = 0.0;    // signed
};
std::vector<PathErrorSample> error_along_path(const std::vector<AssociatedPair>& pairs,
                                              const Se2& gt_T_est);

}  // namespace furrow::eval
