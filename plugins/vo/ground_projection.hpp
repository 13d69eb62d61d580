// SPDX-License-Identifier: Apache-2.0
#pragma once
// Pixels -> ground metres in the vehicle body frame (thesis 4.3.1, 4.4.3, eq. 4.7-4.9), and a pixel
// flow field -> vehicle motion (dx, dy, dtheta) in the body frame.
//
// Frames: body x forward, y left, z up, origin at the axle centre on the ground. Image u right,
// v down. A downward camera is mounted with the image top towards the front; a tilted camera looks
// forward with its optical axis `tilt` below the horizontal (tilt = pi/2 is straight down).
#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "vo/klt_tracker.hpp"
#include "vo/rigid_motion.hpp"

namespace furrow::vo {

// Where the camera sits on the body: (x, y) of the point under the camera centre, metres, and the
// camera's yaw about the vertical (0 = image top / optical axis towards body +x).
struct CameraMounting {
  double x = 0.75;  // ahead of the axle (the field setup: about 75 cm)
  double y = 0.0;
  double yaw = 0.0;
};

// Thesis 4.3.1: constant ground size of a pixel for a camera looking straight down
// (640x480 at 50 cm: 0.074 cm/px along image X, 0.072 cm/px along image Y).
struct ScaleModel {
  double metres_per_px_u = 0.00074;
  double metres_per_px_v = 0.00072;
  cv::Point2d principal_point{320.0, 240.0};
};

// Pinhole camera at height h with the optical axis `tilt` below the horizontal. No distortion:
// undistort first (thesis 4.4.5 step 1).
struct PinholeModel {
  double fx = 500.0, fy = 500.0;     // px
  double cx = 320.0, cy = 240.0;     // px
  double height = 0.5;               // m above the ground
  double tilt = 1.5707963267948966;  // rad below horizontal

  // Focal lengths from fields of view (rad) with the principal point at the image centre.
  static PinholeModel from_fov(cv::Size image, double hfov, double vfov, double height,
                               double tilt);
};

class GroundProjector {
 public:
  static GroundProjector scale(const ScaleModel& model, const CameraMounting& mounting = {});
  static GroundProjector pinhole(const PinholeModel& model, const CameraMounting& mounting = {});

  // Ground point seen at the pixel, body frame, metres. Empty above the horizon (tilted camera).
  std::optional<Eigen::Vector2d> pixel_to_body(const cv::Point2d& px) const;
  // Inverse: pixel at which a body-frame ground point is seen. Empty behind the camera.
  std::optional<cv::Point2d> body_to_pixel(const Eigen::Vector2d& ground) const;

  const CameraMounting& mounting() const { return mounting_; }

 private:
  enum class Kind { kScale, kPinhole };
  Kind kind_ = Kind::kScale;
  ScaleModel scale_;
  PinholeModel pinhole_;
  CameraMounting mounting_;
  Eigen::Matrix3d body_R_camera_ = Eigen::Matrix3d::Identity();  // columns: camera x, y, z in body
};

// Thesis eq. 4.7: tilt of the principal ray from camera height H and the ground distance D at which
// the principal ray meets the ground.
double tilt_from_principal_ray(double height, double distance);
// Eq. 4.8: angle beta between the principal ray and the ray through image row v, for an image of
// `rows` rows with vertical field of view vfov (rad). Positive below the principal ray.
double ray_angle_below_principal(double v, int rows, double vfov);
// Eq. 4.9: forward ground distance from the camera's foot point to the point seen at row v.
// Returns empty when alpha + beta <= 0 (at or above the horizon).
std::optional<double> forward_distance(double v, int rows, double vfov, double height, double tilt);

// Ground positions (body frame) of each track's feature in the previous and current frame.
struct GroundFlow {
  std::vector<Eigen::Vector2d> prev;
  std::vector<Eigen::Vector2d> cur;
  std::vector<std::int64_t> ids;
};
GroundFlow project_flow(const std::vector<Track>& tracks, const GroundProjector& projector);

// Vehicle motion between the two frames: pose of body(k+1) in body(k). A static ground point with
// body(k+1) coordinates q has body(k) coordinates p = R(dtheta) q + (dx, dy).
struct BodyMotion {
  double dx = 0.0, dy = 0.0, dtheta = 0.0;  // m, m, rad
  // Per-vector displacement estimates p_i - R(dtheta) q_i over the rigid-fit inliers: the flow
  // field's statistics for camera fusion (thesis 4.4.5 step 4).
  std::vector<Eigen::Vector2d> displacements;
  double inlier_ratio = 0.0;
  double rms_residual = 0.0;  // m
  bool valid = false;         // false: no usable flow (zero motion reported)
};
// fit.inlier_threshold is in metres here (default 1 mm would be too tight for a tilted camera's
// far field; pass what suits the camera).
BodyMotion estimate_body_motion(const GroundFlow& flow, const RigidFitParams& fit);

}  // namespace furrow::vo
