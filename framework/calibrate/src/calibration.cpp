// SPDX-License-Identifier: Apache-2.0
#include "furrow/calibrate/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace furrow::calibrate {
namespace fs = std::filesystem;

namespace {

void set_error(std::string* error, const std::string& message) {
  if (error) *error = message;
}

bool is_image_file(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" ||
         ext == ".tiff" || ext == ".pgm" || ext == ".ppm";
}

double view_rms(const std::vector<cv::Point3f>& object, const std::vector<cv::Point2f>& image,
                const cv::Mat& rvec, const cv::Mat& tvec, const cv::Mat& k, const cv::Mat& d) {
  std::vector<cv::Point2f> projected;
  cv::projectPoints(object, rvec, tvec, k, d, projected);
  double sum = 0.0;
  for (std::size_t i = 0; i < image.size(); ++i) {
    const cv::Point2f e = projected[i] - image[i];
    sum += e.x * e.x + e.y * e.y;
  }
  return image.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(image.size()));
}

// Detects the board in every image; fills `views` (found or not) and `size`.
bool detect_all(const std::vector<std::string>& paths, const BoardSpec& board,
                std::vector<BoardView>* views, cv::Size* size, std::string* error) {
  views->clear();
  for (const std::string& path : paths) {
    const cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (image.empty()) {
      BoardView v;
      v.path = path;
      views->push_back(v);
      continue;
    }
    if (size->empty()) {
      *size = image.size();
    } else if (image.size() != *size) {
      set_error(error, path + ": image is " + std::to_string(image.cols) + "x" +
                           std::to_string(image.rows) + ", the others are " +
                           std::to_string(size->width) + "x" + std::to_string(size->height));
      return false;
    }
    views->push_back(detect_board(image, board, path));
  }
  return true;
}

std::string list_rejected(const std::vector<std::string>& rejected) {
  std::string s;
  for (std::size_t i = 0; i < rejected.size() && i < 20; ++i) s += "\n  rejected " + rejected[i];
  if (rejected.size() > 20) s += "\n  ... and " + std::to_string(rejected.size() - 20) + " more";
  return s;
}

std::string rejection_reason(const std::string& path) {
  const cv::Mat probe = cv::imread(path, cv::IMREAD_GRAYSCALE);
  return probe.empty() ? "cannot read image" : "board not found";
}

bool run_mono(const std::vector<std::vector<cv::Point2f>>& corners,
              const std::vector<std::string>& paths, const BoardSpec& board, cv::Size size,
              MonoCalibration* out) {
  const std::vector<std::vector<cv::Point3f>> object(corners.size(), board_points(board));
  cv::Mat k, d;
  std::vector<cv::Mat> rvecs, tvecs;
  out->rms_px = cv::calibrateCamera(
      object, corners, size, k, d, rvecs, tvecs, 0,
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-12));
  out->image_size = size;
  out->camera_matrix = k;
  d.reshape(1, 1).convertTo(out->distortion, CV_64F);
  out->per_view.clear();
  for (std::size_t i = 0; i < corners.size(); ++i) {
    out->per_view.push_back({paths[i], view_rms(object[i], corners[i], rvecs[i], tvecs[i], k, d)});
  }
  return std::isfinite(out->rms_px);
}

}  // namespace

std::vector<cv::Point3f> board_points(const BoardSpec& board) {
  std::vector<cv::Point3f> pts;
  for (int r = 0; r < board.inner_corners.height; ++r) {
    for (int c = 0; c < board.inner_corners.width; ++c) {
      pts.emplace_back(static_cast<float>(c * board.square_m),
                       static_cast<float>(r * board.square_m), 0.f);
    }
  }
  return pts;
}

BoardView detect_board(const cv::Mat& image, const BoardSpec& board, const std::string& path,
                       std::string* reason) {
  BoardView v;
  v.path = path;
  if (image.empty()) {
    set_error(reason, "empty image");
    return v;
  }
  cv::Mat grey;
  if (image.channels() == 1) {
    grey = image;
  } else {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  }
  if (grey.depth() != CV_8U) grey.convertTo(grey, CV_8U);
  v.found = cv::findChessboardCorners(grey, board.inner_corners, v.corners,
                                      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
  if (!v.found) {
    v.corners.clear();
    set_error(reason, "board not found");
    return v;
  }
  // The refinement window must stay well inside one square: a fixed 11x11 half-window (OpenCV's
  // sample) lets corners of a distant or oblique board (squares ~20 px) snap to a neighbour's
  // edges and costs over 1 px on such views (pairs 02 and 13 of the OpenCV stereo set).
  double spacing = 1e9;
  const int cols = board.inner_corners.width;
  for (std::size_t i = 0; i < v.corners.size(); ++i) {
    if ((i + 1) % cols != 0)
      spacing = std::min(spacing, double(cv::norm(v.corners[i + 1] - v.corners[i])));
    if (i + cols < v.corners.size())
      spacing = std::min(spacing, double(cv::norm(v.corners[i + cols] - v.corners[i])));
  }
  const int half = std::clamp(static_cast<int>(0.35 * spacing), 3, 11);
  cv::cornerSubPix(grey, v.corners, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 40, 0.001));
  return v;
}

std::vector<std::string> expand_glob(const std::string& pattern) {
  std::vector<std::string> out;
  std::error_code ec;
  if (fs::is_directory(pattern, ec)) {
    for (const auto& e : fs::directory_iterator(pattern, ec)) {
      if (e.is_regular_file() && is_image_file(e.path())) out.push_back(e.path().string());
    }
  } else {
    try {
      std::vector<cv::String> found;
      cv::glob(pattern, found, false);
      out.assign(found.begin(), found.end());
    } catch (const std::exception&) {
      out.clear();  // a folder that does not exist: no matches
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::optional<MonoCalibration> calibrate_mono(const std::vector<std::string>& image_paths,
                                              const BoardSpec& board, std::string* error) {
  try {
    std::vector<BoardView> views;
    cv::Size size;
    if (!detect_all(image_paths, board, &views, &size, error)) return std::nullopt;
    MonoCalibration result;
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<std::string> used;
    for (const BoardView& v : views) {
      if (v.found) {
        corners.push_back(v.corners);
        used.push_back(v.path);
      } else {
        result.rejected.push_back(v.path + ": " + rejection_reason(v.path));
      }
    }
    if (corners.size() < 3) {
      set_error(error, "only " + std::to_string(corners.size()) + " of " +
                           std::to_string(image_paths.size()) +
                           " images show the board; calibration needs at least 3" +
                           list_rejected(result.rejected));
      return std::nullopt;
    }
    if (!run_mono(corners, used, board, size, &result)) {
      set_error(error, "calibration did not converge");
      return std::nullopt;
    }
    return result;
  } catch (const std::exception& e) {
    set_error(error, std::string("calibration failed: ") + e.what());
    return std::nullopt;
  }
}

std::optional<StereoCalibration> calibrate_stereo(const std::vector<std::string>& left_paths,
                                                  const std::vector<std::string>& right_paths,
                                                  const BoardSpec& board, std::string* error) {
  if (left_paths.size() != right_paths.size()) {
    set_error(error, std::to_string(left_paths.size()) + " left images but " +
                         std::to_string(right_paths.size()) +
                         " right images; pairs are matched by "
                         "sorted position, so the counts must agree");
    return std::nullopt;
  }
  try {
    std::vector<BoardView> lv, rv;
    cv::Size size;
    if (!detect_all(left_paths, board, &lv, &size, error)) return std::nullopt;
    cv::Size rsize;
    if (!detect_all(right_paths, board, &rv, &rsize, error)) return std::nullopt;
    if (!rsize.empty() && !size.empty() && rsize != size) {
      set_error(error, "left images are " + std::to_string(size.width) + "x" +
                           std::to_string(size.height) + ", right images " +
                           std::to_string(rsize.width) + "x" + std::to_string(rsize.height));
      return std::nullopt;
    }
    StereoCalibration result;
    std::vector<std::vector<cv::Point2f>> lc, rc;
    std::vector<std::string> lused, rused;
    for (std::size_t i = 0; i < lv.size(); ++i) {
      if (lv[i].found && rv[i].found) {
        lc.push_back(lv[i].corners);
        rc.push_back(rv[i].corners);
        lused.push_back(lv[i].path);
        rused.push_back(rv[i].path);
        continue;
      }
      std::string why;
      if (!lv[i].found) why += "left " + rejection_reason(lv[i].path);
      if (!rv[i].found)
        why += std::string(why.empty() ? "" : ", ") + "right " + rejection_reason(rv[i].path);
      result.rejected.push_back(lv[i].path + " | " + rv[i].path + ": " + why);
    }
    if (lc.size() < 3) {
      set_error(error, "only " + std::to_string(lc.size()) + " of " +
                           std::to_string(left_paths.size()) +
                           " pairs show the board in both images; calibration needs at least 3" +
                           list_rejected(result.rejected));
      return std::nullopt;
    }
    if (!run_mono(lc, lused, board, size, &result.left) ||
        !run_mono(rc, rused, board, size, &result.right)) {
      set_error(error, "single-camera calibration did not converge");
      return std::nullopt;
    }
    result.image_size = size;
    const std::vector<std::vector<cv::Point3f>> object(lc.size(), board_points(board));
    cv::Mat k1 = result.left.camera_matrix.clone(), d1 = result.left.distortion.clone();
    cv::Mat k2 = result.right.camera_matrix.clone(), d2 = result.right.distortion.clone();
    // Refine intrinsics and extrinsics together, starting from the single-camera solutions.
    result.rms_px = cv::stereoCalibrate(
        object, lc, rc, k1, d1, k2, d2, size, result.R, result.T, result.E, result.F,
        cv::CALIB_USE_INTRINSIC_GUESS,
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-10));
    if (!std::isfinite(result.rms_px)) {
      set_error(error, "stereo calibration did not converge");
      return std::nullopt;
    }
    result.left.camera_matrix = k1;
    result.left.distortion = d1.reshape(1, 1);
    result.right.camera_matrix = k2;
    result.right.distortion = d2.reshape(1, 1);
    cv::stereoRectify(k1, d1, k2, d2, size, result.R, result.T, result.R1, result.R2, result.P1,
                      result.P2, result.Q, cv::CALIB_ZERO_DISPARITY, 0.0);
    for (std::size_t i = 0; i < lc.size(); ++i) {
      cv::Mat rvec, tvec;
      cv::solvePnP(object[i], lc[i], k1, d1, rvec, tvec);
      cv::Mat rl;
      cv::Rodrigues(rvec, rl);
      cv::Mat rr = result.R * rl, tr = result.R * tvec + result.T, rvec_r;
      cv::Rodrigues(rr, rvec_r);
      const double el = view_rms(object[i], lc[i], rvec, tvec, k1, d1);
      const double er = view_rms(object[i], rc[i], rvec_r, tr, k2, d2);
      result.per_pair.push_back(
          {lused[i] + " | " + rused[i], std::sqrt(0.5 * (el * el + er * er))});
    }
    return result;
  } catch (const std::exception& e) {
    set_error(error, std::string("stereo calibration failed: ") + e.what());
    return std::nullopt;
  }
}

bool save_mono_yaml(const MonoCalibration& c, const std::string& path, std::string* error) {
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    if (!fs.isOpened()) {
      set_error(error, path + ": cannot write");
      return false;
    }
    fs << "image_width" << c.image_size.width;
    fs << "image_height" << c.image_size.height;
    fs << "camera_matrix" << c.camera_matrix;
    fs << "distortion_coefficients" << c.distortion;
    fs << "rms" << c.rms_px;
    fs << "image_count" << static_cast<int>(c.per_view.size());
    return true;
  } catch (const std::exception& e) {
    set_error(error, path + ": " + e.what());
    return false;
  }
}

bool save_stereo_yaml(const StereoCalibration& c, const std::string& path, std::string* error) {
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    if (!fs.isOpened()) {
      set_error(error, path + ": cannot write");
      return false;
    }
    fs << "image_width" << c.image_size.width;
    fs << "image_height" << c.image_size.height;
    fs << "camera_matrix_left" << c.left.camera_matrix;
    fs << "distortion_coefficients_left" << c.left.distortion;
    fs << "camera_matrix_right" << c.right.camera_matrix;
    fs << "distortion_coefficients_right" << c.right.distortion;
    fs << "R" << c.R << "T" << c.T << "E" << c.E << "F" << c.F;
    fs << "R1" << c.R1 << "R2" << c.R2 << "P1" << c.P1 << "P2" << c.P2 << "Q" << c.Q;
    fs << "baseline" << c.baseline_m();
    fs << "rms_left" << c.left.rms_px << "rms_right" << c.right.rms_px << "rms_stereo" << c.rms_px;
    fs << "pair_count" << static_cast<int>(c.per_pair.size());
    return true;
  } catch (const std::exception& e) {
    set_error(error, path + ": " + e.what());
    return false;
  }
}

}  // namespace furrow::calibrate
