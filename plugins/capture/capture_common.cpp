// SPDX-License-Identifier: Apache-2.0
#include "capture/capture_common.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <fstream>
#include <opencv2/core.hpp>
#include <sstream>
#include <thread>

namespace furrow::capture {

namespace fs = std::filesystem;

namespace {

void set_error(std::string* error, const std::string& message) {
  if (error) *error = message;
}

bool parse_int64(const std::string& text, std::int64_t* v) {
  const auto b = text.find_first_not_of(" \t\r");
  if (b == std::string::npos) return false;
  const auto e = text.find_last_not_of(" \t\r");
  const std::string s = text.substr(b, e - b + 1);
  std::size_t pos = 0;
  try {
    *v = std::stoll(s, &pos);
  } catch (const std::exception&) {
    return false;
  }
  return pos == s.size();
}

bool is_image_file(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" ||
         ext == ".tiff" || ext == ".pgm" || ext == ".ppm" || ext == ".webp";
}

}  // namespace

std::optional<StampTable> read_stamp_csv(const std::string& path, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    set_error(error, "timestamp file '" + path + "' cannot be opened");
    return std::nullopt;
  }
  StampTable t;
  std::string line;
  int line_no = 0;
  bool seen_data = false;
  while (std::getline(in, line)) {
    ++line_no;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    const auto comma = line.find(',');
    std::int64_t index = 0, stamp = 0;
    const bool ok = comma != std::string::npos && parse_int64(line.substr(0, comma), &index) &&
                    parse_int64(line.substr(comma + 1), &stamp);
    if (!ok) {
      if (!seen_data) {  // header, e.g. "index,stamp_ns"
        seen_data = true;
        continue;
      }
      set_error(error, "timestamp file '" + path + "' line " + std::to_string(line_no) +
                           ": expected 'index,stamp_ns' (two integers), got '" + line + "'");
      return std::nullopt;
    }
    seen_data = true;
    if (!t.stamp_ns.empty()) {
      if (stamp <= t.stamp_ns.back()) {
        set_error(error, "timestamp file '" + path + "' line " + std::to_string(line_no) +
                             ": stamps are not increasing (" + std::to_string(stamp) + " after " +
                             std::to_string(t.stamp_ns.back()) + ", frame " +
                             std::to_string(index) + ")");
        return std::nullopt;
      }
      if (index <= t.index.back()) {
        set_error(error, "timestamp file '" + path + "' line " + std::to_string(line_no) +
                             ": frame index " + std::to_string(index) + " after " +
                             std::to_string(t.index.back()) + " is not increasing");
        return std::nullopt;
      }
    }
    t.index.push_back(index);
    t.stamp_ns.push_back(stamp);
  }
  return t;
}

std::vector<std::string> list_images(const std::string& pattern) {
  std::vector<std::string> out;
  std::error_code ec;
  if (fs::is_directory(pattern, ec)) {
    for (const auto& e : fs::directory_iterator(pattern, ec)) {
      if (e.is_regular_file(ec) && is_image_file(e.path())) out.push_back(e.path().string());
    }
  } else {
    try {
      std::vector<cv::String> found;
      cv::glob(pattern, found, false);
      out.assign(found.begin(), found.end());
    } catch (const std::exception&) {
      out.clear();  // the folder of the glob does not exist
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::int64_t FrameGapDetector::add(std::int64_t stamp_ns) {
  std::int64_t dropped = 0;
  if (last_ && period_ns_ > 0) {
    const double gap = static_cast<double>(stamp_ns - *last_);
    if (gap > 1.5 * period_ns_)
      dropped = std::max<std::int64_t>(0, std::llround(gap / period_ns_) - 1);
  }
  last_ = stamp_ns;
  return dropped;
}

void LivePacer::pace(std::int64_t stamp_ns, double realtime_factor) {
  if (!(realtime_factor > 0)) return;
  if (!first_stamp_) {
    first_stamp_ = stamp_ns;
    wall0_ = std::chrono::steady_clock::now();
    return;
  }
  const double dt = static_cast<double>(stamp_ns - *first_stamp_) * 1e-9 / realtime_factor;
  std::this_thread::sleep_until(wall0_ +
                                std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                    std::chrono::duration<double>(dt)));
}

}  // namespace furrow::capture
