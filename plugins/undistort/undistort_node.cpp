// SPDX-License-Identifier: Apache-2.0
#include "undistort/undistort_node.hpp"

#include <opencv2/imgproc.hpp>

#include "furrow/plugin.hpp"

namespace furrow::undistort {

int interpolation_from_name(const std::string& name) {
  if (name == "nearest") return cv::INTER_NEAREST;
  if (name == "linear") return cv::INTER_LINEAR;
  if (name == "cubic") return cv::INTER_CUBIC;
  return -1;
}

std::string output_size_from_params(int width, int height, cv::Size calibrated, cv::Size* out) {
  if ((width == 0) != (height == 0)) {
    return "width and height must both be set or both be 0 (got " + std::to_string(width) + "x" +
           std::to_string(height) + ")";
  }
  *out = width == 0 ? calibrated : cv::Size(width, height);
  return "";
}

void UndistortNode::declare(Contract<Params>& c) {
  c.summary("Removes lens distortion (precomputed fixed-point remap), optionally resizing")
      .thesis("4.4.5 step 1, 4.3.3.2 (frame size)")
      .description(
          "Reads intrinsics and distortion from an OpenCV calibration YAML once, builds CV_16SC2 "
          "remap tables once and remaps every frame straight to the output size. The output "
          "camera is the calibrated one scaled to width x height, without distortion; "
          "write_calibration saves it for downstream nodes.")
      .example(
          "- id: undistort\n  type: undistort\n  params: {calibration: calib/down.yaml, width: "
          "320, "
          "height: 240}\n  inputs: {in: camera.image}")
      .reentrant();
  c.input(kIn);
  c.output(kOut);
  c.param(&Params::calibration, "calibration",
          "camera calibration YAML (image_width, image_height, camera_matrix, "
          "distortion_coefficients); relative: working dir, else graph folder")
      .required();
  c.param(&Params::camera, "camera",
          "which camera of the file: auto (camera_matrix) or left / right of a stereo file")
      .choices({"auto", "left", "right"});
  c.param(&Params::width, "width", "output width; 0 with height 0 = calibrated size")
      .unit("px")
      .range(0, 16384);
  c.param(&Params::height, "height", "output height; 0 with width 0 = calibrated size")
      .unit("px")
      .range(0, 16384);
  c.param(&Params::alpha, "alpha",
          "output camera: -1 keeps the calibrated camera matrix (scaled); 0..1 as "
          "cv::getOptimalNewCameraMatrix (0 only valid pixels, 1 every source pixel)")
      .range(-1, 1);
  c.param(&Params::interpolation, "interpolation", "remap interpolation")
      .choices({"nearest", "linear", "cubic"});
  c.param(&Params::write_calibration, "write_calibration",
          "if set, write the output camera (scaled intrinsics, zero distortion) to this YAML in "
          "open(); relative: working dir, else graph folder");
}

Status UndistortNode::open(Context& ctx) {
  path_ = ctx.resolve_path(p_.calibration).string();
  interpolation_ = interpolation_from_name(p_.interpolation);
  if (interpolation_ < 0) return Status::error("interpolation: unknown '" + p_.interpolation + "'");
  std::string error;
  auto c = load_camera_calibration(path_, p_.camera == "auto" ? "" : p_.camera, &error);
  if (!c) return Status::error("calibration: " + error);
  calib_ = *c;
  cv::Size out;
  error = output_size_from_params(p_.width, p_.height, calib_.image_size, &out);
  if (!error.empty()) return Status::error(error);
  table_ = make_undistort_maps(calib_, out, p_.alpha);
  if (!p_.write_calibration.empty()) {
    const std::string w = ctx.resolve_path(p_.write_calibration).string();
    std::error_code ec;
    const std::filesystem::path wp(w);
    if (wp.has_parent_path()) std::filesystem::create_directories(wp.parent_path(), ec);
    if (!save_pinhole_yaml(table_.camera_matrix, out, w, &error)) {
      return Status::error("write_calibration: " + error);
    }
  }
  const cv::Mat& k = table_.camera_matrix;
  ctx.info("undistort " + std::to_string(calib_.image_size.width) + "x" +
           std::to_string(calib_.image_size.height) + " -> " + std::to_string(out.width) + "x" +
           std::to_string(out.height) + ", output fx " + std::to_string(k.at<double>(0, 0)) +
           " fy " + std::to_string(k.at<double>(1, 1)) + " cx " +
           std::to_string(k.at<double>(0, 2)) + " cy " + std::to_string(k.at<double>(1, 2)));
  return Status::ok();
}

Status UndistortNode::process(const InputSet& in, OutputSet& out) {
  const msg::ImageFrame& f = *in.get(kIn);
  if (f.image.empty()) {
    return Status::error("frame " + std::to_string(f.index) + " of camera '" + f.camera +
                         "' is empty");
  }
  if (f.image.size() != calib_.image_size) {
    return Status::error("frame " + std::to_string(f.index) + " of camera '" + f.camera + "' is " +
                         std::to_string(f.image.cols) + "x" + std::to_string(f.image.rows) +
                         " but calibration '" + path_ + "' is for " +
                         std::to_string(calib_.image_size.width) + "x" +
                         std::to_string(calib_.image_size.height));
  }
  msg::ImageFrame o;
  o.camera = f.camera;
  o.index = f.index;
  cv::remap(f.image, o.image, table_.map1, table_.map2, interpolation_, cv::BORDER_CONSTANT);
  out.emit(kOut, in.stamp(), std::move(o));
  return Status::ok();
}

}  // namespace furrow::undistort

FURROW_REGISTER_NODE(furrow::undistort::UndistortNode, "undistort")
