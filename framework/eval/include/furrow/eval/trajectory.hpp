// SPDX-License-Identifier: Apache-2.0
#pragma once
// Trajectories for evaluation: 2-D stamped poses read from and written to TUM files.
//
// TUM format (what evo and the TUM RGB-D tools read): one pose per line,
//   t x y z qx qy qz qw
// t in seconds (decimal, parsed exactly to int64 nanoseconds), position in metres, orientation as
// a unit quaternion (Hamilton, scalar last). '#' starts a comment; blank lines are ignored.
// Evaluation is planar: yaw is the heading about +z taken from the quaternion; z and the full
// quaternion are kept so that a file written back loses nothing.
//
// Thread safety: all functions are reentrant; none keeps global state.
#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <stdexcept>
#include <string>
#include <vector>

#include "furrow/angle.hpp"  // furrow::wrap_angle

namespace furrow::eval {

// Data errors of evaluation (bad files, no overlap). what() is "file:line: message" when the error
// belongs to a line of a file, "file: message" when it belongs to a whole file.
class EvalError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// world_T_body of a vehicle at one instant, planar part explicit.
struct StampedPose2 {
  std::int64_t t_ns = 0;  // dataset / sensor clock, nanoseconds
  double x = 0.0;         // m
  double y = 0.0;         // m
  double yaw = 0.0;       // rad, heading about +z, in (-pi, pi]
  double z = 0.0;         // m, kept for round trips, unused by the metrics
  // Full orientation, kept for round trips. Invariant: yaw == yaw_from_quaternion(q).
  double qx = 0.0, qy = 0.0, qz = 0.0, qw = 1.0;

  // A planar pose (z = 0, roll = pitch = 0).
  static StampedPose2 planar(std::int64_t t_ns, double x, double y, double yaw);
};

using Trajectory = std::vector<StampedPose2>;

// Heading about +z of a unit quaternion (ZYX Euler yaw), in (-pi, pi].
double yaw_from_quaternion(double qx, double qy, double qz, double qw);

// Parses "123.456789" (optionally signed, optional exponent) seconds into nanoseconds, exactly for
// plain decimals with up to 9 fractional digits (more are rounded). Returns false on bad text or
// out of the int64 range.
bool parse_seconds_to_ns(const std::string& text, std::int64_t* t_ns);

// Formats nanoseconds as seconds with 9 decimals, exactly ("-0.000000001", "12.500000000").
std::string format_ns_as_seconds(std::int64_t t_ns);

// Largest accepted |norm(q) - 1| in a TUM line; files written with few decimals stay well inside
// it, a wrong column order (qw first) or a non-quaternion does not.
inline constexpr double kQuaternionNormTolerance = 0.01;

// Reads a TUM file. Throws EvalError naming the file and line on: a file that cannot be opened, a
// line without exactly 8 numeric fields, non-finite values, a quaternion whose norm is off 1 by
// more than kQuaternionNormTolerance (smaller deviations are normalised away), timestamps that do
// not strictly increase, and a file with no pose at all.
Trajectory read_tum(const std::filesystem::path& path);

// Same, from a stream; `name` is used in error messages in place of the file name.
Trajectory parse_tum(std::istream& in, const std::string& name);

// Writes a TUM file (a header comment, then one line per pose, full double precision).
// Throws EvalError when the file cannot be written.
void write_tum(const std::filesystem::path& path, const Trajectory& trajectory,
               const std::string& header_comment = "");

// Same, to a stream.
void write_tum(std::ostream& out, const Trajectory& trajectory,
               const std::string& header_comment = "");

}  // namespace furrow::eval
