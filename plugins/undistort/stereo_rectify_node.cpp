// SPDX-License-Identifier: Apache-2.0
#include "undistort/stereo_rectify_node.hpp"

#include <opencv2/imgproc.hpp>

#include "furrow/plugin.hpp"
#include "undistort/undistort_node.hpp"

namespace furrow::undistort {

void StereoRectifyNode::declare(Contract<Params>& c) {
  c.summary("Undistorts and rectifies a stereo pair (rows aligned), optionally resizing")
      .thesis("5.5, eq. 5.8, 5.12")
      .description(
          "Reads the stereo calibration that `furrow calibrate stereo` writes, builds CV_16SC2 "
          "remap tables for both cameras once and remaps each pair straight to the output size. "
          "write_calibration saves the rectified P1, P2, Q and baseline at the output size.")
      .example(
          "- id: rectify\n  type: stereo.rectify\n  params: {calibration: calib/station.yaml}\n"
          "  inputs: {in: station.pair}")
      .reentrant();
  c.input(kIn);
  c.output(kOut);
  c.param(&Params::calibration, "calibration",
          "stereo calibration YAML from `furrow calibrate stereo`; relative: working dir, else "
          "graph folder")
      .required();
  c.param(&Params::width, "width", "output width; 0 with height 0 = calibrated size")
      .unit("px")
      .range(0, 16384);
  c.param(&Params::height, "height", "output height; 0 with width 0 = calibrated size")
      .unit("px")
      .range(0, 16384);
  c.param(&Params::interpolation, "interpolation", "remap interpolation")
      .choices({"nearest", "linear", "cubic"});
  c.param(&Params::write_calibration, "write_calibration",
          "if set, write the rectified geometry (camera_matrix, P1, P2, Q, baseline) at the "
          "output size to this YAML in open(); relative: working dir, else graph folder");
}

Status StereoRectifyNode::open(Context& ctx) {
  path_ = ctx.resolve_path(p_.calibration).string();
  interpolation_ = interpolation_from_name(p_.interpolation);
  if (interpolation_ < 0) return Status::error("interpolation: unknown '" + p_.interpolation + "'");
  std::string error;
  auto c = load_stereo_calibration(path_, &error);
  if (!c) return Status::error("calibration: " + error);
  calib_ = *c;
  cv::Size out;
  error = output_size_from_params(p_.width, p_.height, calib_.image_size, &out);
  if (!error.empty()) return Status::error(error);
  maps_ = make_stereo_maps(calib_, out);
  if (!p_.write_calibration.empty()) {
    const std::string w = ctx.resolve_path(p_.write_calibration).string();
    std::error_code ec;
    const std::filesystem::path wp(w);
    if (wp.has_parent_path()) std::filesystem::create_directories(wp.parent_path(), ec);
    if (!save_rectified_stereo_yaml(maps_, out, w, &error)) {
      return Status::error("write_calibration: " + error);
    }
  }
  ctx.info("rectify " + std::to_string(calib_.image_size.width) + "x" +
           std::to_string(calib_.image_size.height) + " -> " + std::to_string(out.width) + "x" +
           std::to_string(out.height) + ", f " + std::to_string(maps_.P1.at<double>(0, 0)) +
           " px, baseline " + std::to_string(maps_.baseline_m) + " m");
  return Status::ok();
}

Status StereoRectifyNode::process(const InputSet& in, OutputSet& out) {
  const msg::ImagePair& pair = *in.get(kIn);
  for (const msg::ImageFrame* f : {&pair.left, &pair.right}) {
    const char* side = f == &pair.left ? "left" : "right";
    if (f->image.empty()) {
      return Status::error(std::string(side) + " image of pair " + std::to_string(f->index) +
                           " is empty");
    }
    if (f->image.size() != calib_.image_size) {
      return Status::error(std::string(side) + " image of pair " + std::to_string(f->index) +
                           " is " + std::to_string(f->image.cols) + "x" +
                           std::to_string(f->image.rows) + " but calibration '" + path_ +
                           "' is for " + std::to_string(calib_.image_size.width) + "x" +
                           std::to_string(calib_.image_size.height));
    }
  }
  msg::ImagePair o;
  o.left.camera = pair.left.camera;
  o.left.index = pair.left.index;
  o.right.camera = pair.right.camera;
  o.right.index = pair.right.index;
  cv::remap(pair.left.image, o.left.image, maps_.left.map1, maps_.left.map2, interpolation_,
            cv::BORDER_CONSTANT);
  cv::remap(pair.right.image, o.right.image, maps_.right.map1, maps_.right.map2, interpolation_,
            cv::BORDER_CONSTANT);
  out.emit(kOut, in.stamp(), std::move(o));
  return Status::ok();
}

}  // namespace furrow::undistort

FURROW_REGISTER_NODE(furrow::undistort::StereoRectifyNode, "stereo.rectify")
