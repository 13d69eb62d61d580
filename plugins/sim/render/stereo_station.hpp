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
#include <memory>
#include <optional>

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
};

struct StationFrame {
  std::int64_t index = 0;
  double time_s = 0.0;
  double pan_rad = -M_PI / 4;  // looking along the field diagonal
  Eigen::Isometry3d world_T_body = Eigen::Isometry3d::Identity();  // the tractor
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
  // Eq. 5.12: d = f B / Z, Z the depth of the point in the rig frame.
  double predicted_disparity(const Eigen::Vector3d& world, double pan_rad) const;

 private:
  cv::Mat render_view(const StationFrame& frame, const Eigen::Isometry3d& world_T_camera,
                      std::uint64_t noise_seed) const;
  Eigen::Vector3d shade_ray(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                            double pixel_angle, const Eigen::Vector3d& ball_centre,
                            const Eigen::Isometry3d& body_T_world, double sun_factor) const;

  StationParams params_;
  BallParams ball_;
  CameraModel camera_;
  std::shared_ptr<const ProceduralGroundTexture> soil_;
};

}  // namespace furrow::sim
