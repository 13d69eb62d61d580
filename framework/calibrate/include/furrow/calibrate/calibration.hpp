// SPDX-License-Identifier: Apache-2.0
#pragma once
// Chessboard calibration of one camera or a stereo pair, and the disparity -> range curve of
// thesis 5.5. Plain OpenCV: no framework types, so the CLI, tests and tools share it.
//
// Files are OpenCV FileStorage YAML:
//   mono:   image_width, image_height, camera_matrix (3x3), distortion_coefficients (1x5),
//           plus rms (px) and image_count for the record. The `undistort` node and
//           sim::load_camera_yaml read it.
//   stereo: image_width, image_height, camera_matrix_left, distortion_coefficients_left,
//           camera_matrix_right, distortion_coefficients_right, R, T (right_T_left: a point X in
//           the left camera frame is R X + T in the right one; T in metres), E, F, the
//           rectification R1, R2, P1, P2, Q (cv::stereoRectify, alpha 0) and baseline (|T|, m),
//           plus rms_left, rms_right, rms_stereo. The `stereo.rectify` node reads it.
//   curve:  plain YAML (the stereo plugin reads it with yaml-cpp): model (inverse|poly2),
//           coefficients, disparity_min, disparity_max (px), r_squared, rmse (m), n_points.
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace furrow::calibrate {

struct BoardSpec {
  cv::Size inner_corners{9, 6};  // columns x rows of inner corners
  double square_m = 0.025;       // side of one square
};

// Corners of one image, refined with cornerSubPix.
struct BoardView {
  std::string path;
  bool found = false;
  std::vector<cv::Point2f> corners;
};

// Finds the board in one image (grey or colour). `reason` says why not when found is false.
BoardView detect_board(const cv::Mat& image, const BoardSpec& board, const std::string& path,
                       std::string* reason = nullptr);

// Board corner positions in the board frame (z = 0), metres.
std::vector<cv::Point3f> board_points(const BoardSpec& board);

struct ViewError {
  std::string path;
  double rms_px = 0.0;
};

struct MonoCalibration {
  cv::Size image_size;
  cv::Mat camera_matrix;              // 3x3 CV_64F
  cv::Mat distortion;                 // 1x5 CV_64F (k1, k2, p1, p2, k3)
  double rms_px = 0.0;                // over all corners of all used views
  std::vector<ViewError> per_view;    // used views only
  std::vector<std::string> rejected;  // "path: reason"
};

struct StereoCalibration {
  cv::Size image_size;
  MonoCalibration left, right;      // their per_view/rejected refer to the pairs used
  cv::Mat R, T, E, F;               // right_T_left
  cv::Mat R1, R2, P1, P2, Q;        // cv::stereoRectify, alpha 0 (only valid pixels)
  double rms_px = 0.0;              // stereoCalibrate's RMS over both images of every pair
  std::vector<ViewError> per_pair;  // path = "left | right"
  std::vector<std::string> rejected;
  double baseline_m() const { return T.empty() ? 0.0 : cv::norm(T); }
};

// Views where the board was not found are listed in `rejected`, never silently dropped.
// Returns nullopt (and `error`) with fewer than 3 usable views or images of different sizes.
std::optional<MonoCalibration> calibrate_mono(const std::vector<std::string>& image_paths,
                                              const BoardSpec& board, std::string* error);
// Pairs images by position in the two lists (sorted globs). Calibrates each camera alone, then
// the extrinsics with the intrinsics fixed, then the rectification.
std::optional<StereoCalibration> calibrate_stereo(const std::vector<std::string>& left_paths,
                                                  const std::vector<std::string>& right_paths,
                                                  const BoardSpec& board, std::string* error);

bool save_mono_yaml(const MonoCalibration& c, const std::string& path, std::string* error);
bool save_stereo_yaml(const StereoCalibration& c, const std::string& path, std::string* error);

// Files matching a glob (cv::glob; a folder means every file in it), sorted.
std::vector<std::string> expand_glob(const std::string& pattern);

// ---- disparity -> range (thesis 5.5, eq. 5.12) ---------------------------------------------
// The coefficient lists match the stereo plugin's range-curve reader (plugins/stereo).
enum class CurveModel {
  kInverse,  // range = a / (d - d0) + c   coefficients [a, d0, c]; fitted with c = 0 (eq. 5.12,
             // a = f B, d0 = x0l - x0r)
  kPoly2,    // range = c0 + c1 d + c2 d^2  coefficients [c0, c1, c2]
};
const char* to_string(CurveModel m);
std::optional<CurveModel> parse_curve_model(const std::string& s);

struct RangeCurve {
  CurveModel model = CurveModel::kInverse;
  std::vector<double> coefficients;
  double r_squared = 0.0;  // 1 - SS_res / SS_tot on range
  double rmse_m = 0.0;
  int n_points = 0;
  double disparity_min = 0.0, disparity_max = 0.0;
  // Range at `disparity` px; nullopt where the model is undefined (d <= d0 for inverse).
  std::optional<double> range(double disparity) const;
};

struct RangeSample {
  double disparity = 0.0;  // px
  double range = 0.0;      // m
};

// Reads "disparity,range" lines (an optional header, '#' comments). Errors name file and line.
std::optional<std::vector<RangeSample>> read_range_csv(const std::string& path, std::string* error);
// Least squares on range (inverse: linear fit of 1/range, then Gauss-Newton on range residuals).
std::optional<RangeCurve> fit_range_curve(const std::vector<RangeSample>& samples, CurveModel model,
                                          std::string* error);
bool save_range_curve_yaml(const RangeCurve& c, const std::string& path, std::string* error);
std::optional<RangeCurve> load_range_curve_yaml(const std::string& path, std::string* error);

}  // namespace furrow::calibrate
