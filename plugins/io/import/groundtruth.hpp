// SPDX-License-Identifier: Apache-2.0
#pragma once
// Ground truth of outside recordings -> the planar body poses Furrow's datasets hold
// (docs/dataset.md "Conventions": world_T_body of the axle centre, x y 0 + a yaw quaternion).
//
// Read: TUM (`t x y z qx qy qz qw`), any CSV/whitespace table with chosen columns (position;
// quaternion with or without its scalar part, or a yaw angle), EuRoC's state_groundtruth_estimate0
// and leica0 files, and motion-capture logs whose rows record the index of the camera frame being
// taken (stamps_from_frame_log). Convert: the tracked frame may be the camera (a motion-capture
// marker on the camera) or the vehicle body; `forward_axis` says which axis of the tracked frame
// points along the vehicle's forward direction (for a downward camera: the image top).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "io/import/text_table.hpp"

namespace furrow::importer {

// One ground-truth row as recorded, on the ground-truth clock.
struct GtSample {
  std::int64_t t_ns = 0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  std::optional<Eigen::Quaterniond> q;  // world_R_tracked
  std::optional<double> yaw;            // rad, when the file gives a heading instead
  std::string where;                    // "file:line"
};

// Which columns hold what; empty strings are absent. A column is named by its header text or its
// 0-based number.
struct GtColumns {
  std::string t, x, y, z, qx, qy, qz, qw, yaw;
};

struct GtReadOptions {
  std::string format = "tum";  // tum | csv | euroc
  GtColumns columns;           // csv
  std::string time_unit = "s";
  std::string yaw_unit = "rad";  // rad | deg
  // The file's quaternion rotates world coordinates into the tracked frame (tracked_R_world)
  // rather than giving the tracked frame's orientation in the world (world_R_tracked): it is
  // inverted on reading. Some motion-capture exports write it so; --estimate-offset tells, since
  // the images then turn against the heading read the other way.
  bool inverse_rotation = false;
};

// Reads the file. TUM: 8 columns, time in seconds. EuRoC: `#timestamp [ns]` then position and,
// in state_groundtruth_estimate0, q_RS_w, q_RS_x, q_RS_y, q_RS_z (scalar first); leica0 has
// position only. CSV: the columns given; `t` and x, y are required; orientation from qx, qy, qz
// (with qw, or qw = sqrt(1 - qx^2 - qy^2 - qz^2) when the file stores only the vector part) or
// from `yaw`. Rows must increase in time strictly. Throws ImportError naming file:line.
std::vector<GtSample> read_groundtruth(const std::filesystem::path& file,
                                       const GtReadOptions& options);

// "t=time_s,x=x_m,qx=qx" -> GtColumns; throws ImportError for an unknown role.
GtColumns parse_columns(const std::string& text);

// Frame stamps from a log whose `frame_column` records the index of the image being taken at each
// sample (time in `time_column`, `time_unit`): the stamp of index k is the time of the first row
// logging k, minus `latency_s` (the image was exposed that long before). Indices in `wanted` never
// logged are interpolated linearly between the nearest logged indices (extrapolated at the ends
// from the two nearest); `interpolated` receives how many. Throws ImportError when the log's
// frame index goes backwards, or when fewer than two indices are logged.
std::map<long long, std::int64_t> stamps_from_frame_log(const TextTable& log,
                                                        const std::string& time_column,
                                                        const std::string& frame_column,
                                                        const std::string& time_unit,
                                                        double latency_s,
                                                        const std::vector<long long>& wanted,
                                                        std::size_t* interpolated);

// "+x", "-x", "+y", "-y", "+z", "-z" (sign optional) -> unit vector; throws ImportError.
Eigen::Vector3d parse_axis(const std::string& text);

struct BodyFrameOptions {
  bool tracked_is_camera = true;  // the ground truth tracks the camera, not the vehicle body
  Eigen::Vector3d forward_axis = Eigen::Vector3d::UnitX();  // in the tracked frame
  double yaw_offset_rad = 0.0;    // added to the heading read from the file
  // Camera mounting on the body (used when tracked_is_camera): the point under the camera centre
  // is `ahead`, `lateral` from the axle centre, and the camera's forward (image top) is yawed by
  // `camera_yaw` from the body's.
  double ahead = 0.0, lateral = 0.0, camera_yaw = 0.0;
  // Heading from the direction of travel (for ground truth without orientation, e.g. EuRoC
  // leica0): over +-travel_window_s; kept while slower than travel_min_speed.
  bool heading_from_travel = false;
  double travel_window_s = 0.25;
  double travel_min_speed = 0.05;
};

struct BodyPose {
  std::int64_t t_ns = 0;
  double x = 0, y = 0, theta = 0;
};

// Heading of the tracked frame's forward axis projected onto the ground plane (world z up).
// Throws ImportError naming `where` when that axis is vertical.
double heading_of(const Eigen::Quaterniond& world_R_tracked, const Eigen::Vector3d& forward_axis,
                  const std::string& where);

// Planar world_T_body of every sample; time unchanged (shift it to the image clock after).
std::vector<BodyPose> to_body_poses(const std::vector<GtSample>& samples,
                                    const BodyFrameOptions& options);

// The pose at time t by linear interpolation (heading on the shortest arc); nullopt outside the
// samples' span.
std::optional<BodyPose> interpolate(const std::vector<BodyPose>& poses, std::int64_t t_ns);

double wrap_pi(double a);

}  // namespace furrow::importer
