// SPDX-License-Identifier: Apache-2.0
#pragma once
// Helpers shared by the vo.* node wrappers (no node of their own). Pixel flow (msg::FlowField)
// and ground flow (msg::GroundFlow, metres, body frame) are distinct message types, so a motion
// node fed pixels is refused when the graph is loaded (furrow/msg/image.hpp).
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "vo/camera_fusion.hpp"

namespace furrow::vo {

// A square cv::Size (an LK window) given as its side in px, as every vo.* node takes it.
inline constexpr ParamConverter<cv::Size, int> kSquareSize{
    [](const cv::Size& s) { return s.width; },
    [](const int& side) { return cv::Size(side, side); }};

// Per-stream bookkeeping of an image node: rejects frames whose stamp is not after the previous
// accepted one (counted "out_of_order" warning) and notices frame size changes (counted
// "size_changes" warning; the caller resets its tracker).
class FrameGate {
 public:
  enum class Verdict { kAccept, kReject, kSizeChanged };
  Verdict check(Context& ctx, Timestamp stamp, const cv::Mat& image);
  // Seconds since the previous accepted frame (0 for the first one). Valid after kAccept/kSizeChanged.
  double dt() const { return dt_; }

 private:
  bool has_prev_ = false;
  Timestamp prev_stamp_ = 0;
  cv::Size size_;
  double dt_ = 0.0;
};

// Zero motion, zero confidence: what a motion node emits when it has nothing to say.
msg::GroundDisplacement no_motion(const std::string& camera);

// Tells the runtime (Context::degraded) why a motion node emits no motion for field `f`, of which
// `usable` tracks were usable: "no_tracks", "too_few_tracks" (fewer than `min_tracks`) or
// "zero_confidence". A field without tracks is not reported when it is the first the node sees
// (`first_field`): the first frame of a stream has nothing to be tracked from.
void report_no_motion(Context& ctx, const msg::FlowTracks& f, std::size_t usable,
                      std::size_t min_tracks, bool first_field);

struct MotionStatistics {
  double var_dx = 0.0, var_dy = 0.0, var_dtheta = 0.0;
};

// Variances of a rigid body motion (dx, dy, dtheta) estimated from ground correspondences
// prev_i ~ R cur_i + t. The translation variance comes from the spread of the per-vector
// displacements prev_i - R cur_i (thesis 4.4.5 step 4, `mode` sample or of-mean); the heading
// variance is the first-order least-squares one, sigma^2 / sum |cur_i - mean(cur)|^2, with sigma^2
// the per-axis residual variance. With fewer than 2 vectors `fallback_var` (m^2) is used.
MotionStatistics motion_statistics(const std::vector<Eigen::Vector2d>& prev,
                                   const std::vector<Eigen::Vector2d>& cur, double dtheta,
                                   VarianceMode mode, double min_variance, double fallback_var);

VarianceMode parse_variance_mode(const std::string& s);

// The camera matrix and its image size from an OpenCV calibration YAML (camera_matrix,
// image_width, image_height); the error names the file and what is missing.
Status load_camera_matrix(const std::filesystem::path& path, cv::Matx33d& k, cv::Size& size);
// That camera matrix for an image of `size` (the undistort node may resize), in the pixel-centre
// convention: c' = (c + 0.5) * scale - 0.5.
cv::Matx33d scale_camera_matrix(const cv::Matx33d& k, cv::Size calibrated, cv::Size size);

// Replaces non-finite fields of a displacement by zero motion with zero confidence.
bool displacement_is_finite(const msg::GroundDisplacement& d);

}  // namespace furrow::vo
