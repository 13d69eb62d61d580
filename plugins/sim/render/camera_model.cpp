// SPDX-License-Identifier: Apache-2.0
#include "sim/render/camera_model.hpp"

#include <cassert>
#include <cmath>
#include <exception>

#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>

namespace furrow::sim {

CameraModel::CameraModel(int width, int height, double fx, double fy, double cx, double cy,
                         Distortion distortion)
    : width_(width), height_(height), fx_(fx), fy_(fy), cx_(cx), cy_(cy),
      distortion_(distortion) {
  assert(width > 0 && height > 0 && fx > 0 && fy > 0);
}

CameraModel CameraModel::from_horizontal_fov(int width, int height, double fov_x_rad) {
  const double f = 0.5 * width / std::tan(0.5 * fov_x_rad);
  return CameraModel(width, height, f, f, 0.5 * (width - 1), 0.5 * (height - 1));
}

Eigen::Matrix3d CameraModel::camera_matrix() const {
  Eigen::Matrix3d k;
  k << fx_, 0, cx_, 0, fy_, cy_, 0, 0, 1;
  return k;
}

Eigen::Vector2d CameraModel::distort(const Eigen::Vector2d& u) const {
  const Distortion& d = distortion_;
  const double x = u.x(), y = u.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  return {x * radial + 2 * d.p1 * x * y + d.p2 * (r2 + 2 * x * x),
          y * radial + d.p1 * (r2 + 2 * y * y) + 2 * d.p2 * x * y};
}

Eigen::Vector2d CameraModel::undistort(const Eigen::Vector2d& target) const {
  if (distortion_.is_zero()) return target;
  const Distortion& d = distortion_;
  Eigen::Vector2d p = target;
  for (int it = 0; it < 30; ++it) {
    const double x = p.x(), y = p.y();
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
    const double dr = 2 * d.k1 + r2 * (4 * d.k2 + 6 * d.k3 * r2);  // d(radial)/d(r2) * 2
    Eigen::Matrix2d j;
    j(0, 0) = radial + dr * x * x + 2 * d.p1 * y + 6 * d.p2 * x;
    j(0, 1) = dr * x * y + 2 * d.p1 * x + 2 * d.p2 * y;
    j(1, 0) = dr * x * y + 2 * d.p1 * x + 2 * d.p2 * y;
    j(1, 1) = radial + dr * y * y + 6 * d.p1 * y + 2 * d.p2 * x;
    const Eigen::Vector2d residual = distort(p) - target;
    if (residual.squaredNorm() < 1e-26) break;
    p -= j.partialPivLu().solve(residual);
  }
  return p;
}

Eigen::Vector2d CameraModel::project(const Eigen::Vector3d& p_camera) const {
  assert(p_camera.z() > 0);
  const Eigen::Vector2d n = distort(p_camera.head<2>() / p_camera.z());
  return {fx_ * n.x() + cx_, fy_ * n.y() + cy_};
}

Eigen::Vector3d CameraModel::ray(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d n = undistort({(pixel.x() - cx_) / fx_, (pixel.y() - cy_) / fy_});
  return {n.x(), n.y(), 1.0};
}

bool CameraModel::operator==(const CameraModel& o) const {
  const Distortion& a = distortion_;
  const Distortion& b = o.distortion_;
  return width_ == o.width_ && height_ == o.height_ && fx_ == o.fx_ && fy_ == o.fy_ &&
         cx_ == o.cx_ && cy_ == o.cy_ && a.k1 == b.k1 && a.k2 == b.k2 && a.p1 == b.p1 &&
         a.p2 == b.p2 && a.k3 == b.k3;
}

namespace {

void set_error(std::string* error, const std::string& message) {
  if (error) *error = message;
}

}  // namespace

std::optional<CameraModel> load_camera_yaml(const std::string& path, std::string* error) {
  try {
    cv::FileStorage fs(path, cv::FileStorage::READ);
    if (!fs.isOpened()) {
      set_error(error, path + ": cannot open camera calibration file");
      return std::nullopt;
    }
    std::string problems;
    const auto need = [&](const char* key) {
      if (fs[key].empty()) problems += std::string(problems.empty() ? "" : ", ") + "missing '" + key + "'";
    };
    need("image_width");
    need("image_height");
    need("camera_matrix");
    need("distortion_coefficients");
    if (!problems.empty()) {
      set_error(error, path + ": " + problems);
      return std::nullopt;
    }
    const int width = static_cast<int>(fs["image_width"]);
    const int height = static_cast<int>(fs["image_height"]);
    cv::Mat k, dist;
    fs["camera_matrix"] >> k;
    fs["distortion_coefficients"] >> dist;
    if (width <= 0 || height <= 0) problems += "image size must be positive; ";
    if (k.rows != 3 || k.cols != 3) problems += "camera_matrix must be 3x3; ";
    const int n = static_cast<int>(dist.total());
    if (!(n == 4 || n == 5 || n == 8 || n == 12 || n == 14))
      problems += "distortion_coefficients must have 4, 5, 8, 12 or 14 entries; ";
    if (!problems.empty()) {
      set_error(error, path + ": " + problems.substr(0, problems.size() - 2));
      return std::nullopt;
    }
    k.convertTo(k, CV_64F);
    dist.convertTo(dist, CV_64F);
    const double* c = dist.ptr<double>();
    for (int i = 5; i < n; ++i) {
      if (c[i] != 0.0) {
        set_error(error, path + ": distortion coefficient " + std::to_string(i) +
                             " is non-zero; only k1, k2, p1, p2, k3 are modelled");
        return std::nullopt;
      }
    }
    const double fx = k.at<double>(0, 0), fy = k.at<double>(1, 1);
    if (!(fx > 0 && fy > 0) || k.at<double>(0, 1) != 0.0) {
      set_error(error, path + ": camera_matrix needs fx, fy > 0 and zero skew");
      return std::nullopt;
    }
    Distortion d{c[0], c[1], c[2], c[3], n >= 5 ? c[4] : 0.0};
    return CameraModel(width, height, fx, fy, k.at<double>(0, 2), k.at<double>(1, 2), d);
  } catch (const std::exception& e) {  // cv::Exception on malformed YAML
    set_error(error, path + ": " + e.what());
    return std::nullopt;
  }
}

bool save_camera_yaml(const CameraModel& camera, const std::string& path, std::string* error) {
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    if (!fs.isOpened()) {
      set_error(error, path + ": cannot open for writing");
      return false;
    }
    cv::Mat k(3, 3, CV_64F);
    const Eigen::Matrix3d km = camera.camera_matrix();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) k.at<double>(r, c) = km(r, c);
    const Distortion& d = camera.distortion();
    cv::Mat dist = (cv::Mat_<double>(1, 5) << d.k1, d.k2, d.p1, d.p2, d.k3);
    fs << "image_width" << camera.width();
    fs << "image_height" << camera.height();
    fs << "camera_matrix" << k;
    fs << "distortion_coefficients" << dist;
    fs.release();
    return true;
  } catch (const std::exception& e) {
    set_error(error, path + ": " + e.what());
    return false;
  }
}

Eigen::Isometry3d camera_mount(const Eigen::Vector3d& position_body, double pitch_down_rad,
                               double yaw_rad) {
  const double ca = std::cos(pitch_down_rad), sa = std::sin(pitch_down_rad);
  // Columns: camera axes expressed in the body frame before the yaw.
  const Eigen::Vector3d z_c(ca, 0, -sa);   // optical axis, forward and down
  const Eigen::Vector3d x_c(0, -1, 0);     // image right = vehicle right
  const Eigen::Vector3d y_c = z_c.cross(x_c);  // image down
  Eigen::Matrix3d r;
  r.col(0) = x_c;
  r.col(1) = y_c;
  r.col(2) = z_c;
  Eigen::Isometry3d body_T_camera = Eigen::Isometry3d::Identity();
  body_T_camera.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix() * r;
  body_T_camera.translation() = position_body;
  return body_T_camera;
}

Eigen::Isometry3d downward_mount(double ahead_m, double height_m) {
  return camera_mount({ahead_m, 0.0, height_m}, M_PI / 2);
}

double tilt_from_height_and_distance(double height_m, double distance_m) {
  return std::atan2(height_m, distance_m);
}

Eigen::Isometry3d world_T_body_from_planar(double x, double y, double theta) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(x, y, 0);
  return t;
}

std::optional<Eigen::Vector2d> pixel_to_ground(const CameraModel& camera,
                                               const Eigen::Isometry3d& world_T_camera,
                                               const Eigen::Vector2d& pixel) {
  const Eigen::Vector3d dir = world_T_camera.linear() * camera.ray(pixel);
  const Eigen::Vector3d c = world_T_camera.translation();
  if (dir.z() >= -1e-12) return std::nullopt;
  const double t = -c.z() / dir.z();
  if (t <= 0) return std::nullopt;
  return Eigen::Vector2d(c.x() + t * dir.x(), c.y() + t * dir.y());
}

std::optional<Eigen::Vector2d> ground_to_pixel(const CameraModel& camera,
                                               const Eigen::Isometry3d& world_T_camera,
                                               const Eigen::Vector2d& ground_xy) {
  const Eigen::Vector3d p_camera = world_T_camera.inverse() * Eigen::Vector3d(ground_xy.x(), ground_xy.y(), 0);
  if (p_camera.z() <= 1e-9) return std::nullopt;
  return camera.project(p_camera);
}

}  // namespace furrow::sim
