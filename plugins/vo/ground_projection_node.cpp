// SPDX-License-Identifier: Apache-2.0
#include "vo/ground_projection_node.hpp"

#include <cmath>
#include <filesystem>

#include <opencv2/core/persistence.hpp>

#include "furrow/plugin.hpp"

namespace furrow::vo {

void GroundProjectionNode::declare(Contract<Params>& c) {
  c.summary("Image flow field (px) -> ground flow field (m, body frame): scale or pinhole model");
  c.description(
      "Each track end is projected onto the ground plane z = 0 of the vehicle body frame (x "
      "forward, y left, origin at the axle centre). model=scale is the thesis' downward camera "
      "with constant metres per pixel (given, or height / focal length); model=pinhole intersects "
      "the pixel ray of a camera `height` m above the ground, `tilt` rad below the horizontal. "
      "Undistort the images first (thesis 4.4.5 step 1).");
  c.thesis("4.3.1, 4.4.3, eq. 4.7-4.9");
  c.example("- id: project\n  type: vo.ground_projection\n"
            "  params: {model: pinhole, calibration: \"${dataset}/calib/down.yaml\", height: 0.6, "
            "ahead: 0.75}\n  inputs: {flow: klt.flow}");
  c.input(kFlowIn);
  c.output(kFlowOut);
  c.param(&Params::model, "model",
          "scale: constant metres per pixel (downward camera, 4.3.1); pinhole: ray / ground "
          "intersection (any tilt, 4.4.3)")
      .choices({"scale", "pinhole"});
  c.param(&Params::calibration, "calibration",
          "OpenCV calibration YAML (camera_matrix, image_width, image_height); scaled to the "
          "image size; \"\" = use fx, fy, cx, cy");
  c.param(&Params::fx, "fx", "focal length along u at the flow's image size; 0 = from calibration")
      .min(0)
      .unit("px");
  c.param(&Params::fy, "fy", "focal length along v; 0 = from calibration").min(0).unit("px");
  c.param(&Params::cx, "cx", "principal point u; < 0 = from calibration, else the image centre")
      .unit("px");
  c.param(&Params::cy, "cy", "principal point v; < 0 = from calibration, else the image centre")
      .unit("px");
  c.param(&Params::metres_per_px_u, "metres_per_px_u",
          "scale model: ground size of a pixel along u (thesis 0.00074 at 640x480); 0 = height / fx")
      .min(0)
      .unit("m/px");
  c.param(&Params::metres_per_px_v, "metres_per_px_v",
          "scale model: ground size of a pixel along v (thesis 0.00072); 0 = height / fy")
      .min(0)
      .unit("m/px");
  c.param(&Params::height, "height", "camera centre above the ground").range(0.01, 20).unit("m");
  // The upper bound allows pi/2 as dataset.yaml writes it (1.5707963267949, rounded up).
  c.param(&Params::tilt, "tilt",
          "optical axis below the horizontal: pi/2 = looking down; eq. 4.7 tilt = atan(H / D)")
      .range(0.01, 1.5707963268)
      .unit("rad");
  c.param(&Params::ahead, "ahead", "camera position ahead of the axle centre").range(-10, 10).unit("m");
  c.param(&Params::lateral, "lateral", "camera position left of the axle centre").range(-10, 10).unit("m");
  c.param(&Params::yaw, "yaw", "camera yaw about the vertical, 0 = image top / optical axis forward")
      .range(-3.15, 3.15)
      .unit("rad");
  c.param(&Params::min_quality, "min_quality", "tracks of lower quality are dropped").range(0, 1);
  c.param(&Params::max_range, "max_range",
          "tracks seen farther than this from the camera's foot point are dropped (tilted "
          "cameras: the far field has little resolution); 0 = no limit")
      .range(0, 1000)
      .unit("m");
}

Status GroundProjectionNode::open(Context& ctx) {
  ctx_ = &ctx;
  if (p_.calibration.empty()) {
    if (p_.model == "pinhole" && (p_.fx <= 0.0 || p_.fy <= 0.0)) {
      return Status::error("model pinhole needs `calibration` or fx and fy > 0");
    }
    if (p_.model == "scale" && (p_.metres_per_px_u <= 0.0 || p_.metres_per_px_v <= 0.0) &&
        (p_.fx <= 0.0 || p_.fy <= 0.0)) {
      return Status::error(
          "model scale needs metres_per_px_u and metres_per_px_v > 0, or a focal length "
          "(`calibration` or fx, fy) to derive them from `height`");
    }
    return Status::ok();
  }
  const std::filesystem::path path = ctx.resolve_path(p_.calibration);
  try {
    cv::FileStorage fs(path.string(), cv::FileStorage::READ);
    if (!fs.isOpened()) return Status::error("calibration: cannot open '" + path.string() + "'");
    cv::Mat k;
    fs["camera_matrix"] >> k;
    int w = 0, h = 0;
    fs["image_width"] >> w;
    fs["image_height"] >> h;
    std::string missing;
    if (k.rows != 3 || k.cols != 3) missing += " camera_matrix (3x3)";
    if (w <= 0) missing += " image_width";
    if (h <= 0) missing += " image_height";
    if (!missing.empty()) {
      return Status::error("calibration '" + path.string() + "': missing or bad" + missing);
    }
    k.convertTo(k, CV_64F);
    calib_k_ = cv::Matx33d(k);
    calib_size_ = cv::Size(w, h);
    if (!(calib_k_(0, 0) > 0.0) || !(calib_k_(1, 1) > 0.0)) {
      return Status::error("calibration '" + path.string() + "': focal lengths must be > 0");
    }
  } catch (const cv::Exception& e) {
    return Status::error("calibration '" + path.string() + "': " + e.what());
  }
  return Status::ok();
}

Status GroundProjectionNode::projector_for(cv::Size size, const GroundProjector** projector) {
  if (projector_ && size == size_) {
    *projector = &*projector_;
    return Status::ok();
  }
  double fx = p_.fx, fy = p_.fy;
  // Without a calibration: the image centre in the pixel-centre convention the calibrations use.
  double cx = 0.5 * (size.width - 1), cy = 0.5 * (size.height - 1);
  if (!calib_size_.empty()) {
    // Pixel-centre convention: (c + 0.5) * s - 0.5 keeps the principal ray through the same scene
    // point when the undistort node resizes.
    const double su = static_cast<double>(size.width) / calib_size_.width;
    const double sv = static_cast<double>(size.height) / calib_size_.height;
    if (fx <= 0.0) fx = calib_k_(0, 0) * su;
    if (fy <= 0.0) fy = calib_k_(1, 1) * sv;
    cx = (calib_k_(0, 2) + 0.5) * su - 0.5;
    cy = (calib_k_(1, 2) + 0.5) * sv - 0.5;
  }
  if (p_.cx >= 0.0) cx = p_.cx;
  if (p_.cy >= 0.0) cy = p_.cy;
  CameraMounting mount;
  mount.x = p_.ahead;
  mount.y = p_.lateral;
  mount.yaw = p_.yaw;
  try {
    if (p_.model == "scale") {
      ScaleModel m;
      m.metres_per_px_u = p_.metres_per_px_u > 0.0 ? p_.metres_per_px_u : p_.height / fx;
      m.metres_per_px_v = p_.metres_per_px_v > 0.0 ? p_.metres_per_px_v : p_.height / fy;
      m.principal_point = cv::Point2d(cx, cy);
      projector_ = GroundProjector::scale(m, mount);
    } else {
      PinholeModel m;
      m.fx = fx;
      m.fy = fy;
      m.cx = cx;
      m.cy = cy;
      m.height = p_.height;
      m.tilt = p_.tilt;
      projector_ = GroundProjector::pinhole(m, mount);
    }
  } catch (const std::exception& e) {
    return Status::error(std::string("projection model: ") + e.what());
  }
  size_ = size;
  *projector = &*projector_;
  return Status::ok();
}

Status GroundProjectionNode::process(const InputSet& in, OutputSet& out) {
  const msg::FlowField& f = *in.get(kFlowIn);
  msg::GroundFlow g;
  g.camera = f.camera;
  g.dt = f.dt;
  g.confidence = std::isfinite(f.confidence) ? f.confidence : 0.0;
  if (f.tracks.empty()) {
    g.confidence = 0.0;
    out.emit(kFlowOut, in.stamp(), std::move(g));
    return Status::ok();
  }
  const GroundProjector* proj = nullptr;
  if (Status s = projector_for(f.image_size, &proj); !s) return s;
  g.tracks.reserve(f.tracks.size());
  std::size_t dropped = 0;
  for (const msg::Track& t : f.tracks) {
    if (!(t.quality >= p_.min_quality)) {
      ++dropped;
      continue;
    }
    const auto p = proj->pixel_to_body(cv::Point2d(t.prev));
    const auto q = proj->pixel_to_body(cv::Point2d(t.cur));
    if (!p || !q || !p->allFinite() || !q->allFinite()) {
      ++dropped;
      continue;
    }
    if (p_.max_range > 0.0) {
      const Eigen::Vector2d foot(p_.ahead, p_.lateral);
      if ((*p - foot).norm() > p_.max_range || (*q - foot).norm() > p_.max_range) {
        ++dropped;
        continue;
      }
    }
    msg::Track m = t;
    m.prev = cv::Point2f(static_cast<float>(p->x()), static_cast<float>(p->y()));
    m.cur = cv::Point2f(static_cast<float>(q->x()), static_cast<float>(q->y()));
    g.tracks.push_back(m);
  }
  if (dropped > 0) ctx_->count("dropped_tracks", static_cast<std::int64_t>(dropped));
  if (g.tracks.empty()) {
    // Every track was below min_quality, off the ground or beyond max_range.
    g.confidence = 0.0;
    ctx_->degraded("all_tracks_dropped");
  }
  out.emit(kFlowOut, in.stamp(), std::move(g));
  return Status::ok();
}

}  // namespace furrow::vo

FURROW_REGISTER_NODE(furrow::vo::GroundProjectionNode, "vo.ground_projection")
