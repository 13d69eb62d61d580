// SPDX-License-Identifier: Apache-2.0
// The disparity -> range calibration curve of thesis 5.5: instead of a full geometric
// calibration, range is measured at several distances, the tag disparity recorded, and a trend
// line fitted (the thesis reports R^2 = 0.98 and usable accuracy to 15 m).
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <fstream>
#include <iomanip>
#include <opencv2/core.hpp>
#include <sstream>

#include "furrow/calibrate/calibration.hpp"

namespace furrow::calibrate {

namespace {

void set_error(std::string* error, const std::string& message) {
  if (error) *error = message;
}

bool parse_double(const std::string& s, double* v) {
  std::size_t pos = 0;
  try {
    *v = std::stod(s, &pos);
  } catch (const std::exception&) {
    return false;
  }
  while (pos < s.size() && std::isspace(static_cast<unsigned char>(s[pos]))) ++pos;
  return pos == s.size() && std::isfinite(*v);
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

// Solves the small normal equations A^T A x = A^T b.
bool least_squares(const cv::Mat& a, const cv::Mat& b, cv::Mat* x) {
  return cv::solve(a, b, *x, cv::DECOMP_SVD) && cv::checkRange(*x);
}

}  // namespace

const char* to_string(CurveModel m) {
  switch (m) {
    case CurveModel::kInverse:
      return "inverse";
    case CurveModel::kPoly2:
      return "poly2";
  }
  return "?";
}

std::optional<CurveModel> parse_curve_model(const std::string& s) {
  if (s == "inverse") return CurveModel::kInverse;
  if (s == "poly2") return CurveModel::kPoly2;
  return std::nullopt;
}

std::optional<double> RangeCurve::range(double d) const {
  if (!std::isfinite(d)) return std::nullopt;
  const auto& c = coefficients;
  switch (model) {
    case CurveModel::kInverse:
      if (c.size() != 3 || d <= c[1]) return std::nullopt;
      return c[0] / (d - c[1]) + c[2];
    case CurveModel::kPoly2:
      if (c.size() != 3) return std::nullopt;
      return c[0] + c[1] * d + c[2] * d * d;
  }
  return std::nullopt;
}

std::optional<std::vector<RangeSample>> read_range_csv(const std::string& path,
                                                       std::string* error) {
  std::ifstream in(path);
  if (!in) {
    set_error(error, path + ": cannot open");
    return std::nullopt;
  }
  std::vector<RangeSample> samples;
  std::string line;
  int line_no = 0;
  bool first_data = true;
  while (std::getline(in, line)) {
    ++line_no;
    line = trim(line);
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    std::string a, b, extra;
    std::getline(ss, a, ',');
    std::getline(ss, b, ',');
    RangeSample s;
    if (!parse_double(trim(a), &s.disparity) || !parse_double(trim(b), &s.range)) {
      if (first_data) {  // a header line such as "disparity_px,range_m"
        first_data = false;
        continue;
      }
      set_error(error, path + ":" + std::to_string(line_no) +
                           ": expected 'disparity,range' (two numbers), got '" + line + "'");
      return std::nullopt;
    }
    first_data = false;
    if (s.range <= 0) {
      set_error(error, path + ":" + std::to_string(line_no) + ": range must be positive");
      return std::nullopt;
    }
    samples.push_back(s);
  }
  return samples;
}

std::optional<RangeCurve> fit_range_curve(const std::vector<RangeSample>& samples, CurveModel model,
                                          std::string* error) {
  const int n = static_cast<int>(samples.size());
  const int k = model == CurveModel::kPoly2 ? 3 : 2;
  if (n < k + 1) {
    set_error(error, "need at least " + std::to_string(k + 1) +
                         " (disparity, range) pairs for the " + to_string(model) + " model, got " +
                         std::to_string(n));
    return std::nullopt;
  }
  RangeCurve curve;
  curve.model = model;
  curve.n_points = n;
  curve.disparity_min = curve.disparity_max = samples[0].disparity;
  for (const auto& s : samples) {
    curve.disparity_min = std::min(curve.disparity_min, s.disparity);
    curve.disparity_max = std::max(curve.disparity_max, s.disparity);
  }
  std::vector<double> distinct;
  for (const auto& s : samples) distinct.push_back(s.disparity);
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  if (static_cast<int>(distinct.size()) < k) {
    set_error(error, "the " + std::string(to_string(model)) + " model needs at least " +
                         std::to_string(k) + " different disparities, got " +
                         std::to_string(distinct.size()));
    return std::nullopt;
  }
  cv::Mat a(n, k, CV_64F), b(n, 1, CV_64F), x;
  for (int i = 0; i < n; ++i) {
    const double d = samples[i].disparity, r = samples[i].range;
    if (model == CurveModel::kPoly2) {
      a.at<double>(i, 0) = 1;
      a.at<double>(i, 1) = d;
      a.at<double>(i, 2) = d * d;
      b.at<double>(i) = r;
    } else {  // 1/r = d/a - d0/a
      a.at<double>(i, 0) = d;
      a.at<double>(i, 1) = 1;
      b.at<double>(i) = 1.0 / r;
    }
  }
  if (!least_squares(a, b, &x)) {
    set_error(error, "the fit is degenerate (are all disparities equal?)");
    return std::nullopt;
  }
  if (model == CurveModel::kPoly2) {
    curve.coefficients = {x.at<double>(0), x.at<double>(1), x.at<double>(2)};
  } else {
    const double slope = x.at<double>(0), icpt = x.at<double>(1);
    if (!(slope > 0)) {
      set_error(error, "range does not fall with disparity: the inverse model does not fit");
      return std::nullopt;
    }
    curve.coefficients = {1.0 / slope, -icpt / slope, 0.0};
  }
  // Gauss-Newton on range residuals (the reciprocal fit weights far points too little).
  if (model == CurveModel::kInverse) {
    for (int it = 0; it < 50; ++it) {
      cv::Mat j(n, 2, CV_64F), res(n, 1, CV_64F);
      const double p0 = curve.coefficients[0], p1 = curve.coefficients[1];
      bool ok = true;
      for (int i = 0; i < n; ++i) {
        const double d = samples[i].disparity;
        const auto r = curve.range(d);
        if (!r) {
          ok = false;
          break;
        }
        res.at<double>(i) = samples[i].range - *r;
        j.at<double>(i, 0) = 1.0 / (d - p1);
        j.at<double>(i, 1) = p0 / ((d - p1) * (d - p1));
      }
      cv::Mat step;
      if (!ok || !least_squares(j, res, &step)) break;
      const std::vector<double> before = curve.coefficients;
      curve.coefficients = {p0 + step.at<double>(0), p1 + step.at<double>(1), 0.0};
      bool valid = true;
      for (const auto& s : samples) valid = valid && curve.range(s.disparity).has_value();
      if (!valid) {
        curve.coefficients = before;
        break;
      }
      if (cv::norm(step) < 1e-12 * (1.0 + std::abs(p0) + std::abs(p1))) break;
    }
  }
  double mean = 0;
  for (const auto& s : samples) mean += s.range;
  mean /= n;
  double ss_res = 0, ss_tot = 0;
  for (const auto& s : samples) {
    const auto r = curve.range(s.disparity);
    if (!r) {
      set_error(error, "the fitted curve is undefined at disparity " + std::to_string(s.disparity));
      return std::nullopt;
    }
    ss_res += (s.range - *r) * (s.range - *r);
    ss_tot += (s.range - mean) * (s.range - mean);
  }
  curve.rmse_m = std::sqrt(ss_res / n);
  curve.r_squared = ss_tot > 0 ? 1.0 - ss_res / ss_tot : 0.0;
  return curve;
}

bool save_range_curve_yaml(const RangeCurve& c, const std::string& path, std::string* error) {
  std::ofstream out(path);
  if (!out) {
    set_error(error, path + ": cannot write");
    return false;
  }
  out << std::setprecision(17);
  out << "# furrow calibrate range-curve (thesis 5.5)\n";
  out << "model: " << to_string(c.model) << "\n";
  out << "coefficients: [";
  for (std::size_t i = 0; i < c.coefficients.size(); ++i)
    out << (i ? ", " : "") << c.coefficients[i];
  out << "]\n";
  out << "disparity_min: " << c.disparity_min << "\n";
  out << "disparity_max: " << c.disparity_max << "\n";
  out << "r_squared: " << c.r_squared << "\n";
  out << "rmse: " << c.rmse_m << "\n";
  out << "n_points: " << c.n_points << "\n";
  out.flush();
  if (!out) {
    set_error(error, path + ": write failed");
    return false;
  }
  return true;
}

std::optional<RangeCurve> load_range_curve_yaml(const std::string& path, std::string* error) {
  try {
    const YAML::Node y = YAML::LoadFile(path);
    RangeCurve c;
    const std::string model = y["model"] ? y["model"].as<std::string>() : "";
    const auto m = parse_curve_model(model);
    if (!m) {
      set_error(error, path + ": 'model' must be inverse or poly2, got '" + model + "'");
      return std::nullopt;
    }
    c.model = *m;
    if (!y["coefficients"] || !y["coefficients"].IsSequence() || y["coefficients"].size() != 3) {
      set_error(error, path + ": 'coefficients' must be a list of 3 numbers");
      return std::nullopt;
    }
    c.coefficients = y["coefficients"].as<std::vector<double>>();
    if (y["r_squared"]) c.r_squared = y["r_squared"].as<double>();
    if (y["rmse"]) c.rmse_m = y["rmse"].as<double>();
    if (y["n_points"]) c.n_points = y["n_points"].as<int>();
    if (y["disparity_min"]) c.disparity_min = y["disparity_min"].as<double>();
    if (y["disparity_max"]) c.disparity_max = y["disparity_max"].as<double>();
    return c;
  } catch (const std::exception& e) {
    set_error(error, path + ": " + e.what());
    return std::nullopt;
  }
}

}  // namespace furrow::calibrate
