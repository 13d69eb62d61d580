// SPDX-License-Identifier: Apache-2.0
#include "io/import/calibration.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include <opencv2/core/persistence.hpp>

#include "io/import/text_table.hpp"

namespace furrow::importer {

namespace fs = std::filesystem;

namespace {

std::string at(const fs::path& file, const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  if (m.is_null()) return file.string();
  return file.string() + ":" + std::to_string(m.line + 1);
}

std::vector<double> numbers(const fs::path& file, const YAML::Node& n, const char* what) {
  if (!n.IsSequence()) throw ImportError(at(file, n) + ": '" + what + "' must be a list of numbers");
  std::vector<double> v;
  for (const auto& e : n) {
    try {
      v.push_back(e.as<double>());
    } catch (const YAML::Exception&) {
      throw ImportError(at(file, e) + ": '" + what + "' holds '" + e.Scalar() +
                        "', not a number");
    }
  }
  return v;
}

void check_model(const fs::path& file, const YAML::Node& n, const char* key) {
  if (!n) return;
  const std::string m = lower(n.as<std::string>(""));
  if (m.empty() || m == "plumb_bob" || m == "radtan" || m == "radial-tangential" ||
      m == "rational_polynomial" || m == "none") {
    return;
  }
  throw ImportError(at(file, n) + ": " + key + " '" + m +
                    "' is not supported: Furrow undistorts with OpenCV's k1 k2 p1 p2 k3 model "
                    "(plumb_bob / radtan); convert the calibration or recalibrate with "
                    "`furrow calibrate`");
}

void set_intrinsics(io::CameraCalibration& c, double fx, double fy, double cx, double cy) {
  c.camera_matrix = cv::Matx33d(fx, 0, cx, 0, fy, cy, 0, 0, 1);
}

void check(const fs::path& file, const io::CameraCalibration& c) {
  if (c.width <= 0 || c.height <= 0) {
    throw ImportError(file.string() + ": no image size (image_width/image_height or resolution)");
  }
  if (!(c.camera_matrix(0, 0) > 0) || !(c.camera_matrix(1, 1) > 0)) {
    throw ImportError(file.string() + ": focal lengths must be > 0");
  }
}

void set_distortion(io::CameraCalibration& c, const std::vector<double>& d, const fs::path& file) {
  if (d.size() > 5 && std::any_of(d.begin() + 5, d.end(), [](double x) { return x != 0.0; })) {
    throw ImportError(file.string() + ": " + std::to_string(d.size()) +
                      " distortion coefficients; Furrow uses k1 k2 p1 p2 k3 (5)");
  }
  c.distortion.assign(5, 0.0);
  for (std::size_t i = 0; i < d.size() && i < 5; ++i) c.distortion[i] = d[i];
}

ImportedCalibration read_opencv(const fs::path& file) {
  ImportedCalibration out;
  out.format = "opencv";
  try {
    cv::FileStorage fs(file.string(), cv::FileStorage::READ);
    if (!fs.isOpened()) throw ImportError(file.string() + ": OpenCV cannot read it");
    cv::Mat k, d;
    for (const char* name : {"camera_matrix", "cameraMatrix", "K", "M1"}) {
      if (k.empty()) fs[name] >> k;
    }
    for (const char* name : {"distortion_coefficients", "dist_coeffs", "distCoeffs", "D", "D1"}) {
      if (d.empty()) fs[name] >> d;
    }
    if (k.rows != 3 || k.cols != 3) {
      throw ImportError(file.string() + ": no 3x3 camera_matrix (or cameraMatrix, K)");
    }
    k.convertTo(k, CV_64F);
    out.calib.camera_matrix = cv::Matx33d(k);
    std::vector<double> dv;
    if (!d.empty()) {
      d.convertTo(d, CV_64F);
      dv.assign(d.begin<double>(), d.end<double>());
    }
    set_distortion(out.calib, dv, file);
    fs["image_width"] >> out.calib.width;
    fs["image_height"] >> out.calib.height;
    if (out.calib.width <= 0) {
      cv::Mat size;
      fs["image_size"] >> size;  // some tools write [w, h]
      if (size.total() == 2) {
        size.convertTo(size, CV_64F);
        out.calib.width = static_cast<int>(size.at<double>(0));
        out.calib.height = static_cast<int>(size.at<double>(1));
      }
    }
  } catch (const cv::Exception& e) {
    throw ImportError(file.string() + ": " + e.what());
  }
  check(file, out.calib);
  return out;
}

ImportedCalibration read_kalibr_like(const fs::path& file, const YAML::Node& cam,
                                     const std::string& format) {
  ImportedCalibration out;
  out.format = format;
  if (const YAML::Node m = cam["camera_model"]) {
    const std::string model = lower(m.as<std::string>(""));
    if (model != "pinhole") {
      throw ImportError(at(file, m) + ": camera_model '" + model +
                        "' is not supported (Furrow projects with a pinhole model)");
    }
  }
  check_model(file, cam["distortion_model"], "distortion_model");
  const std::vector<double> in = numbers(file, cam["intrinsics"], "intrinsics");
  if (in.size() != 4) {
    throw ImportError(at(file, cam["intrinsics"]) + ": intrinsics must be [fu, fv, pu, pv]");
  }
  set_intrinsics(out.calib, in[0], in[1], in[2], in[3]);
  const YAML::Node dn = cam["distortion_coeffs"] ? cam["distortion_coeffs"]
                                                  : cam["distortion_coefficients"];
  if (dn) set_distortion(out.calib, numbers(file, dn, "distortion_coeffs"), file);
  const std::vector<double> res = numbers(file, cam["resolution"], "resolution");
  if (res.size() != 2) throw ImportError(at(file, cam["resolution"]) + ": resolution must be [w, h]");
  out.calib.width = static_cast<int>(res[0]);
  out.calib.height = static_cast<int>(res[1]);
  // EuRoC: T_BS {rows: 4, cols: 4, data: [...]} is body_T_sensor. (Kalibr's T_cam_imu is the
  // inverse relation and names the IMU, not a vehicle body: not used.)
  if (const YAML::Node tbs = cam["T_BS"]) {
    const std::vector<double> d = numbers(file, tbs["data"], "T_BS.data");
    if (d.size() != 16) throw ImportError(at(file, tbs) + ": T_BS.data must have 16 numbers");
    out.has_body_T_camera = true;
    std::copy(d.begin(), d.end(), out.body_T_camera);
  }
  check(file, out.calib);
  return out;
}

ImportedCalibration read_ros(const fs::path& file, const YAML::Node& y) {
  ImportedCalibration out;
  out.format = "ros";
  check_model(file, y["distortion_model"], "distortion_model");
  const YAML::Node k = y["camera_matrix"];
  const std::vector<double> kd = numbers(file, k["data"], "camera_matrix.data");
  if (kd.size() != 9) {
    throw ImportError(at(file, k["data"]) + ": camera_matrix.data must have 9 numbers");
  }
  out.calib.camera_matrix = cv::Matx33d(kd.data());
  if (const YAML::Node d = y["distortion_coefficients"]) {
    set_distortion(out.calib, numbers(file, d["data"], "distortion_coefficients.data"), file);
  }
  try {
    out.calib.width = y["image_width"].as<int>(0);
    out.calib.height = y["image_height"].as<int>(0);
  } catch (const YAML::Exception& e) {
    throw ImportError(file.string() + ":" + std::to_string(e.mark.line + 1) +
                      ": image_width/image_height must be integers");
  }
  check(file, out.calib);
  return out;
}

}  // namespace

ImportedCalibration read_calibration(const fs::path& file, const std::string& camera) {
  std::ifstream in(file);
  if (!in) throw ImportError(file.string() + ": cannot open (the camera calibration)");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  // OpenCV FileStorage files start with "%YAML:1.0" (which yaml-cpp refuses) and tag matrices
  // !!opencv-matrix.
  if (text.rfind("%YAML:1.0", 0) == 0 || text.find("!!opencv-matrix") != std::string::npos ||
      text.find("opencv-matrix") != std::string::npos || file.extension() == ".xml") {
    return read_opencv(file);
  }
  YAML::Node y;
  try {
    y = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ImportError(file.string() + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  if (!y.IsMap()) throw ImportError(file.string() + ": not a calibration (expected a YAML mapping)");
  if (y["camera_matrix"] && y["camera_matrix"]["data"]) return read_ros(file, y);
  if (y["intrinsics"]) return read_kalibr_like(file, y, "euroc");
  if (y[camera]) {
    if (!y[camera]["intrinsics"]) {
      throw ImportError(at(file, y[camera]) + ": camera '" + camera + "' has no intrinsics");
    }
    return read_kalibr_like(file, y[camera], "kalibr");
  }
  if (y["cam0"]) {
    throw ImportError(file.string() + ": no camera '" + camera + "' in this camchain");
  }
  if (y["camera_matrix"]) return read_opencv(file);
  throw ImportError(file.string() +
                    ": not a calibration Furrow reads (OpenCV FileStorage, ROS camera_info, "
                    "Kalibr camchain or EuRoC sensor.yaml)");
}

}  // namespace furrow::importer
