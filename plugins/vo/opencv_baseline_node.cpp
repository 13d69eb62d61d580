// SPDX-License-Identifier: Apache-2.0
#include "vo/opencv_baseline_node.hpp"

#include <algorithm>
#include <cmath>

#include "furrow/plugin.hpp"

namespace furrow::vo {

void OpenCvBaselineNode::declare(Contract<Params>& c) {
  c.summary("Plain OpenCV VO per frame pair (GFTT + LK + estimateAffinePartial2D), the baseline");
  c.description(
      "The measuring stick of docs/vo.md: fresh Shi-Tomasi corners in the previous frame, "
      "pyramidal LK into the current one, a RANSAC similarity fit. Emitted as a grid of flow "
      "vectors moved by that similarity, for vo.ground_projection + vo.rigid_motion.");
  c.example("- id: flow\n  type: vo.opencv_baseline\n  inputs: {image: undistort.out}");
  c.input(kImage);
  c.output(kFlow);
  c.param(&Params::max_corners, "max_corners", "goodFeaturesToTrack maxCorners").range(2, 10000);
  c.param(&Params::quality_level, "quality_level", "goodFeaturesToTrack qualityLevel")
      .range(1e-6, 1.0);
  c.param(&Params::min_distance, "min_distance", "goodFeaturesToTrack minDistance")
      .range(0, 200)
      .unit("px");
  c.param(&Params::block_size, "block_size", "goodFeaturesToTrack blockSize").range(1, 31).unit("px");
  c.param(&Params::win_size, "win_size", "calcOpticalFlowPyrLK window side").range(3, 101).unit("px");
  c.param(&Params::max_level, "max_level", "calcOpticalFlowPyrLK maxLevel").range(0, 8);
  c.param(&Params::ransac_threshold, "ransac_threshold",
          "estimateAffinePartial2D ransacReprojThreshold")
      .range(1e-3, 100)
      .unit("px");
  c.param(&Params::min_inliers, "min_inliers", "fewer RANSAC inliers: no fit").range(2, 10000);
  c.param(&Params::grid, "grid", "lattice side of the emitted vectors").range(2, 50);
}

OpenCvBaselineNode::OpenCvBaselineNode(const Params& p) : p_(p), core_(p) {}

Status OpenCvBaselineNode::open(Context& ctx) {
  ctx_ = &ctx;
  return Status::ok();
}

Status OpenCvBaselineNode::process(const InputSet& in, OutputSet& out) {
  const msg::ImageFrame& frame = *in.get(kImage);
  const FrameGate::Verdict v = gate_.check(*ctx_, in.stamp(), frame.image);
  if (v == FrameGate::Verdict::kReject) return Status::ok();
  if (v == FrameGate::Verdict::kSizeChanged) core_.reset();
  msg::FlowField field;
  field.camera = frame.camera;
  field.image_size = frame.image.size();
  field.dt = gate_.dt();
  if (frame.image.empty()) {
    ctx_->degraded("empty_frame");
    out.emit(kFlow, in.stamp(), std::move(field));
    return Status::ok();
  }
  const SimilarityMotion m = core_.process(frame.image);
  if (m.valid) {
    // cur = A prev  =>  prev = A^-1 cur, sampled on a lattice inside the image.
    const cv::Matx22d L(m.affine(0, 0), m.affine(0, 1), m.affine(1, 0), m.affine(1, 1));
    const cv::Vec2d t(m.affine(0, 2), m.affine(1, 2));
    const cv::Matx22d Li = L.inv();
    const double q = m.tracked > 0 ? static_cast<double>(m.inliers) / m.tracked : 0.0;
    const int n = p_.grid;
    const double w = field.image_size.width - 1.0, h = field.image_size.height - 1.0;
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        const cv::Vec2d cur(w * (0.1 + 0.8 * j / (n - 1)), h * (0.1 + 0.8 * i / (n - 1)));
        const cv::Vec2d prev = Li * (cur - t);
        msg::Track k;
        k.cur = cv::Point2f(static_cast<float>(cur[0]), static_cast<float>(cur[1]));
        k.prev = cv::Point2f(static_cast<float>(prev[0]), static_cast<float>(prev[1]));
        k.quality = static_cast<float>(std::clamp(q, 0.0, 1.0));
        k.id = i * n + j;
        k.age = 1;
        field.tracks.push_back(k);
      }
    }
    field.confidence = std::clamp(q, 0.0, 1.0);
  } else if (!m.reset) {
    ctx_->degraded(m.tracked < 2 ? "no_tracks" : "no_fit");
  }
  out.emit(kFlow, in.stamp(), std::move(field));
  return Status::ok();
}

}  // namespace furrow::vo

FURROW_REGISTER_NODE(furrow::vo::OpenCvBaselineNode, "vo.opencv_baseline")
