// SPDX-License-Identifier: Apache-2.0
#pragma once
// Camera motion over flat ground from one frame pair: the ground-plane homography of the tracked
// pixels, decomposed with the ground's normal into the camera's rotation and its translation over
// the height, so heading, ground displacement and the height change come out of one model that
// stays right when the camera rolls, pitches or changes height (which bends the flow that a 2-D
// rigid fit or the ICR bisectors read; issue 15).
//
// Frames: camera x right, y down, z along the optical axis; X_cur = R X_prev + t with points in
// metres. The ground is the plane n . X_prev = d_prev (n unit, towards the ground, d_prev the
// camera's distance from it). Then pixels map as x_cur ~ K (R + t n^T / d_prev) K^-1 x_prev.
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

namespace furrow::vo {

enum class HomographyRobust { kRansac, kLmeds };

struct PlaneMotionParams {
  HomographyRobust robust = HomographyRobust::kRansac;
  double ransac_threshold = 1.0;  // px, reprojection error of an inlier (RANSAC)
  int max_iterations = 2000;      // RANSAC / LMedS iterations at most
  double confidence = 0.995;
  int min_points = 8;             // fewer correspondences (or inliers): no estimate
  // Sanity limits of one frame pair: a rotation or height change beyond them is a failed fit
  // (a blurred or textureless pair), reported invalid rather than integrated.
  double max_rotation = 0.35;       // rad, the whole rotation (all axes)
  double max_height_change = 0.25;  // |d_cur / d_prev - 1|
};

struct PlaneMotion {
  bool valid = false;
  cv::Matx33d homography = cv::Matx33d::eye();  // pixels, x_cur ~ H x_prev
  cv::Matx33d rotation = cv::Matx33d::eye();    // R
  cv::Vec3d translation{0, 0, 0};               // t / d_prev, current camera frame
  // Rotation about the ground normal (the vertical): the heading change, counter-clockwise seen
  // from above, rad. The twist of R about n; roll and pitch changes do not enter it.
  double dtheta = 0.0;
  // The camera centre's displacement along the ground, in the previous frame's ground axes
  // (forward, left), in units of d_prev.
  Eigen::Vector2d ground = Eigen::Vector2d::Zero();
  double height_ratio = 1.0;  // d_cur / d_prev, from the translation along the normal
  int inliers = 0;
  double inlier_ratio = 0.0;
  double rms_px = 0.0;  // reprojection error over the inliers
};

// Precondition: prev.size() == cur.size(); k is the pinhole matrix of these (undistorted) pixels;
// normal and forward are unit vectors in camera coordinates: the ground normal (towards the
// ground) and the body's forward direction (for a camera looking straight down with the image top
// forward: (0, 0, 1) and (0, -1, 0)); forward is projected onto the ground plane.
PlaneMotion estimate_plane_motion(const std::vector<cv::Point2f>& prev,
                                  const std::vector<cv::Point2f>& cur, const cv::Matx33d& k,
                                  const cv::Vec3d& normal, const cv::Vec3d& forward,
                                  const PlaneMotionParams& params = {});

// Rotation and t / d of a normalised homography (K^-1 H K) for a known plane normal: H = s (R +
// t n^T). R maps the two directions in the plane as H does (up to s), so it is the nearest
// rotation (SVD) to that; t = H n / s - R n. Unique, and stable when t is small (where the
// general decomposition's normal is not observable). False if H is degenerate.
bool decompose_with_normal(const cv::Matx33d& normalised_h, const cv::Vec3d& normal,
                           cv::Matx33d& rotation, cv::Vec3d& translation);

// The angle of R's rotation about the unit axis a (swing-twist decomposition), rad.
double twist_angle(const cv::Matx33d& rotation, const cv::Vec3d& axis);

// Ground normal and forward direction in camera coordinates of a camera whose optical axis is
// `tilt` rad below the horizontal (pi/2: straight down) with the image top towards the front.
cv::Vec3d ground_normal_for_tilt(double tilt);
cv::Vec3d forward_for_tilt(double tilt);

}  // namespace furrow::vo
