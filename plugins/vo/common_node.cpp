// SPDX-License-Identifier: Apache-2.0
#include "vo/common_node.hpp"

#include <cmath>
#include <opencv2/core/persistence.hpp>

namespace furrow::vo {

FrameGate::Verdict FrameGate::check(Context& ctx, Timestamp stamp, const cv::Mat& image) {
  if (has_prev_ && stamp <= prev_stamp_) {
    ctx.warning("frame at " + std::to_string(stamp) + " ns is not after the previous one (" +
                std::to_string(prev_stamp_) + " ns): rejected");
    ctx.count("out_of_order");
    return Verdict::kReject;
  }
  dt_ = has_prev_ ? to_seconds(stamp - prev_stamp_) : 0.0;
  has_prev_ = true;
  prev_stamp_ = stamp;
  if (image.empty()) return Verdict::kAccept;  // handled by the trackers (zero motion)
  const cv::Size size = image.size();
  if (!size_.empty() && size != size_) {
    ctx.warning("frame size changed from " + std::to_string(size_.width) + "x" +
                std::to_string(size_.height) + " to " + std::to_string(size.width) + "x" +
                std::to_string(size.height) + " at " + std::to_string(stamp) +
                " ns: tracking restarts");
    ctx.count("size_changes");
    size_ = size;
    return Verdict::kSizeChanged;
  }
  size_ = size;
  return Verdict::kAccept;
}

msg::GroundDisplacement no_motion(const std::string& camera) {
  msg::GroundDisplacement d;
  d.camera = camera;
  return d;
}

void report_no_motion(Context& ctx, const msg::FlowTracks& f, std::size_t usable,
                      std::size_t min_tracks, bool first_field) {
  if (f.tracks.empty() || usable == 0) {
    if (!first_field) ctx.degraded("no_tracks");
  } else if (usable < min_tracks) {
    ctx.degraded("too_few_tracks");
  } else {
    ctx.degraded("zero_confidence");
  }
}

MotionStatistics motion_statistics(const std::vector<Eigen::Vector2d>& prev,
                                   const std::vector<Eigen::Vector2d>& cur, double dtheta,
                                   VarianceMode mode, double min_variance, double fallback_var) {
  MotionStatistics s;
  const double c = std::cos(dtheta), sn = std::sin(dtheta);
  std::vector<Eigen::Vector2d> d;
  d.reserve(prev.size());
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < prev.size() && i < cur.size(); ++i) {
    const Eigen::Vector2d& q = cur[i];
    d.push_back(prev[i] - Eigen::Vector2d(c * q.x() - sn * q.y(), sn * q.x() + c * q.y()));
    centroid += q;
  }
  FusionParams fp;
  fp.variance = mode;
  fp.min_variance = min_variance;
  const DisplacementMeasurement m = summarize_displacements(d, fp);
  if (!m.valid) {
    s.var_dx = s.var_dy = std::max(fallback_var, min_variance);
    s.var_dtheta = s.var_dx / 0.01;  // about 10 cm lever arm
    return s;
  }
  s.var_dx = m.variance.x();
  s.var_dy = m.variance.y();
  centroid /= static_cast<double>(d.size());
  double spread = 0.0;
  for (std::size_t i = 0; i < d.size(); ++i) spread += (cur[i] - centroid).squaredNorm();
  // Residual variance per axis (sample mode: of one vector), turned into the heading variance of
  // a least-squares rotation fit over all vectors.
  const double sigma2 = 0.5 * (m.variance.x() + m.variance.y()) *
                        (mode == VarianceMode::kOfMean ? static_cast<double>(d.size()) : 1.0);
  s.var_dtheta = std::max(sigma2 / std::max(spread, 1e-12), min_variance);
  if (mode == VarianceMode::kSample) s.var_dtheta *= static_cast<double>(d.size());
  return s;
}

Status load_camera_matrix(const std::filesystem::path& path, cv::Matx33d& k, cv::Size& size) {
  try {
    cv::FileStorage fs(path.string(), cv::FileStorage::READ);
    if (!fs.isOpened()) return Status::error("calibration: cannot open '" + path.string() + "'");
    cv::Mat m;
    fs["camera_matrix"] >> m;
    int w = 0, h = 0;
    fs["image_width"] >> w;
    fs["image_height"] >> h;
    std::string missing;
    if (m.rows != 3 || m.cols != 3) missing += " camera_matrix (3x3)";
    if (w <= 0) missing += " image_width";
    if (h <= 0) missing += " image_height";
    if (!missing.empty()) {
      return Status::error("calibration '" + path.string() + "': missing or bad" + missing);
    }
    m.convertTo(m, CV_64F);
    k = cv::Matx33d(m);
    size = cv::Size(w, h);
    if (!(k(0, 0) > 0.0) || !(k(1, 1) > 0.0)) {
      return Status::error("calibration '" + path.string() + "': focal lengths must be > 0");
    }
  } catch (const cv::Exception& e) {
    return Status::error("calibration '" + path.string() + "': " + e.what());
  }
  return Status::ok();
}

cv::Matx33d scale_camera_matrix(const cv::Matx33d& k, cv::Size calibrated, cv::Size size) {
  const double su = static_cast<double>(size.width) / calibrated.width;
  const double sv = static_cast<double>(size.height) / calibrated.height;
  return cv::Matx33d(k(0, 0) * su, 0.0, (k(0, 2) + 0.5) * su - 0.5,  //
                     0.0, k(1, 1) * sv, (k(1, 2) + 0.5) * sv - 0.5,  //
                     0.0, 0.0, 1.0);
}

VarianceMode parse_variance_mode(const std::string& s) {
  return s == "of_mean" ? VarianceMode::kOfMean : VarianceMode::kSample;
}

bool displacement_is_finite(const msg::GroundDisplacement& d) {
  return std::isfinite(d.dx) && std::isfinite(d.dy) && std::isfinite(d.dtheta) &&
         std::isfinite(d.var_dx) && std::isfinite(d.var_dy) && std::isfinite(d.var_dtheta) &&
         std::isfinite(d.confidence);
}

}  // namespace furrow::vo
