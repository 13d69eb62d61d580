// SPDX-License-Identifier: Apache-2.0
#pragma once
// Pinhole camera with OpenCV's five-coefficient lens distortion, its mounting on the vehicle, and
// the exact mapping between image pixels and points on the ground plane z = 0.
//
// Frames (all right-handed, metres):
//   camera: OpenCV optical frame, x right in the image, y down, z along the optical axis.
//   body:   vehicle, x forward, y left, z up, origin at the axle centre on the ground.
//   world:  field, z up, origin at the field corner (the stereo station), ground plane z = 0.
// Poses are named target_T_source: world_T_camera maps camera coordinates to world coordinates.
//
// No framework types: the undistort node, the ground-projection node and the renderer share this.
#include <optional>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace furrow::sim {

// OpenCV distortion (k1, k2, p1, p2, k3) on normalized image coordinates (x/z, y/z).
struct Distortion {
  double k1 = 0.0;
  double k2 = 0.0;
  double p1 = 0.0;
  double p2 = 0.0;
  double k3 = 0.0;

  bool is_zero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0 && k3 == 0; }
};

class CameraModel {
 public:
  CameraModel() = default;
  // Precondition: width, height > 0; fx, fy > 0.
  CameraModel(int width, int height, double fx, double fy, double cx, double cy,
              Distortion distortion = {});

  // A camera whose image spans `fov_x_rad` horizontally, square pixels, principal point at the
  // image centre ((w - 1) / 2, (h - 1) / 2), no distortion.
  static CameraModel from_horizontal_fov(int width, int height, double fov_x_rad);

  int width() const { return width_; }
  int height() const { return height_; }
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  const Distortion& distortion() const { return distortion_; }
  Eigen::Matrix3d camera_matrix() const;

  // Normalized undistorted (ideal pinhole) coordinates -> normalized distorted coordinates.
  Eigen::Vector2d distort(const Eigen::Vector2d& undistorted) const;
  // Inverse of distort() by Newton iteration (residual below 1e-12 in normalized units for the
  // distortion a real lens calibration gives; the last iterate is returned otherwise).
  Eigen::Vector2d undistort(const Eigen::Vector2d& distorted) const;

  // Point in the camera frame -> pixel (with distortion). Precondition: p_camera.z() > 0.
  Eigen::Vector2d project(const Eigen::Vector3d& p_camera) const;
  // Pixel -> viewing ray in the camera frame, scaled so that z == 1 (distortion removed).
  Eigen::Vector3d ray(const Eigen::Vector2d& pixel) const;

  bool operator==(const CameraModel& other) const;

 private:
  int width_ = 0;
  int height_ = 0;
  double fx_ = 1.0;
  double fy_ = 1.0;
  double cx_ = 0.0;
  double cy_ = 0.0;
  Distortion distortion_;
};

// OpenCV FileStorage YAML with keys image_width, image_height, camera_matrix (3x3) and
// distortion_coefficients (1x5 or 5x1; 4, 8, 12 or 14 coefficients are accepted on load, and
// coefficients beyond k3 must be zero because this model does not use them). This is the format
// cv::FileStorage and OpenCV's calibration sample write. On failure returns nullopt and, when
// `error` is not null, a message naming the file and the problem.
std::optional<CameraModel> load_camera_yaml(const std::string& path, std::string* error = nullptr);
bool save_camera_yaml(const CameraModel& camera, const std::string& path,
                      std::string* error = nullptr);

// Rigid mounting of a camera on the vehicle: body_T_camera for a camera at `position_body`
// whose optical axis points forward (body +x) pitched down by `pitch_down_rad` (pi/2 = straight
// down), then turned left by `yaw_rad` about body z. The image x axis always points to the
// vehicle's right, so with pitch pi/2 the top of the image looks forward.
Eigen::Isometry3d camera_mount(const Eigen::Vector3d& position_body, double pitch_down_rad,
                               double yaw_rad = 0.0);
// Downward camera `ahead_m` in front of the axle at height `height_m` (thesis 7.1: about 0.75 m).
Eigen::Isometry3d downward_mount(double ahead_m, double height_m);
// Tilt of a forward camera at height H whose principal ray meets the ground D ahead of it
// (thesis eq. 4.7: tan(alpha) = H / D).
double tilt_from_height_and_distance(double height_m, double distance_m);

// Body pose on the field from a planar pose (x, y, heading theta about world z).
Eigen::Isometry3d world_T_body_from_planar(double x, double y, double theta);

// Ground point (world x, y on z = 0) seen at `pixel`; nullopt when the ray does not hit the
// ground in front of the camera (above the horizon).
std::optional<Eigen::Vector2d> pixel_to_ground(const CameraModel& camera,
                                               const Eigen::Isometry3d& world_T_camera,
                                               const Eigen::Vector2d& pixel);
// Pixel where the ground point (x, y, 0) appears; nullopt when it lies behind the camera.
// The pixel may lie outside the image.
std::optional<Eigen::Vector2d> ground_to_pixel(const CameraModel& camera,
                                               const Eigen::Isometry3d& world_T_camera,
                                               const Eigen::Vector2d& ground_xy);

}  // namespace furrow::sim
