// SPDX-License-Identifier: Apache-2.0
#include "calibrate_cli.hpp"

#include <cmath>
#include <exception>
#include <iomanip>
#include <map>
#include <optional>
#include <sstream>

#include "furrow/calibrate/calibration.hpp"
#include "furrow/cli_parse.hpp"

namespace furrow::calibrate {

namespace {

namespace cli = furrow::cli;

constexpr const char* kUsage = R"(usage:
  furrow calibrate mono   --images GLOB --pattern COLSxROWS --square M --out FILE
  furrow calibrate stereo --left GLOB --right GLOB --pattern COLSxROWS --square M --out FILE
  furrow calibrate range-curve --csv FILE --out FILE [--model inverse|poly2]
(furrow calibrate MODE --help: its options))";

constexpr const char* kFooter = R"(Images where the board is not found are listed and left out. Every used image is listed with
its RMS reprojection error.
exit status: 0 success, 1 data error, 2 usage error
See docs/calibration.md.)";

struct Args {
  std::string images, left, right, out, csv;
  BoardSpec board;
  CurveModel model = CurveModel::kInverse;
};

void add_board(CLI::App& mode, Args& a) {
  mode.add_option_function<std::string>(
          "--pattern",
          [&a](const std::string& v) {
            int w = 0, h = 0;
            char x = 0;
            std::istringstream(v) >> w >> x >> h;
            a.board.inner_corners = cv::Size(w, h);
          },
          "inner corners per row x per column (default 9x6)")
      ->type_name("COLSxROWS")
      ->check(cli::check([](const std::string& v) -> std::string {
        int w = 0, h = 0;
        char x = 0, rest = 0;
        std::istringstream in(v);
        if (!(in >> w >> x >> h) || (x != 'x' && x != 'X') || (in >> rest) || w < 2 || h < 2) {
          return "must be COLSxROWS of inner corners (both >= 2), e.g. 9x6; got '" + v + "'";
        }
        return "";
      }));
  mode.add_option("--square", a.board.square_m, "side of one square in metres")
      ->type_name("M")
      ->check(furrow::cli::positive());
}

CLI::Option* add_glob(CLI::App& mode, const std::string& name, std::string& to,
                      const std::string& doc) {
  return mode.add_option(name, to, doc)->type_name("GLOB")->required();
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
  const BoardSpec& board = a.board;
  const std::string& out_path = a.out;
  const auto paths = images_for("--images", a.images);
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
  const BoardSpec& board = a.board;
  const std::string& out_path = a.out;
  const auto left = images_for("--left", a.left);
  const auto right = images_for("--right", a.right);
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
  const std::string& csv = a.csv;
  const std::string& out_path = a.out;
  const CurveModel model = a.model;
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
  Args a;
  cli::App app("furrow calibrate", kUsage);
  app.footer(kFooter);
  CLI::App* mono = app.add_subcommand(
      "mono",
      "calibrate one camera from chessboard images; writes image_width, image_height, "
      "camera_matrix, distortion_coefficients (the file `undistort` reads)");
  add_glob(*mono, "--images", a.images,
           "image files: a glob ('calib/left*.png', quote it) or a folder");
  CLI::App* stereo = app.add_subcommand(
      "stereo",
      "calibrate a stereo pair (images paired by sorted order); writes both cameras' "
      "intrinsics, R, T, E, F, the rectification R1, R2, P1, P2, Q and the baseline (the file "
      "`stereo.rectify` reads)");
  add_glob(*stereo, "--left", a.left, "the left camera's images (a glob or a folder)");
  add_glob(*stereo, "--right", a.right, "the right camera's images; the n-th left goes with the n-th right");
  for (CLI::App* m : {mono, stereo}) add_board(*m, a);
  CLI::App* curve = app.add_subcommand(
      "range-curve",
      "fit range = f(disparity) to measured (disparity px, range m) pairs (thesis 5.5) and "
      "report R^2; writes model, coefficients, disparity_min/max, r_squared, rmse (the file "
      "stereo.range_bearing reads)");
  curve->add_option("--csv", a.csv, "lines 'disparity,range' (optional header, '#' comments)")
      ->type_name("FILE")
      ->required();
  curve->add_option_function<std::string>(
           "--model", [&a](const std::string& v) { a.model = *parse_curve_model(v); },
           "inverse (range = a / (d - d0), eq. 5.12, default) or poly2 (c0 + c1 d + c2 d^2)")
      ->type_name("NAME")
      ->check(cli::check([](const std::string& v) -> std::string {
        return parse_curve_model(v) ? "" : "must be inverse or poly2, got '" + v + "'";
      }));
  for (CLI::App* m : {mono, stereo, curve}) {
    m->add_option("--out", a.out, "output YAML (OpenCV FileStorage)")->type_name("FILE")->required();
  }
  if (!args.empty() && args[0][0] != '-' && app.get_subcommands([&](CLI::App* m) { return m->get_name() == args[0]; }).empty()) {
    return cli::usage_error(app, "unknown mode '" + args[0] + "' (mono, stereo or range-curve)",
                            err);
  }
  if (const auto done = cli::parse(app, args, out, err)) return *done;
  try {
    if (mono->parsed()) return run_mono(a, out, err);
    if (stereo->parsed()) return run_stereo(a, out, err);
    if (curve->parsed()) return run_range_curve(a, out, err);
    return cli::usage_error(app, "missing mode: mono, stereo or range-curve", err);
  } catch (const std::exception& e) {
    err << "furrow calibrate: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace furrow::calibrate
