// SPDX-License-Identifier: Apache-2.0
#pragma once
// Synthetic views of the rotatable stereo station (thesis 5.1-5.2, 7.1): two rectified 640x480
// cameras, 40 cm baseline, on a pan axis at the field corner (world origin), looking at the red
// ball on the tractor over a cluttered field.
//
// Geometry (eq. 5.1-5.13): rig frame = camera frame of the rig centre, cameras at x = -B/2 (left)
// and +B/2 (right), parallel optical axes, identical intrinsics, no distortion (rectified), so a
// point at depth Z has disparity d = x_l - x_r = f B / Z (eq. 5.12 with x0l = x0r). At pan 0 the
// optical axis is world +y and image right is world +x; pan theta turns the rig about world z
// (eq. 5.13: [x y]^T = R(theta) [x'_c z'_c]^T), so the field x, y >= 0 is in view for theta in
// [-pi/2, 0].
// Scene, ray traced per pixel: the ball (Lambert + Blinn-Phong highlight, supersampled at its
// rim), the tractor as a dark box with the ball on a mast, tilled soil with furrows inside the
// 20 m field and grass around it, a hedge with trees at 32 m including autumn (orange) trees and
// a rust-red shed, orange and pink flowers and russet leaf litter on the ground (red-ish but not
// the ball's red), sky with clouds; lighting changes with drifting clouds and camera gain; shot
// and read noise per channel.
//
// Thread safety: render() is const and reentrant.
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "sim/render/camera_model.hpp"
#include "sim/render/ground_texture.hpp"

namespace furrow::sim {

struct BallParams {
  double radius_m = 0.10;
  Eigen::Vector3d position_body{0.0, 0.0, 1.45};   // on a mast above the axle
  Eigen::Vector3d albedo_bgr{0.06, 0.05, 0.78};    // saturated red
  double specular = 0.55;                          // highlight strength (white)
  double shininess = 60.0;                         // Blinn-Phong exponent
};

// One camera of the rig as built (thesis 5.2: two separate web cameras fixed on a platform,
// never rectified): its own intrinsics and lens distortion, and a small rotation and position
// error against the ideal camera at -B/2 (left) or +B/2 (right) of the rig centre. Angles in the
// camera's optical frame: yaw about y (down), pitch about x (right), roll about z (optical axis).
struct StationCameraBuild {
  double fx = 700.0, fy = 700.0, cx = 319.5, cy = 239.5;
  Distortion distortion;
  double yaw_rad = 0.0, pitch_rad = 0.0, roll_rad = 0.0;
  Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();
};

struct StationParams {
  int width = 640;
  int height = 480;
  double focal_px = 700.0;             // both cameras (49 deg horizontal field of view)
  double baseline_m = 0.40;            // thesis 5.2
  double mount_height_m = 1.0;         // rig centre above the ground
  double field_size_m = 20.0;          // tilled field [0, size] x [0, size]
  double hedge_distance_m = 32.0;      // tree line around the station
  double sun_azimuth_rad = 2.6;        // world frame, towards the sun
  double sun_elevation_rad = 0.75;
  double ambient_fraction = 0.35;      // sky light share
  double cloud_opacity = 0.6;          // share of sun a passing cloud removes
  double cloud_period_s = 25.0;        // time scale of cloud passages
  double gain_drift = 0.06;            // peak relative auto-exposure drift
  double white_level_dn = 300.0;       // DN of albedo 1 in full sun
  double read_noise_dn = 1.5;
  double conversion_gain_e_per_dn = 6.0;
  double vignetting = 0.2;
  bool draw_tractor = true;
  std::uint64_t seed = 7;
  // Thesis-conditions sources (docs/simulator.md, "Error budget"); the defaults give the ideal
  // rectified, synchronized, global-shutter pair above, byte for byte.
  std::optional<StationCameraBuild> left_build, right_build;  // nullopt: the ideal camera
  double rig_roll_rad = 0.0;   // tilt of the pan axis (tripod not level): about world x
  double rig_pitch_rad = 0.0;  // about world y
  double readout_time_s = 0.0;  // rolling shutter, top row first (as the ground cameras)
  // The operator walking behind the tractor (thesis 7: manual driving of a walking tractor):
  // a vertical cylinder in the body frame that can hide the ball.
  bool draw_operator = false;
  Eigen::Vector2d operator_body_xy{-1.3, 0.0};
  double operator_radius_m = 0.22;
  double operator_height_m = 1.75;
};

struct StationFrame {
  std::int64_t index = 0;
  double time_s = 0.0;
  double pan_rad = -M_PI / 4;  // looking along the field diagonal
  Eigen::Isometry3d world_T_body = Eigen::Isometry3d::Identity();  // the tractor
  // Optional realism. Each camera's exposure time (centre row; NaN = time_s): unsynchronized
  // web cameras expose up to a frame apart. state_at(t, pan, world_T_body) gives the rig's pan and
  // the tractor at any time (exposure offsets, rolling shutter); empty = pan_rad and
  // world_T_body throughout. Per-channel gains (BGR) of each camera: auto exposure x white balance.
  double left_time_s = std::numeric_limits<double>::quiet_NaN();
  double right_time_s = std::numeric_limits<double>::quiet_NaN();
  std::function<void(double t, double* pan_rad, Eigen::Isometry3d* world_T_body)> state_at;
  Eigen::Vector3d left_gain_bgr = Eigen::Vector3d::Ones();
  Eigen::Vector3d right_gain_bgr = Eigen::Vector3d::Ones();
};

struct StereoImages {
  cv::Mat left;   // CV_8UC3, BGR
  cv::Mat right;
};

class StereoStation {
 public:
  explicit StereoStation(StationParams params = {}, BallParams ball = {});

  StereoImages render(const StationFrame& frame) const;

  const CameraModel& camera() const { return camera_; }
  // The cameras as built (== camera() when ideal) and their pose in the rig frame.
  const CameraModel& camera_built(bool right) const { return right ? right_cam_ : left_cam_; }
  Eigen::Isometry3d rig_T_camera_built(bool right) const;
  // world_T_rig with the pan axis tilted by rig_roll / rig_pitch.
  Eigen::Isometry3d world_T_rig_built(double pan_rad) const;
  bool ideal() const { return ideal_; }
  const StationParams& params() const { return params_; }
  const BallParams& ball() const { return ball_; }
  // Rig centre frame and the two cameras at a pan angle.
  Eigen::Isometry3d world_T_rig(double pan_rad) const;
  Eigen::Isometry3d world_T_left(double pan_rad) const;
  Eigen::Isometry3d world_T_right(double pan_rad) const;
  Eigen::Vector3d ball_world(const Eigen::Isometry3d& world_T_body) const;
  // Pixel of a world point in each camera; nullopt behind it.
  std::optional<Eigen::Vector2d> project_left(const Eigen::Vector3d& world, double pan_rad) const;
  std::optional<Eigen::Vector2d> project_right(const Eigen::Vector3d& world, double pan_rad) const;
  // Share of direct sun reaching the field at time t (passing clouds), as the images are lit.
  double sun_factor(double time_s) const;
  // Eq. 5.12: d = f B / Z, Z the depth of the point in the rig frame.
  double predicted_disparity(const Eigen::Vector3d& world, double pan_rad) const;

 private:
  // One camera (as built) at its own exposure time, row by row (rolling shutter), with its gains.
  cv::Mat render_view(const StationFrame& frame, bool right, std::uint64_t noise_seed) const;
  Eigen::Vector3d shade_ray(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                            double pixel_angle, const Eigen::Vector3d& ball_centre,
                            const Eigen::Isometry3d& body_T_world, double sun_factor) const;

  StationParams params_;
  BallParams ball_;
  CameraModel camera_;
  bool ideal_ = true;
  CameraModel left_cam_, right_cam_;
  std::vector<double> left_rays_, right_rays_;  // undistorted (x, y) per pixel, distorted cameras
  std::shared_ptr<const ProceduralGroundTexture> soil_;
};

}  // namespace furrow::sim
