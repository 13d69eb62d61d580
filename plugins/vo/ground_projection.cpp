// SPDX-License-Identifier: Apache-2.0
#include "vo/ground_projection.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <stdexcept>

namespace furrow::vo {

PinholeModel PinholeModel::from_fov(cv::Size image, double hfov, double vfov, double height,
                                    double tilt) {
  PinholeModel m;
  m.cx = image.width / 2.0;
  m.cy = image.height / 2.0;
  m.fx = m.cx / std::tan(hfov / 2.0);
  m.fy = m.cy / std::tan(vfov / 2.0);
  m.height = height;
  m.tilt = tilt;
  return m;
}

GroundProjector GroundProjector::scale(const ScaleModel& model, const CameraMounting& mounting) {
  if (!(model.metres_per_px_u > 0.0) || !(model.metres_per_px_v > 0.0)) {
    throw std::invalid_argument("ScaleModel: metres per pixel must be > 0");
  }
  GroundProjector p;
  p.kind_ = Kind::kScale;
  p.scale_ = model;
  p.mounting_ = mounting;
  return p;
}

GroundProjector GroundProjector::pinhole(const PinholeModel& model,
                                         const CameraMounting& mounting) {
  if (!(model.fx > 0.0) || !(model.fy > 0.0) || !(model.height > 0.0)) {
    throw std::invalid_argument("PinholeModel: fx, fy and height must be > 0");
  }
  GroundProjector p;
  p.kind_ = Kind::kPinhole;
  p.pinhole_ = model;
  p.mounting_ = mounting;
  // Camera axes in a yaw-free body frame: optical axis forward and `tilt` down, image x to the
  // right (-y), image y down the image (perpendicular to the axis in the vertical plane).
  const double ca = std::cos(model.tilt), sa = std::sin(model.tilt);
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d(0.0, -1.0, 0.0);
  r.col(1) = Eigen::Vector3d(-sa, 0.0, -ca);
  r.col(2) = Eigen::Vector3d(ca, 0.0, -sa);
  const Eigen::Matrix3d yaw =
      Eigen::AngleAxisd(mounting.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  p.body_R_camera_ = yaw * r;
  return p;
}

std::optional<Eigen::Vector2d> GroundProjector::pixel_to_body(const cv::Point2d& px) const {
  if (!std::isfinite(px.x) || !std::isfinite(px.y)) return std::nullopt;
  Eigen::Vector2d local;  // yaw-free offset from the camera foot point
  if (kind_ == Kind::kScale) {
    // Image top is forward, image right is the vehicle's right (-y).
    local = Eigen::Vector2d(-(px.y - scale_.principal_point.y) * scale_.metres_per_px_v,
                            -(px.x - scale_.principal_point.x) * scale_.metres_per_px_u);
  } else {
    const Eigen::Vector3d ray_cam((px.x - pinhole_.cx) / pinhole_.fx,
                                  (px.y - pinhole_.cy) / pinhole_.fy, 1.0);
    const Eigen::Vector3d ray = body_R_camera_ * ray_cam;
    if (ray.z() >= -1e-12) return std::nullopt;  // at or above the horizon
    const double lambda = pinhole_.height / -ray.z();
    return Eigen::Vector2d(mounting_.x + lambda * ray.x(), mounting_.y + lambda * ray.y());
  }
  const double c = std::cos(mounting_.yaw), s = std::sin(mounting_.yaw);
  return Eigen::Vector2d(mounting_.x + c * local.x() - s * local.y(),
                         mounting_.y + s * local.x() + c * local.y());
}

std::optional<cv::Point2d> GroundProjector::body_to_pixel(const Eigen::Vector2d& ground) const {
  if (!ground.allFinite()) return std::nullopt;
  const Eigen::Vector2d rel(ground.x() - mounting_.x, ground.y() - mounting_.y);
  if (kind_ == Kind::kScale) {
    const double c = std::cos(mounting_.yaw), s = std::sin(mounting_.yaw);
    const Eigen::Vector2d local(c * rel.x() + s * rel.y(), -s * rel.x() + c * rel.y());
    return cv::Point2d(scale_.principal_point.x - local.y() / scale_.metres_per_px_u,
                       scale_.principal_point.y - local.x() / scale_.metres_per_px_v);
  }
  const Eigen::Vector3d in_body(rel.x(), rel.y(), -pinhole_.height);
  const Eigen::Vector3d cam = body_R_camera_.transpose() * in_body;
  if (cam.z() <= 1e-12) return std::nullopt;
  return cv::Point2d(pinhole_.cx + pinhole_.fx * cam.x() / cam.z(),
                     pinhole_.cy + pinhole_.fy * cam.y() / cam.z());
}

double tilt_from_principal_ray(double height, double distance) {
  return std::atan2(height, distance);  // eq. 4.7: tan(alpha) = H / D
}

double ray_angle_below_principal(double v, int rows, double vfov) {
  // eq. 4.8: tan(beta) = (2v - V) tan(VFOV / 2) / V
  return std::atan((2.0 * v - rows) * std::tan(vfov / 2.0) / rows);
}

std::optional<double> forward_distance(double v, int rows, double vfov, double height,
                                       double tilt) {
  const double angle = tilt + ray_angle_below_principal(v, rows, vfov);
  if (!(angle > 0.0)) return std::nullopt;
  return height / std::tan(angle);  // eq. 4.9: y = H / tan(alpha + beta)
}

GroundFlow project_flow(const std::vector<Track>& tracks, const GroundProjector& projector) {
  GroundFlow flow;
  flow.prev.reserve(tracks.size());
  flow.cur.reserve(tracks.size());
  flow.ids.reserve(tracks.size());
  for (const Track& t : tracks) {
    const auto p = projector.pixel_to_body(t.prev_pt);
    const auto q = projector.pixel_to_body(t.cur_pt);
    if (!p || !q) continue;
    flow.prev.push_back(*p);
    flow.cur.push_back(*q);
    flow.ids.push_back(t.id);
  }
  return flow;
}

BodyMotion estimate_body_motion(const GroundFlow& flow, const RigidFitParams& fit) {
  BodyMotion out;
  if (flow.prev.empty() || flow.prev.size() != flow.cur.size()) return out;
  // Map current positions onto previous ones: that transform is the vehicle's motion.
  const RigidMotion2D m = fit_rigid_motion(flow.cur, flow.prev, fit);
  if (!m.valid) {
    if (flow.prev.size() == 1) {  // one vector: translation only
      out.dx = flow.prev[0].x() - flow.cur[0].x();
      out.dy = flow.prev[0].y() - flow.cur[0].y();
      out.displacements.push_back(flow.prev[0] - flow.cur[0]);
      out.inlier_ratio = 1.0;
      out.valid = true;
    }
    return out;
  }
  out.dx = m.translation.x();
  out.dy = m.translation.y();
  out.dtheta = m.angle;
  out.inlier_ratio = m.inlier_ratio;
  out.rms_residual = m.rms_residual;
  const double c = std::cos(m.angle), s = std::sin(m.angle);
  for (std::size_t i = 0; i < flow.prev.size(); ++i) {
    if (!m.inlier_mask[i]) continue;
    const Eigen::Vector2d& q = flow.cur[i];
    out.displacements.push_back(flow.prev[i] -
                                Eigen::Vector2d(c * q.x() - s * q.y(), s * q.x() + c * q.y()));
  }
  out.valid = true;
  return out;
}

}  // namespace furrow::vo
