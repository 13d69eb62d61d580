// SPDX-License-Identifier: Apache-2.0
#include "furrow/eval/trajectory.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <istream>
#include <limits>
#include <ostream>
#include <sstream>

namespace furrow::eval {
namespace {

constexpr std::int64_t kNsPerS = 1000000000;

std::string location(const std::string& name, std::size_t line) {
  return name + ":" + std::to_string(line) + ": ";
}

bool parse_double(const std::string& text, double* value) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || errno == ERANGE) return false;
  *value = v;
  return true;
}

// Splits on spaces, tabs and commas-free whitespace; returns the fields.
// A field quoted in an error, cut to 80 characters (a 10 MB field must not become the message).
std::string excerpt(const std::string& text) {
  if (text.size() <= 80) return text;
  return text.substr(0, 80) + "... (" + std::to_string(text.size()) + " characters)";
}

std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> fields;
  std::istringstream in(line);
  std::string field;
  while (in >> field) fields.push_back(field);
  return fields;
}

}  // namespace

StampedPose2 StampedPose2::planar(std::int64_t t_ns, double x, double y, double yaw) {
  StampedPose2 p;
  p.t_ns = t_ns;
  p.x = x;
  p.y = y;
  p.yaw = wrap_angle(yaw);
  p.qz = std::sin(0.5 * p.yaw);
  p.qw = std::cos(0.5 * p.yaw);
  return p;
}

double yaw_from_quaternion(double qx, double qy, double qz, double qw) {
  return wrap_angle(std::atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)));
}

bool parse_seconds_to_ns(const std::string& text, std::int64_t* t_ns) {
  // Plain decimal ([+-]digits[.digits]) is converted digit by digit: a double cannot hold
  // 1.3e18 ns exactly, and TUM stamps are often Unix times with microseconds.
  std::size_t i = 0;
  bool negative = false;
  if (i < text.size() && (text[i] == '+' || text[i] == '-')) negative = text[i++] == '-';
  std::int64_t whole = 0;
  std::size_t whole_digits = 0;
  constexpr std::int64_t kMaxWhole = std::numeric_limits<std::int64_t>::max() / kNsPerS - 1;
  while (i < text.size() && text[i] >= '0' && text[i] <= '9') {
    whole = whole * 10 + (text[i] - '0');
    if (whole > kMaxWhole) return false;
    ++whole_digits;
    ++i;
  }
  std::int64_t frac = 0;
  std::size_t frac_digits = 0;
  bool round_up = false;
  if (i < text.size() && text[i] == '.') {
    ++i;
    while (i < text.size() && text[i] >= '0' && text[i] <= '9') {
      if (frac_digits < 9) {
        frac = frac * 10 + (text[i] - '0');
      } else if (frac_digits == 9) {
        round_up = text[i] >= '5';
      }
      ++frac_digits;
      ++i;
    }
  }
  if (whole_digits + frac_digits == 0) return false;
  if (i != text.size()) {
    // Exponent or something else: fall back to long double, which is exact enough for the
    // scientific notation that some tools write (1.3e9 has 64 mantissa bits here).
    if (text[i] != 'e' && text[i] != 'E') return false;
    errno = 0;
    char* end = nullptr;
    const long double v = std::strtold(text.c_str(), &end);
    if (end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v)) return false;
    const long double ns = v * 1e9L;
    if (std::fabs(ns) >= 9.2e18L) return false;
    *t_ns = static_cast<std::int64_t>(std::llround(ns));
    return true;
  }
  for (std::size_t k = frac_digits; k < 9; ++k) frac *= 10;
  std::int64_t ns = whole * kNsPerS + frac + (round_up ? 1 : 0);
  *t_ns = negative ? -ns : ns;
  return true;
}

std::string format_ns_as_seconds(std::int64_t t_ns) {
  const bool negative = t_ns < 0;
  // Magnitude in unsigned to survive INT64_MIN.
  const std::uint64_t mag =
      negative ? static_cast<std::uint64_t>(-(t_ns + 1)) + 1 : static_cast<std::uint64_t>(t_ns);
  std::ostringstream s;
  s << (negative ? "-" : "") << mag / kNsPerS << '.' << std::setw(9) << std::setfill('0')
    << mag % kNsPerS;
  return s.str();
}

Trajectory parse_tum(std::istream& in, const std::string& name) {
  Trajectory out;
  std::string line;
  std::size_t line_no = 0;
  std::size_t last_pose_line = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();  // files from Windows tools
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    const std::vector<std::string> f = split_fields(line);
    if (f.empty()) continue;
    if (f.size() != 8) {
      throw EvalError(location(name, line_no) + "expected 8 fields 't x y z qx qy qz qw', got " +
                      std::to_string(f.size()) +
                      (line.find(',') != std::string::npos ? " (fields must be separated by "
                                                             "spaces, not commas)"
                                                           : ""));
    }
    StampedPose2 p;
    if (!parse_seconds_to_ns(f[0], &p.t_ns)) {
      throw EvalError(location(name, line_no) + "timestamp '" + excerpt(f[0]) +
                      "' is not a number of seconds");
    }
    static const char* const kNames[] = {"t", "x", "y", "z", "qx", "qy", "qz", "qw"};
    double v[8] = {};
    for (int k = 1; k < 8; ++k) {
      if (!parse_double(f[k], &v[k]) || !std::isfinite(v[k])) {
        throw EvalError(location(name, line_no) + "field " + std::to_string(k + 1) + " (" +
                        kNames[k] + ") '" + excerpt(f[k]) + "' is not a finite number");
      }
    }
    const double norm = std::sqrt(v[4] * v[4] + v[5] * v[5] + v[6] * v[6] + v[7] * v[7]);
    if (std::fabs(norm - 1.0) > kQuaternionNormTolerance) {
      std::ostringstream msg;
      msg << location(name, line_no) << "quaternion (qx qy qz qw) = (" << f[4] << ' ' << f[5] << ' '
          << f[6] << ' ' << f[7] << ") has norm " << norm
          << ", not 1 (TUM order is t x y z qx qy qz qw, scalar last)";
      throw EvalError(msg.str());
    }
    if (!out.empty() && p.t_ns <= out.back().t_ns) {
      throw EvalError(location(name, line_no) + "timestamp " + f[0] +
                      " s does not increase (previous pose at line " +
                      std::to_string(last_pose_line) + " has " +
                      format_ns_as_seconds(out.back().t_ns) + " s)");
    }
    p.x = v[1];
    p.y = v[2];
    p.z = v[3];
    p.qx = v[4] / norm;
    p.qy = v[5] / norm;
    p.qz = v[6] / norm;
    p.qw = v[7] / norm;
    p.yaw = yaw_from_quaternion(p.qx, p.qy, p.qz, p.qw);
    out.push_back(p);
    last_pose_line = line_no;
  }
  if (in.bad()) throw EvalError(name + ": read error after line " + std::to_string(line_no));
  if (out.empty()) {
    throw EvalError(location(name, line_no == 0 ? 1 : line_no) +
                    (line_no == 0 ? "file is empty, expected TUM poses 't x y z qx qy qz qw'"
                                  : "no poses, only comments or blank lines"));
  }
  return out;
}

Trajectory read_tum(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw EvalError(path.string() + ": is a directory, expected a TUM trajectory file");
  }
  std::ifstream in(path);
  if (!in) {
    throw EvalError(path.string() + ": cannot open (" +
                    (std::filesystem::exists(path, ec) ? "permission denied?" : "no such file") +
                    ")");
  }
  return parse_tum(in, path.string());
}

void write_tum(std::ostream& out, const Trajectory& trajectory, const std::string& header_comment) {
  if (!header_comment.empty()) {
    std::istringstream lines(header_comment);
    std::string line;
    while (std::getline(lines, line)) out << "# " << line << '\n';
  }
  out << "# t x y z qx qy qz qw\n";
  out << std::setprecision(std::numeric_limits<double>::max_digits10);
  for (const StampedPose2& p : trajectory) {
    out << format_ns_as_seconds(p.t_ns) << ' ' << p.x << ' ' << p.y << ' ' << p.z << ' ' << p.qx
        << ' ' << p.qy << ' ' << p.qz << ' ' << p.qw << '\n';
  }
}

void write_tum(const std::filesystem::path& path, const Trajectory& trajectory,
               const std::string& header_comment) {
  std::ofstream out(path);
  if (!out) throw EvalError(path.string() + ": cannot open for writing");
  write_tum(out, trajectory, header_comment);
  out.flush();
  if (!out) throw EvalError(path.string() + ": write failed");
}

}  // namespace furrow::eval
