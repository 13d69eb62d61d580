// SPDX-License-Identifier: Apache-2.0
#pragma once
// The time offset between a recording's images and its ground truth, estimated from the data:
// the heading the images show (a quick visual odometry pass, or a trajectory the user gives)
// is compared with the ground-truth heading shifted by each candidate offset, and the offset
// whose heading increments agree best wins. Heading increments are scale-free, so this works
// whatever the camera height or calibration error, and whatever the heading's starting value.
#include <cstdint>
#include <string>
#include <vector>

#include "io/import/groundtruth.hpp"

namespace furrow::importer {

// A heading over time (rad, any starting value), e.g. accumulated image rotations.
struct HeadingTrack {
  std::vector<std::int64_t> t_ns;
  std::vector<double> theta;
};

struct OffsetEstimate {
  double offset_s = 0.0;     // ground-truth time = image time + offset
  double rms_rad = 0.0;      // heading-increment RMS difference at the offset
  double rms_at_zero = 0.0;  // ... and without an offset
  std::size_t increments = 0;
  // The heading increments agree better with the ground truth's turned the other way: the frame
  // relation given (--gt-forward, mirrored images, a left-handed world) is wrong.
  bool opposite_sense = false;
  double rms_opposite_rad = 0.0;
};

// Searches offsets in [-max_offset_s, max_offset_s]: 10 ms steps, then 0.5 ms around the best.
// Increments are taken over `interval_s` of the track. Throws ImportError when the track and the
// ground truth do not overlap enough for 10 increments at some offset.
OffsetEstimate estimate_time_offset(const HeadingTrack& track, const std::vector<BodyPose>& gt,
                                    double max_offset_s, double interval_s = 1.0);

}  // namespace furrow::importer
