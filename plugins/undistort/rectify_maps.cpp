// SPDX-License-Identifier: Apache-2.0
#include "undistort/rectify_maps.hpp"

#include <cmath>
#include <exception>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace furrow::undistort {

namespace {

void set_error(std::string* error, const std::string& message) {
  if (error) *error = message;
}

// Reads a matrix of the given shape (rows/cols <= 0: any) as CV_64F; "" or a message.
std::string read_mat(const cv::FileStorage& fs, const std::string& key, int rows, int cols,
                     cv::Mat* out) {
  const cv::FileNode n = fs[key];
  if (n.empty()) return "missing '" + key + "'";
  cv::Mat m;
  n >> m;
  if (m.empty()) return "'" + key + "' is not a matrix";
  if ((rows > 0 && m.rows != rows) || (cols > 0 && m.cols != cols)) {
    return "'" + key + "' must be " + std::to_string(rows) + "x" + std::to_string(cols) + ", got " +
           std::to_string(m.rows) + "x" + std::to_string(m.cols);
  }
  m.convertTo(*out, CV_64F);
  if (!cv::checkRange(*out)) return "'" + key + "' has non-finite entries";
  return "";
}

std::string check_camera(const CameraCalibration& c, const std::string& suffix) {
  const cv::Mat& k = c.camera_matrix;
  if (!(k.at<double>(0, 0) > 0 && k.at<double>(1, 1) > 0) || k.at<double>(2, 2) != 1.0) {
    return "camera_matrix" + suffix + " needs fx, fy > 0 and a last row 0 0 1";
  }
  const int n = static_cast<int>(c.distortion.total());
  if (!(n == 4 || n == 5 || n == 8 || n == 12 || n == 14)) {
    return "distortion_coefficients" + suffix + " must have 4, 5, 8, 12 or 14 entries, got " +
           std::to_string(n);
  }
  return "";
}

std::string read_camera(const cv::FileStorage& fs, const std::string& suffix,
                        CameraCalibration* c) {
  std::string e = read_mat(fs, "camera_matrix" + suffix, 3, 3, &c->camera_matrix);
  if (e.empty()) e = read_mat(fs, "distortion_coefficients" + suffix, -1, -1, &c->distortion);
  if (e.empty()) {
    c->distortion = c->distortion.reshape(1, 1);
    e = check_camera(*c, suffix);
  }
  return e;
}

std::string read_size(const cv::FileStorage& fs, cv::Size* size) {
  if (fs["image_width"].empty() || fs["image_height"].empty()) {
    return "missing 'image_width' / 'image_height'";
  }
  *size = cv::Size(static_cast<int>(fs["image_width"]), static_cast<int>(fs["image_height"]));
  if (size->width <= 0 || size->height <= 0 || size->width > 65536 || size->height > 65536) {
    return "image size " + std::to_string(size->width) + "x" + std::to_string(size->height) +
           " is not plausible";
  }
  return "";
}

int interp_map_type(MapType t) { return t == MapType::kFixedPoint ? CV_16SC2 : CV_32FC1; }

}  // namespace

std::optional<CameraCalibration> load_camera_calibration(const std::string& path,
                                                         const std::string& side,
                                                         std::string* error) {
  try {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) {  // before OpenCV logs its own error
      set_error(error, path + ": no such calibration file");
      return std::nullopt;
    }
    cv::FileStorage fs(path, cv::FileStorage::READ);
    if (!fs.isOpened()) {
      set_error(error, path + ": cannot open calibration file");
      return std::nullopt;
    }
    CameraCalibration c;
    std::string e = read_size(fs, &c.image_size);
    if (e.empty()) {
      if (side.empty() && fs["camera_matrix"].empty() && !fs["camera_matrix_left"].empty()) {
        e = "this is a stereo calibration (camera_matrix_left/_right): choose camera: left or "
            "right";
      } else {
        e = read_camera(fs, side.empty() ? "" : "_" + side, &c);
      }
    }
    if (!e.empty()) {
      set_error(error, path + ": " + e);
      return std::nullopt;
    }
    return c;
  } catch (const std::exception& ex) {  // cv::Exception on malformed YAML
    set_error(error, path + ": " + ex.what());
    return std::nullopt;
  }
}

std::optional<StereoCalibrationFile> load_stereo_calibration(const std::string& path,
                                                             std::string* error) {
  try {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) {  // before OpenCV logs its own error
      set_error(error, path + ": no such stereo calibration file");
      return std::nullopt;
    }
    cv::FileStorage fs(path, cv::FileStorage::READ);
    if (!fs.isOpened()) {
      set_error(error, path + ": cannot open stereo calibration file");
      return std::nullopt;
    }
    StereoCalibrationFile c;
    std::string e = read_size(fs, &c.image_size);
    if (e.empty()) e = read_camera(fs, "_left", &c.left);
    if (e.empty()) e = read_camera(fs, "_right", &c.right);
    if (e.empty()) e = read_mat(fs, "R", 3, 3, &c.R);
    if (e.empty()) e = read_mat(fs, "T", -1, -1, &c.T);
    if (e.empty() && c.T.total() != 3) e = "'T' must have 3 entries";
    if (e.empty()) e = read_mat(fs, "R1", 3, 3, &c.R1);
    if (e.empty()) e = read_mat(fs, "R2", 3, 3, &c.R2);
    if (e.empty()) e = read_mat(fs, "P1", 3, 4, &c.P1);
    if (e.empty()) e = read_mat(fs, "P2", 3, 4, &c.P2);
    if (e.empty()) e = read_mat(fs, "Q", 4, 4, &c.Q);
    if (!e.empty()) {
      set_error(error, path + ": " + e);
      return std::nullopt;
    }
    c.left.image_size = c.right.image_size = c.image_size;
    c.baseline_m = fs["baseline"].empty() ? cv::norm(c.T) : static_cast<double>(fs["baseline"]);
    return c;
  } catch (const std::exception& ex) {
    set_error(error, path + ": " + ex.what());
    return std::nullopt;
  }
}

cv::Mat scale_camera_matrix(const cv::Mat& k, cv::Size from, cv::Size to) {
  cv::Mat s = k.clone();
  const double sx = static_cast<double>(to.width) / from.width;
  const double sy = static_cast<double>(to.height) / from.height;
  s.at<double>(0, 0) *= sx;
  s.at<double>(0, 1) *= sx;
  s.at<double>(0, 2) = (k.at<double>(0, 2) + 0.5) * sx - 0.5;
  s.at<double>(1, 1) *= sy;
  s.at<double>(1, 2) = (k.at<double>(1, 2) + 0.5) * sy - 0.5;
  return s;
}

cv::Mat scale_projection_matrix(const cv::Mat& p, cv::Size from, cv::Size to) {
  const double sx = static_cast<double>(to.width) / from.width;
  const double sy = static_cast<double>(to.height) / from.height;
  // Rows of P in pixel units: u' = sx u + (sx - 1) / 2 (times w), v' likewise.
  cv::Mat a = (cv::Mat_<double>(3, 3) << sx, 0, 0.5 * sx - 0.5, 0, sy, 0.5 * sy - 0.5, 0, 0, 1);
  return a * p;
}

RemapTable make_undistort_maps(const CameraCalibration& c, cv::Size output_size, double alpha,
                               MapType type) {
  RemapTable t;
  t.output_size = output_size.empty() ? c.image_size : output_size;
  if (alpha < 0) {
    t.camera_matrix = scale_camera_matrix(c.camera_matrix, c.image_size, t.output_size);
  } else {
    t.camera_matrix = cv::getOptimalNewCameraMatrix(c.camera_matrix, c.distortion, c.image_size,
                                                    std::min(alpha, 1.0), t.output_size);
  }
  cv::initUndistortRectifyMap(c.camera_matrix, c.distortion, cv::Mat(), t.camera_matrix,
                              t.output_size, interp_map_type(type), t.map1, t.map2);
  return t;
}

StereoMaps make_stereo_maps(const StereoCalibrationFile& c, cv::Size output_size, MapType type) {
  StereoMaps m;
  const cv::Size out = output_size.empty() ? c.image_size : output_size;
  m.P1 = scale_projection_matrix(c.P1, c.image_size, out);
  m.P2 = scale_projection_matrix(c.P2, c.image_size, out);
  // Q maps (u, v, d, 1) -> homogeneous 3-D; with u = (u' - ox) / sx, d = d' / sx at the new size.
  const double sx = static_cast<double>(out.width) / c.image_size.width;
  const double sy = static_cast<double>(out.height) / c.image_size.height;
  const double ox = 0.5 * sx - 0.5, oy = 0.5 * sy - 0.5;
  cv::Mat a = (cv::Mat_<double>(4, 4) << 1 / sx, 0, 0, -ox / sx, 0, 1 / sy, 0, -oy / sy, 0, 0,
               1 / sx, 0, 0, 0, 0, 1);
  m.Q = c.Q * a;
  m.baseline_m = c.baseline_m;
  const auto build = [&](const CameraCalibration& cam, const cv::Mat& r, const cv::Mat& p,
                         RemapTable* t) {
    t->output_size = out;
    t->camera_matrix = p(cv::Rect(0, 0, 3, 3)).clone();
    cv::initUndistortRectifyMap(cam.camera_matrix, cam.distortion, r, p, out, interp_map_type(type),
                                t->map1, t->map2);
  };
  build(c.left, c.R1, m.P1, &m.left);
  build(c.right, c.R2, m.P2, &m.right);
  return m;
}

bool save_pinhole_yaml(const cv::Mat& camera_matrix, cv::Size size, const std::string& path,
                       std::string* error) {
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    if (!fs.isOpened()) {
      set_error(error, path + ": cannot write calibration file");
      return false;
    }
    fs << "image_width" << size.width << "image_height" << size.height;
    fs << "camera_matrix" << camera_matrix;
    fs << "distortion_coefficients" << cv::Mat::zeros(1, 5, CV_64F);
    return true;
  } catch (const std::exception& e) {
    set_error(error, path + ": " + e.what());
    return false;
  }
}

bool save_rectified_stereo_yaml(const StereoMaps& m, cv::Size size, const std::string& path,
                                std::string* error) {
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    if (!fs.isOpened()) {
      set_error(error, path + ": cannot write calibration file");
      return false;
    }
    fs << "image_width" << size.width << "image_height" << size.height;
    fs << "camera_matrix" << m.left.camera_matrix;
    fs << "distortion_coefficients" << cv::Mat::zeros(1, 5, CV_64F);
    fs << "P1" << m.P1 << "P2" << m.P2 << "Q" << m.Q << "baseline" << m.baseline_m;
    return true;
  } catch (const std::exception& e) {
    set_error(error, path + ": " + e.what());
    return false;
  }
}

}  // namespace furrow::undistort
