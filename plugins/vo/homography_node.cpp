// SPDX-License-Identifier: Apache-2.0
#include "vo/homography_node.hpp"

#include <algorithm>
#include <cmath>

#include "furrow/plugin.hpp"

namespace furrow::vo {

void HomographyNode::declare(Contract<Params>& c) {
  c.summary("Image flow field -> vehicle motion by the ground-plane homography (tilt and height "
            "change included)");
  c.description(
      "Fits the homography of the tracked pixels of a frame pair (RANSAC or LMedS), decomposes it "
      "with the ground normal into the camera's rotation and its translation over the height: "
      "the heading change is the rotation about the ground normal (roll and pitch do not enter "
      "it), the height change is measured from the translation along the normal and tracked. "
      "Replaces vo.ground_projection + vo.icr / vo.rigid_motion where the camera tilts or its "
      "height changes.");
  c.thesis("4.2.2, 4.3.1 (extended)");
  c.example("- id: motion\n  type: vo.homography\n"
            "  params: {calibration: \"${dataset}/calib/down.yaml\", height: 0.6, ahead: 0.75}\n"
            "  inputs: {flow: klt.flow}");
  c.input(kFlow);
  c.output(kDisplacement);
  c.param(&Params::calibration, "calibration",
          "OpenCV calibration YAML (camera_matrix, image_width, image_height), scaled to the "
          "flow's image size; \"\" = use fx, fy, cx, cy");
  c.param(&Params::fx, "fx", "focal length along u at the flow's image size; 0 = from calibration")
      .min(0)
      .unit("px");
  c.param(&Params::fy, "fy", "focal length along v; 0 = from calibration").min(0).unit("px");
  c.param(&Params::cx, "cx", "principal point u; < 0 = from calibration, else the image centre")
      .unit("px");
  c.param(&Params::cy, "cy", "principal point v; < 0 = from calibration, else the image centre")
      .unit("px");
  c.param(&Params::height, "height", "camera centre above the ground at the start")
      .range(0.01, 20)
      .unit("m");
  c.param(&Params::tilt, "tilt",
          "nominal optical axis below the horizontal (pi/2 = looking down): gives the ground "
          "normal the homography is decomposed with")
      .range(0.01, 1.5707963268)
      .unit("rad");
  c.param(&Params::ahead, "ahead", "camera position ahead of the axle centre").range(-10, 10).unit("m");
  c.param(&Params::lateral, "lateral", "camera position left of the axle centre").range(-10, 10).unit("m");
  c.param(&Params::yaw, "yaw", "camera yaw about the vertical, 0 = image top forward")
      .range(-3.15, 3.15)
      .unit("rad");
  c.param(&Params::robust, "robust",
          "ransac: inliers within ransac_threshold px (fast); lmeds: least median of squares (no "
          "threshold, up to 50 % outliers, slower)",
          {{"ransac", HomographyRobust::kRansac}, {"lmeds", HomographyRobust::kLmeds}});
  c.param(&Params::ransac_threshold, "ransac_threshold", "RANSAC reprojection error of an inlier")
      .range(0.01, 100)
      .unit("px");
  c.param(&Params::max_iterations, "max_iterations", "RANSAC / LMedS iterations at most")
      .range(1, 100000);
  c.param(&Params::min_points, "min_tracks",
          "fewer tracks or inliers give zero motion with confidence 0")
      .range(4, 100000);
  c.param(&Params::max_rotation, "max_rotation",
          "a frame pair rotating more than this (all axes) is a failed fit (zero confidence)")
      .range(0, 3.14)
      .unit("rad");
  c.param(&Params::max_height_change, "max_height_change",
          "a frame pair whose height ratio differs from 1 by more is a failed fit")
      .range(0, 10);
  c.param(&Params::height_mode, "height_mode",
          "tracked: the height follows the measured height changes (pulled back to `height` with "
          "height_time_constant); fixed: always `height`")
      .choices({"tracked", "fixed"});
  c.param(&Params::height_time_constant, "height_time_constant",
          "tracked: time constant of the pull back to `height` (against drift); 0 = none")
      .range(0, 1e6)
      .unit("s");
  c.param(&Params::min_variance, "min_variance", "variance floor").range(0, 1).unit("m^2");
}

Status HomographyNode::open(Context& ctx) {
  ctx_ = &ctx;
  height_ = p_.height;
  if (p_.calibration.empty()) {
    if (p_.fx <= 0.0 || p_.fy <= 0.0) {
      return Status::error("vo.homography needs `calibration` or fx and fy > 0");
    }
    return Status::ok();
  }
  return load_camera_matrix(ctx.resolve_path(p_.calibration), calib_k_, calib_size_);
}

cv::Matx33d HomographyNode::camera_matrix(cv::Size size) const {
  cv::Matx33d k(p_.fx, 0.0, 0.5 * (size.width - 1), 0.0, p_.fy, 0.5 * (size.height - 1), 0, 0, 1);
  if (!calib_size_.empty()) {
    const cv::Matx33d s = scale_camera_matrix(calib_k_, calib_size_, size);
    k(0, 2) = s(0, 2);
    k(1, 2) = s(1, 2);
    if (p_.fx <= 0.0) k(0, 0) = s(0, 0);
    if (p_.fy <= 0.0) k(1, 1) = s(1, 1);
  }
  if (p_.cx >= 0.0) k(0, 2) = p_.cx;
  if (p_.cy >= 0.0) k(1, 2) = p_.cy;
  return k;
}

Status HomographyNode::process(const InputSet& in, OutputSet& out) {
  const msg::FlowField& f = *in.get(kFlow);
  const bool first = first_;
  first_ = false;
  prev_px_.clear();
  cur_px_.clear();
  for (const msg::Track& t : f.tracks) {
    if (!std::isfinite(t.prev.x) || !std::isfinite(t.prev.y) || !std::isfinite(t.cur.x) ||
        !std::isfinite(t.cur.y)) {
      continue;
    }
    prev_px_.push_back(t.prev);
    cur_px_.push_back(t.cur);
  }
  msg::GroundDisplacement g = no_motion(f.camera);
  if (static_cast<int>(prev_px_.size()) < p_.min_points || !(f.confidence > 0.0)) {
    report_no_motion(*ctx_, f, prev_px_.size(), static_cast<std::size_t>(p_.min_points), first);
    out.emit(kDisplacement, in.stamp(), g);
    return Status::ok();
  }
  const cv::Matx33d k = camera_matrix(f.image_size);
  const cv::Vec3d normal = ground_normal_for_tilt(p_.tilt);
  const cv::Vec3d forward = forward_for_tilt(p_.tilt);
  const PlaneMotion m = estimate_plane_motion(prev_px_, cur_px_, k, normal, forward, p_);
  if (!m.valid) {
    ctx_->degraded("fit_failed");
    out.emit(kDisplacement, in.stamp(), g);
    return Status::ok();
  }
  // The camera foot point's displacement in body(k-1) axes, then the body's: a point fixed on the
  // body at the mounting (ahead, lateral) moved by d_cam, so T = mount + d_cam - R(dtheta) mount.
  const double h = height_;
  const double cyaw = std::cos(p_.yaw), syaw = std::sin(p_.yaw);
  const Eigen::Vector2d d_cam(h * (cyaw * m.ground.x() - syaw * m.ground.y()),
                              h * (syaw * m.ground.x() + cyaw * m.ground.y()));
  const double th = m.dtheta;
  const Eigen::Vector2d mount(p_.ahead, p_.lateral);
  const Eigen::Vector2d r_mount(std::cos(th) * mount.x() - std::sin(th) * mount.y(),
                                std::sin(th) * mount.x() + std::cos(th) * mount.y());
  const Eigen::Vector2d t = mount + d_cam - r_mount;
  g.dx = t.x();
  g.dy = t.y();
  g.dtheta = th;
  // First-order uncertainty from the reprojection error: sigma_px / f per normalised coordinate,
  // spread over the tracked points (heading) and their number (translation).
  const double fpx = 0.5 * (k(0, 0) + k(1, 1));
  const double sigma_n = std::max(m.rms_px, 0.05) / fpx;
  double cx = 0.0, cy = 0.0;
  for (const auto& p : cur_px_) {
    cx += p.x;
    cy += p.y;
  }
  cx /= cur_px_.size();
  cy /= cur_px_.size();
  double spread = 0.0;
  for (const auto& p : cur_px_) spread += (std::pow(p.x - cx, 2) + std::pow(p.y - cy, 2));
  spread /= fpx * fpx;
  const double n_in = std::max(1, m.inliers);
  g.var_dtheta = std::max(sigma_n * sigma_n / std::max(spread * m.inlier_ratio, 1e-12),
                          p_.min_variance);
  g.var_dx = g.var_dy = std::max(h * h * sigma_n * sigma_n / n_in, p_.min_variance);
  g.confidence = std::clamp(f.confidence * m.inlier_ratio, 0.0, 1.0);
  if (!displacement_is_finite(g)) {
    ctx_->degraded("non_finite");
    out.emit(kDisplacement, in.stamp(), no_motion(f.camera));
    return Status::ok();
  }
  if (p_.height_mode == "tracked") {
    height_ *= m.height_ratio;
    if (p_.height_time_constant > 0.0 && f.dt > 0.0) {
      height_ += (p_.height - height_) * (1.0 - std::exp(-f.dt / p_.height_time_constant));
    }
    height_ = std::clamp(height_, 0.01, 20.0);
  }
  out.emit(kDisplacement, in.stamp(), g);
  return Status::ok();
}

}  // namespace furrow::vo

FURROW_REGISTER_NODE(furrow::vo::HomographyNode, "vo.homography")
