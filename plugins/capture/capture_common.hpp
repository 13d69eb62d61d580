// SPDX-License-Identifier: Apache-2.0
#pragma once
// Pieces shared by the capture sources: timestamp files, image lists,
// frame-gap (drop) counting and live pacing. Path parameters use Context::resolve_path.
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "furrow/clock.hpp"  // furrow::monotonic_ns, the stamp clock
#include "furrow/node.hpp"

namespace furrow::capture {

// A timestamp file: lines `index,stamp_ns` (an optional header line, '#' comments, blank lines).
// Row r belongs to frame r of the stream; `index` is the frame number reported downstream.
struct StampTable {
  std::vector<std::int64_t> index;
  std::vector<std::int64_t> stamp_ns;
  std::size_t size() const { return stamp_ns.size(); }
};
// Errors name the file and line: unparsable line, index or stamp not strictly increasing.
std::optional<StampTable> read_stamp_csv(const std::string& path, std::string* error);

// `pattern` is a folder (every image file in it) or a glob (cv::glob); sorted by name.
std::vector<std::string> list_images(const std::string& pattern);


// Counts frames lost between grabs from the stamp gaps: a gap longer than 1.5 frame periods
// means round(gap / period) - 1 frames were dropped.
class FrameGapDetector {
 public:
  explicit FrameGapDetector(double period_s) : period_ns_(period_s * 1e9) {}
  // Frames dropped before the frame stamped `stamp_ns` (0 for the first frame).
  std::int64_t add(std::int64_t stamp_ns);

 private:
  double period_ns_;
  std::optional<std::int64_t> last_;
};

// Live mode: sleeps until a recorded stamp is due, scaled by the real-time factor
// (0 = no pacing). Replay mode never paces.
class LivePacer {
 public:
  void pace(std::int64_t stamp_ns, double realtime_factor);

 private:
  std::optional<std::int64_t> first_stamp_;
  std::chrono::steady_clock::time_point wall0_;
};

}  // namespace furrow::capture
