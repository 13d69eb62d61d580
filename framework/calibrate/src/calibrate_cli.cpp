// SPDX-License-Identifier: Apache-2.0
#include "calibrate_cli.hpp"

#include <cmath>
#include <exception>
#include <iomanip>
#include <map>
#include <optional>
#include <sstream>

#include "furrow/calibrate/calibration.hpp"

namespace furrow::calibrate {

namespace {

constexpr const char* kUsage = R"(usage:
  furrow calibrate mono   --images GLOB --pattern COLSxROWS --square M --out FILE
  furrow calibrate stereo --left GLOB --right GLOB --pattern COLSxROWS --square M --out FILE
  furrow calibrate range-curve --csv FILE --out FILE [--model inverse|poly2]

mono         calibrate one camera from chessboard images; writes image_width, image_height,
             camera_matrix, distortion_coefficients (the file `undistort` reads)
stereo       calibrate a stereo pair (images paired by sorted order); writes both cameras'
             intrinsics, R, T, E, F, the rectification R1, R2, P1, P2, Q and the baseline (the
             file `stereo.rectify` reads)
range-curve  fit range = f(disparity) to measured (disparity px, range m) pairs (thesis 5.5) and
             report R^2; writes model, coefficients, disparity_min/max, r_squared, rmse (the
             file stereo.range_bearing reads)

options:
  --images GLOB      image files: a glob ('calib/left*.png', quote it) or a folder
  --left, --right    the two cameras' images; the n-th left goes with the n-th right
  --pattern WxH      inner corners per row x per column, e.g. 9x6 (default 9x6)
  --square M         side of one square in metres (default 0.025)
  --out FILE         output YAML (OpenCV FileStorage)
  --csv FILE         range-curve input: lines 'disparity,range' (optional header, '#' comments)
  --model NAME       range-curve model: inverse (range = a / (d - d0), eq. 5.12, default)
                     or poly2 (c0 + c1 d + c2 d^2)
  -h, --help         this text

Images where the board is not found are listed and left out. Every used image is listed with
its RMS reprojection error.
exit status: 0 success, 1 data error, 2 usage error
See docs/calibration.md.
)";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Args {
  std::string mode;
  std::map<std::string, std::string> opts;
  bool help = false;
};

Args parse(const std::vector<std::string>& args) {
  static const char* kKnown[] = {"--images", "--left", "--right", "--pattern",
                                 "--square", "--out",  "--csv",   "--model"};
  Args a;
  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string opt = args[i];
    if (opt == "-h" || opt == "--help") {
      a.help = true;
      continue;
    }
    if (opt.rfind("--", 0) != 0) {
      if (!a.mode.empty()) throw UsageError("unexpected argument '" + opt + "'");
      a.mode = opt;
      continue;
    }
    std::string value;
    bool inline_value = false;
    if (const auto eq = opt.find('='); eq != std::string::npos) {
      value = opt.substr(eq + 1);
      opt.resize(eq);
      inline_value = true;
    }
    bool known = false;
    for (const char* k : kKnown) known = known || opt == k;
    if (!known) throw UsageError("unknown option '" + opt + "'");
    if (!inline_value) {
      if (i + 1 >= args.size()) throw UsageError(opt + " needs a value");
      value = args[++i];
    }
    a.opts[opt] = value;
  }
  return a;
}

std::string need(const Args& a, const std::string& opt) {
  auto it = a.opts.find(opt);
  if (it == a.opts.end() || it->second.empty()) throw UsageError(a.mode + " needs " + opt);
  return it->second;
}

BoardSpec board_from(const Args& a) {
  BoardSpec b;
  if (auto it = a.opts.find("--pattern"); it != a.opts.end()) {
    int w = 0, h = 0;
    char x = 0, rest = 0;
    std::istringstream in(it->second);
    if (!(in >> w >> x >> h) || (x != 'x' && x != 'X') || (in >> rest) || w < 2 || h < 2) {
      throw UsageError("--pattern must be COLSxROWS of inner corners (both >= 2), e.g. 9x6; got '" +
                       it->second + "'");
    }
    b.inner_corners = cv::Size(w, h);
  }
  if (auto it = a.opts.find("--square"); it != a.opts.end()) {
    std::size_t pos = 0;
    double s = 0;
    try {
      s = std::stod(it->second, &pos);
    } catch (const std::exception&) {
      pos = 0;
    }
    if (pos != it->second.size() || !(s > 0) || !std::isfinite(s)) {
      throw UsageError("--square must be a positive length in metres, got '" + it->second + "'");
    }
    b.square_m = s;
  }
  return b;
}

std::vector<std::string> images_for(const std::string& opt, const std::string& pattern) {
  std::vector<std::string> paths = expand_glob(pattern);
  if (paths.empty()) throw std::runtime_error(opt + " '" + pattern + "' matches no files");
  return paths;
}

void print_intrinsics(std::ostream& out, const char* label, const MonoCalibration& c) {
  out << label << "fx " << c.camera_matrix.at<double>(0, 0) << "  fy "
      << c.camera_matrix.at<double>(1, 1) << "  cx " << c.camera_matrix.at<double>(0, 2) << "  cy "
      << c.camera_matrix.at<double>(1, 2) << "  dist [";
  for (int i = 0; i < static_cast<int>(c.distortion.total()); ++i) {
    out << (i ? ", " : "") << c.distortion.at<double>(i);
  }
  out << "]\n";
}

void print_views(std::ostream& out, const std::vector<ViewError>& views,
                 const std::vector<std::string>& rejected, const char* what) {
  out << "per-" << what << " RMS reprojection error (px):\n";
  for (const auto& v : views) out << "  " << std::setw(8) << v.rms_px << "  " << v.path << "\n";
  if (!rejected.empty()) {
    out << "rejected (" << rejected.size() << "):\n";
    for (const auto& r : rejected) out << "  " << r << "\n";
  }
}

int run_mono(const Args& a, std::ostream& out, std::ostream& err) {
  const BoardSpec board = board_from(a);
  const std::string out_path = need(a, "--out");
  const auto paths = images_for("--images", need(a, "--images"));
  std::string error;
  const auto c = calibrate_mono(paths, board, &error);
  if (!c) {
    err << "furrow calibrate mono: " << error << "\n";
    return 1;
  }
  out << std::fixed << std::setprecision(4);
  print_views(out, c->per_view, c->rejected, "image");
  out << "used " << c->per_view.size() << " of " << paths.size() << " images, image "
      << c->image_size.width << "x" << c->image_size.height << "\n";
  print_intrinsics(out, "", *c);
  out << "RMS reprojection error " << c->rms_px << " px\n";
  if (!save_mono_yaml(*c, out_path, &error)) {
    err << "furrow calibrate mono: " << error << "\n";
    return 1;
  }
  out << "wrote " << out_path << "\n";
  return 0;
}

int run_stereo(const Args& a, std::ostream& out, std::ostream& err) {
  const BoardSpec board = board_from(a);
  const std::string out_path = need(a, "--out");
  const auto left = images_for("--left", need(a, "--left"));
  const auto right = images_for("--right", need(a, "--right"));
  std::string error;
  const auto c = calibrate_stereo(left, right, board, &error);
  if (!c) {
    err << "furrow calibrate stereo: " << error << "\n";
    return 1;
  }
  out << std::fixed << std::setprecision(4);
  print_views(out, c->per_pair, c->rejected, "pair");
  out << "used " << c->per_pair.size() << " of " << left.size() << " pairs, image "
      << c->image_size.width << "x" << c->image_size.height << "\n";
  out << "RMS reprojection error: left " << c->left.rms_px << " px, right " << c->right.rms_px
      << " px (single-camera), stereo " << c->rms_px << " px\n";
  print_intrinsics(out, "left:  ", c->left);
  print_intrinsics(out, "right: ", c->right);
  out << "T [" << c->T.at<double>(0) << ", " << c->T.at<double>(1) << ", " << c->T.at<double>(2)
      << "] m, baseline " << c->baseline_m() << " m, rectified f " << c->P1.at<double>(0, 0)
      << " px\n";
  if (!save_stereo_yaml(*c, out_path, &error)) {
    err << "furrow calibrate stereo: " << error << "\n";
    return 1;
  }
  out << "wrote " << out_path << "\n";
  return 0;
}

int run_range_curve(const Args& a, std::ostream& out, std::ostream& err) {
  const std::string csv = need(a, "--csv");
  const std::string out_path = need(a, "--out");
  CurveModel model = CurveModel::kInverse;
  if (auto it = a.opts.find("--model"); it != a.opts.end()) {
    const auto m = parse_curve_model(it->second);
    if (!m) throw UsageError("--model must be inverse or poly2, got '" + it->second + "'");
    model = *m;
  }
  std::string error;
  const auto samples = read_range_csv(csv, &error);
  if (!samples) {
    err << "furrow calibrate range-curve: " << error << "\n";
    return 1;
  }
  const auto curve = fit_range_curve(*samples, model, &error);
  if (!curve) {
    err << "furrow calibrate range-curve: " << csv << ": " << error << "\n";
    return 1;
  }
  out << std::setprecision(6);
  out << "model " << to_string(curve->model) << ": ";
  const auto& k = curve->coefficients;
  switch (curve->model) {
    case CurveModel::kInverse:
      out << "range = " << k[0] << " / (d - " << k[1] << ")";
      break;
    case CurveModel::kPoly2:
      out << "range = " << k[0] << " + " << k[1] << " d + " << k[2] << " d^2";
      break;
  }
  out << "\n"
      << curve->n_points << " points, disparity " << curve->disparity_min << " .. "
      << curve->disparity_max << " px\nR^2 " << curve->r_squared << ", RMSE " << curve->rmse_m
      << " m\n";
  if (!save_range_curve_yaml(*curve, out_path, &error)) {
    err << "furrow calibrate range-curve: " << error << "\n";
    return 1;
  }
  out << "wrote " << out_path << "\n";
  return 0;
}

}  // namespace

int run_calibrate_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  try {
    const Args a = parse(args);
    if (a.help) {
      out << kUsage;
      return 0;
    }
    if (a.mode.empty()) throw UsageError("missing mode: mono, stereo or range-curve");
    if (a.mode == "mono") return run_mono(a, out, err);
    if (a.mode == "stereo") return run_stereo(a, out, err);
    if (a.mode == "range-curve") return run_range_curve(a, out, err);
    throw UsageError("unknown mode '" + a.mode + "' (mono, stereo or range-curve)");
  } catch (const UsageError& e) {
    err << "furrow calibrate: " << e.what() << "\n(see furrow calibrate --help)\n";
    return 2;
  } catch (const std::exception& e) {
    err << "furrow calibrate: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace furrow::calibrate
