// SPDX-License-Identifier: Apache-2.0
#pragma once
// Robust 2-D rigid motion (rotation + translation) between point correspondences: seeded RANSAC on
// two-point samples, then least-squares (Procrustes) refinement on the inliers.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace furrow::vo {

struct RigidFitParams {
  double inlier_threshold =
      1.0;                   // residual |to - (R from + t)| for an inlier, in the points' units
  int max_iterations = 200;  // RANSAC upper bound (adaptive stop at `confidence`)
  double confidence = 0.999;
  std::uint32_t seed = 0x5eed;            // deterministic: same input, same output
  int refine_iterations = 3;              // least-squares re-fit + inlier re-selection rounds
  double min_rotation_for_centre = 1e-6;  // rad: below this the rotation centre is at infinity
  // Inlier test from the data instead of inlier_threshold: hypotheses are scored by the median
  // squared residual (LMedS, no threshold needed), and every refinement round keeps the points
  // within robust_k robust sigmas of the fit, sigma = median residual / 1.1774 (the median of a
  // 2-D Gaussian residual's norm), but never less than min_inlier_threshold. Why: when the flow is
  // not rigid (the camera's height changes under vibration: the field scales about the camera's
  // foot point), a fixed 2 mm threshold keeps only the vectors near one spot, a biased subset
  // (KLT + rigid drifted 0.2-1.7 % on 10 m straights); a scale from the residuals keeps them all.
  bool robust_threshold = false;
  double robust_k = 3.0;
  double min_inlier_threshold = 1e-9;  // points' units
};

struct RigidMotion2D {
  double angle = 0.0;  // rad, counter-clockwise, to = R(angle) from + t
  Eigen::Vector2d translation = Eigen::Vector2d::Zero();
  bool centre_valid = false;                         // false for (near) pure translation
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();  // fixed point of the motion when centre_valid
  double inlier_ratio = 0.0;                         // inliers / correspondences
  double rms_residual = 0.0;                         // over inliers, points' units
  double threshold = 0.0;                            // inlier threshold used last (points' units)
  int inliers = 0;
  bool valid = false;                      // at least two inliers supported the fit
  std::vector<unsigned char> inlier_mask;  // one per correspondence
};

// Least-squares rigid fit over all correspondences (or those with mask[i] != 0).
// Precondition: from.size() == to.size(). Fewer than 2 points give a translation-only fit.
RigidMotion2D fit_rigid_least_squares(const std::vector<Eigen::Vector2d>& from,
                                      const std::vector<Eigen::Vector2d>& to,
                                      const std::vector<unsigned char>* mask = nullptr);

// RANSAC + refinement. Precondition: from.size() == to.size(). Empty input gives valid = false and
// zero motion; non-finite correspondences are ignored.
RigidMotion2D fit_rigid_motion(const std::vector<Eigen::Vector2d>& from,
                               const std::vector<Eigen::Vector2d>& to,
                               const RigidFitParams& params = {});

// The fixed point c of x -> R(angle) x + t, i.e. (I - R)^-1 t. Precondition: angle != 0 (mod 2 pi).
Eigen::Vector2d rotation_centre(double angle, const Eigen::Vector2d& translation);

}  // namespace furrow::vo
