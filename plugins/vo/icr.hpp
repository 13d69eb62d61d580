// SPDX-License-Identifier: Apache-2.0
#pragma once
// Instantaneous centre of rotation (ICR) from the perpendicular bisectors of flow vectors
// (thesis 4.2.2, fig. 4.6): every flow vector p -> q of a rigid planar motion has the ICR on its
// perpendicular bisector; pairwise intersections form a point cloud whose median is the ICR.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace furrow::vo {

struct IcrParams {
  int max_pairs = 20000;  // all pairs up to this many, otherwise a seeded random subset
  std::uint32_t seed = 0x1c2;
  // A pair's heading estimate uses the distance of one midpoint from the other bisector; below this
  // fraction of the point spread the two bisectors (nearly) coincide and the pair says nothing.
  double min_separation = 0.05;
  // Bisectors crossing at less than asin(min_crossing_sin) give no intersection point for the cloud
  // (they still give a heading estimate: parallel bisectors mean zero rotation).
  double min_crossing_sin = 1e-3;
  double min_rotation_for_centre = 1e-5;  // rad: below this the ICR is reported at infinity
  double min_flow_fraction = 1e-9;  // vectors shorter than this times the spread have no bisector
  // false: skip the intersection cloud, the centre and dtheta_thesis (dtheta and translation are
  // the same either way); the bisector heading does not need them and they are half the work.
  bool want_centre = true;
  // Height change between the two frames (vibration, soil) scales the projected ground flow by
  // h_cur / h_prev: q = s R p + t, a spiral similarity whose fixed point is on no bisector, so the
  // bisector heading reads the scale as rotation (a 6 mm change at 0.4 m height: ~2 mrad). With
  // this on, s is estimated first (median ratio of pair distances |q_i - q_j| / |p_i - p_j|) and
  // the from-points are scaled by it about their centroid, which leaves a rigid motion whose
  // rotation is the same; the bisectors then meet in one point again.
  bool compensate_scale = false;
};

struct IcrEstimate {
  // Heading change (rad, counter-clockwise): median over pairs of 2*atan(chord / (2 * distance of
  // the midpoint from the ICR along its bisector)). It goes continuously to 0 as the bisectors
  // become parallel (straight driving, ICR at infinity); never NaN.
  double dtheta = 0.0;
  // Translation with the rotation: median of (q - R(dtheta) p), so q ~ R p + t.
  Eigen::Vector2d translation = Eigen::Vector2d::Zero();
  bool centre_valid = false;                         // false when driving straight
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();  // median x, median y of the intersection cloud
  double dtheta_thesis =
      0.0;  // thesis formula: median |q - p| / |p - centre|, signed; 0 if no centre
  std::vector<Eigen::Vector2d> cloud;  // intersection points (for plots, fig. 4.6 b)
  // Estimated |q_i - q_j| / |p_i - p_j| (1 unless compensate_scale); the from-points were scaled by
  // it about scale_centre (their centroid) before the bisectors and the translation.
  double scale = 1.0;
  Eigen::Vector2d scale_centre = Eigen::Vector2d::Zero();
  int vectors = 0;     // flow vectors with a bisector
  int pairs = 0;                       // pairs that produced a heading estimate
  bool valid = false;                  // at least one usable vector
};

// Heading change from the lateral coordinate alone. Ground points in the body frame (x forward,
// y left); the motion is to = R(dtheta) from + t, so to_y = sin(dtheta) from_x + cos(dtheta) from_y
// + t_y: a plane in (from_x, from_y), fitted as to_y = a from_x + b from_y + c, dtheta =
// atan2(a, b). Why only this half of the rigid model: a camera that rolls (uneven soil) sees the
// ground nearer on one side, so the forward displacements grow across y (dx * roll / height), which
// the bisectors and a rigid fit read as rotation; a height change scales both coordinates (a and b
// alike, cancelled by atan2); pitch bends the forward ones. Least squares on all vectors, then
// twice on those within 3 robust sigmas (1.4826 MAD) of the plane.
struct LateralHeading {
  double dtheta = 0.0;
  double translation_y = 0.0;
  int used = 0;           // vectors in the last fit
  bool valid = false;     // enough vectors with enough spread along x
};
// Precondition: from.size() == to.size(). min_spread: the standard deviation of from_x below which
// the slope is not observable (valid = false).
LateralHeading heading_from_lateral_gradient(const std::vector<Eigen::Vector2d>& from,
                                             const std::vector<Eigen::Vector2d>& to,
                                             double min_spread);

// Precondition: from.size() == to.size(); from[i] -> to[i] is one flow vector (pixels or metres).
IcrEstimate estimate_icr(const std::vector<Eigen::Vector2d>& from,
                         const std::vector<Eigen::Vector2d>& to, const IcrParams& params = {});

}  // namespace furrow::vo
